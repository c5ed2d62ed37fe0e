#include "riccati_problem.hpp"

#include "kestrel/io/atomic_file.hpp"
#include "kestrel/io/model_json.hpp"

namespace kestrel::cli {

solvers::RiccatiProblem problem_from_json(const nlohmann::json& document, const std::string& path) {
  if (!document.is_object()) throw InvalidInput(path + ": expected a JSON object with A, B, Q, R");
  for (const auto& [key, value] : document.items()) {
    (void)value;
    if (key != "A" && key != "B" && key != "Q" && key != "R" && key != "S" && key != "E" &&
        key != "G" && key != "name" && key != "description")
      throw InvalidInput(path + ": unknown field \"" + key + "\" (expected A, B, Q, R, S, E or G)");
  }
  auto required = [&](const char* field) -> const nlohmann::json& {
    if (!document.contains(field)) throw InvalidInput(path + ": missing field \"" + field + "\"");
    return document.at(field);
  };
  solvers::RiccatiProblem p;
  p.A = io::matrix_from_json(required("A"), "A");
  const Index n = p.A.rows();
  p.Q = io::matrix_from_json(required("Q"), "Q", n, n);
  if (document.contains("G")) {
    if (document.contains("B") || document.contains("R") || document.contains("S"))
      throw InvalidInput(path + ": G form: expected no B, R or S next to G");
    p.G = io::matrix_from_json(document.at("G"), "G", n, n);
  } else {
    p.B = io::matrix_from_json(required("B"), "B", n);
    const Index m = p.B.cols();
    p.R = io::matrix_from_json(required("R"), "R", m, m);
    if (document.contains("S")) p.S = io::matrix_from_json(document.at("S"), "S", n, m);
  }
  if (document.contains("E")) p.E = io::matrix_from_json(document.at("E"), "E", n, n);
  return p;
}

solvers::RiccatiProblem read_problem(const std::string& path) {
  const std::string text = io::read_file(path);
  try {
    return problem_from_json(io::parse_json(text), path);
  } catch (const InvalidInput& e) {
    const std::string what = e.what();
    if (what.rfind(path + ": ", 0) == 0) throw;
    throw InvalidInput(path + ": " + what);
  }
}

}  // namespace kestrel::cli
