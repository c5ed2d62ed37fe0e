#include "kestrel/io/riccati_problem.hpp"

#include "kestrel/io/atomic_file.hpp"
#include "kestrel/io/model_json.hpp"

namespace kestrel::io {

solvers::RiccatiProblem riccati_problem_from_json(const nlohmann::json& document,
                                                  const std::string& path) {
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
  p.A = matrix_from_json(required("A"), "A");
  const Index n = p.A.rows();
  p.Q = matrix_from_json(required("Q"), "Q", n, n);
  if (document.contains("G")) {
    if (document.contains("B") || document.contains("R") || document.contains("S"))
      throw InvalidInput(path + ": G form: expected no B, R or S next to G");
    p.G = matrix_from_json(document.at("G"), "G", n, n);
  } else {
    p.B = matrix_from_json(required("B"), "B", n);
    const Index m = p.B.cols();
    p.R = matrix_from_json(required("R"), "R", m, m);
    if (document.contains("S")) p.S = matrix_from_json(document.at("S"), "S", n, m);
  }
  if (document.contains("E")) p.E = matrix_from_json(document.at("E"), "E", n, n);
  return p;
}

solvers::RiccatiProblem read_riccati_problem(const std::string& path) {
  const std::string text = read_file(path);
  try {
    return riccati_problem_from_json(parse_json(text), path);
  } catch (const InvalidInput& e) {
    const std::string what = e.what();
    if (what.rfind(path + ": ", 0) == 0) throw;
    throw InvalidInput(path + ": " + what);
  }
}

}  // namespace kestrel::io
