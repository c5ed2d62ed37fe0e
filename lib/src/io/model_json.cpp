#include "kestrel/io/model_json.hpp"

#include <cctype>
#include <cmath>
#include <functional>
#include <set>
#include <sstream>
#include <vector>

#include "kestrel/io/atomic_file.hpp"
#include "kestrel/io/json_fields.hpp"
#include "kestrel/io/model_mat.hpp"

namespace kestrel::io {

using nlohmann::json;

namespace {

std::string type_name(const json& value) {
  return value.is_null() ? "null (NaN and Inf are not JSON numbers)" : value.type_name();
}

std::string shape_text(Index rows, Index cols) {
  return std::to_string(rows) + " x " + std::to_string(cols);
}

const json* find_field(const json& document, const char* field) {
  auto it = document.find(field);
  return it == document.end() ? nullptr : &*it;
}

const json& require_field(const json& document, const char* field) {
  const json* value = find_field(document, field);
  if (value == nullptr) throw_invalid(field, "missing (required)");
  return *value;
}

// A non-negative integer dimension field, or -1 when absent.
Index optional_dimension(const json& document, const char* field) {
  const json* value = find_field(document, field);
  if (value == nullptr) return -1;
  if (!value->is_number_integer() || value->get<long long>() < 0) {
    throw_invalid(field, "expected a non-negative integer, got " + value->dump());
  }
  return static_cast<Index>(value->get<long long>());
}

Index required_dimension(const json& document, const char* field) {
  const Index value = optional_dimension(document, field);
  if (value < 0) throw_invalid(field, "missing (required)");
  return value;
}

// First known value among the candidates (-1 entries are unknown).
Index first_known(std::initializer_list<Index> candidates) {
  for (Index c : candidates)
    if (c >= 0) return c;
  return -1;
}

Index rows_of(const json& value) {
  return value.is_array() && !value.empty() ? static_cast<Index>(value.size()) : -1;
}

Index cols_of(const json& value) {
  if (!value.is_array() || value.empty() || !value.front().is_array()) return -1;
  return static_cast<Index>(value.front().size());
}

std::vector<std::string> names_field(const json& document, const char* field) {
  const json* value = find_field(document, field);
  if (value == nullptr) return {};
  if (!value->is_array())
    throw_invalid(field, "expected an array of strings, got " + type_name(*value));
  std::vector<std::string> names;
  for (std::size_t i = 0; i < value->size(); ++i) {
    if (!(*value)[i].is_string()) {
      throw_invalid(field, "entry " + std::to_string(i) + ": expected a string, got " +
                               type_name((*value)[i]));
    }
    names.push_back((*value)[i].get<std::string>());
  }
  return names;
}

// A declared dimension must be carried by data: an entry of a matrix it sizes, or (for inputs
// and outputs) one name each. Otherwise a 60-byte file could declare 10^12 inputs.
void require_carried(const char* field, Index dimension, std::initializer_list<const Matrix*> users,
                     std::size_t names, const char* matrices) {
  if (dimension == 0 || static_cast<Index>(names) == dimension) return;
  for (const Matrix* M : users)
    if (M->size() > 0) return;
  throw_invalid(field, std::to_string(dimension) + " declared, but " + matrices +
                           " are empty and no names are given: a dimension needs its data");
}

ModelFile kestrel_model_from_json(const json& document) {
  reject_near_miss_fields(document, {"A", "B", "C", "D", "Ts", "n", "m", "p", "inputs", "outputs",
                                     "ncon", "nmeas", "name", "description"});
  const json& a = require_field(document, "A");
  const json& b = require_field(document, "B");
  const json& c = require_field(document, "C");
  const json& d = require_field(document, "D");
  const Index n =
      first_known({optional_dimension(document, "n"), rows_of(a), rows_of(b), cols_of(c), 0});
  const Index m = first_known({optional_dimension(document, "m"), cols_of(b), cols_of(d), 0});
  const Index p = first_known({optional_dimension(document, "p"), rows_of(c), rows_of(d), 0});
  Matrix A = matrix_from_json(a, "A", n, n);
  Matrix B = matrix_from_json(b, "B", n, m);
  Matrix C = matrix_from_json(c, "C", p, n);
  Matrix D = matrix_from_json(d, "D", p, m);

  std::vector<std::string> inputs = names_field(document, "inputs");
  std::vector<std::string> outputs = names_field(document, "outputs");
  require_carried("n", n, {&A, &B, &C}, 0, "A, B and C");
  require_carried("m", m, {&B, &D}, inputs.size(), "B and D");
  require_carried("p", p, {&C, &D}, outputs.size(), "C and D");

  double sample_time = 0.0;
  if (const json* ts = find_field(document, "Ts")) {
    if (!ts->is_number()) throw_invalid("Ts", "expected a number, got " + type_name(*ts));
    sample_time = ts->get<double>();
  }
  ModelFile file{
      lti::StateSpace(std::move(A), std::move(B), std::move(C), std::move(D), sample_time,
                      std::move(inputs), std::move(outputs)),
      std::nullopt, "kestrel", ""};
  const Index ncon = optional_dimension(document, "ncon");
  const Index nmeas = optional_dimension(document, "nmeas");
  if (ncon >= 0 || nmeas >= 0) {
    if (ncon < 0) throw_invalid("ncon", "missing (required when nmeas is given)");
    if (nmeas < 0) throw_invalid("nmeas", "missing (required when ncon is given)");
    if (ncon > m)
      throw_invalid("ncon",
                    "expected at most m = " + std::to_string(m) + ", got " + std::to_string(ncon));
    if (nmeas > p)
      throw_invalid("nmeas",
                    "expected at most p = " + std::to_string(p) + ", got " + std::to_string(nmeas));
    file.partition = PlantPartition{ncon, nmeas};
  }
  return file;
}

// COMPleib: x' = A x + B1 w + B u; z = C1 x + D11 w + D12 u; y = C x + D21 w (D22 = 0).
ModelFile compleib_from_json(const json& document) {
  reject_near_miss_fields(document, {"nx", "nw", "nu", "nz", "ny", "A", "B1", "B", "C1", "C", "D11",
                                     "D12", "D21", "name", "source", "description"});
  const Index nx = required_dimension(document, "nx");
  const Index nw = required_dimension(document, "nw");
  const Index nu = required_dimension(document, "nu");
  const Index nz = required_dimension(document, "nz");
  const Index ny = required_dimension(document, "ny");
  const Matrix A = matrix_from_json(require_field(document, "A"), "A", nx, nx);
  const Matrix B1 = matrix_from_json(require_field(document, "B1"), "B1", nx, nw);
  const Matrix B2 = matrix_from_json(require_field(document, "B"), "B", nx, nu);
  const Matrix C1 = matrix_from_json(require_field(document, "C1"), "C1", nz, nx);
  const Matrix C2 = matrix_from_json(require_field(document, "C"), "C", ny, nx);
  const Matrix D11 = matrix_from_json(require_field(document, "D11"), "D11", nz, nw);
  const Matrix D12 = matrix_from_json(require_field(document, "D12"), "D12", nz, nu);
  const Matrix D21 = matrix_from_json(require_field(document, "D21"), "D21", ny, nw);
  require_carried("nw", nw, {&B1, &D11, &D21}, 0, "B1, D11 and D21");
  require_carried("nu", nu, {&B2, &D12}, 0, "B and D12");
  require_carried("nz", nz, {&C1, &D11, &D12}, 0, "C1, D11 and D12");
  require_carried("ny", ny, {&C2, &D21}, 0, "C and D21");

  Matrix B(nx, nw + nu), C(nz + ny, nx), D = Matrix::Zero(nz + ny, nw + nu);
  B << B1, B2;
  C << C1, C2;
  D.topLeftCorner(nz, nw) = D11;
  D.topRightCorner(nz, nu) = D12;
  D.bottomLeftCorner(ny, nw) = D21;
  std::vector<std::string> inputs = lti::default_names("w", nw);
  for (auto& u : lti::default_names("u", nu)) inputs.push_back(u);
  std::vector<std::string> outputs = lti::default_names("z", nz);
  for (auto& y : lti::default_names("y", ny)) outputs.push_back(y);
  ModelFile file{lti::StateSpace(A, B, C, D, 0.0, inputs, outputs), PlantPartition{nu, ny},
                 "compleib", ""};
  return file;
}

}  // namespace

Matrix matrix_from_json(const json& value, std::string_view field, Index rows, Index cols) {
  const std::string name(field);
  if (!value.is_array()) {
    throw_invalid(name, "expected a row-major nested array, got " + type_name(value));
  }
  if (value.empty()) {
    const Index r = std::max<Index>(rows, 0), c = std::max<Index>(cols, 0);
    if (r != 0 && c != 0) throw_invalid(name, "expected " + shape_text(r, c) + ", got []");
    return Matrix(r, c);
  }
  const Index data_rows = static_cast<Index>(value.size());
  if (!value.front().is_array()) {
    throw_invalid(name, "expected a row-major nested array such as [[1, 2]], got a flat array");
  }
  const Index data_cols = static_cast<Index>(value.front().size());
  if ((rows >= 0 && data_rows != rows) || (cols >= 0 && data_cols != cols)) {
    throw_invalid(name, "expected " +
                            shape_text(rows >= 0 ? rows : data_rows, cols >= 0 ? cols : data_cols) +
                            ", got " + shape_text(data_rows, data_cols));
  }
  Matrix M(data_rows, data_cols);
  for (Index i = 0; i < data_rows; ++i) {
    const json& row = value[static_cast<std::size_t>(i)];
    if (!row.is_array()) {
      throw_invalid(name,
                    "row " + std::to_string(i) + ": expected an array, got " + type_name(row));
    }
    if (static_cast<Index>(row.size()) != data_cols) {
      throw_invalid(name, "row " + std::to_string(i) + " has " + std::to_string(row.size()) +
                              " entries, expected " + std::to_string(data_cols) +
                              " (ragged matrix)");
    }
    for (Index j = 0; j < data_cols; ++j) {
      const json& entry = row[static_cast<std::size_t>(j)];
      const std::string where = "entry (" + std::to_string(i) + ", " + std::to_string(j) + ")";
      if (!entry.is_number())
        throw_invalid(name, where + ": expected a number, got " + type_name(entry));
      const double x = entry.get<double>();
      if (!std::isfinite(x)) throw_invalid(name, where + " is not finite (overflows a double)");
      M(i, j) = x;
    }
  }
  return M;
}

json matrix_to_json(const Matrix& M) {
  json rows = json::array();
  for (Index i = 0; i < M.rows(); ++i) {
    json row = json::array();
    for (Index j = 0; j < M.cols(); ++j) row.push_back(M(i, j));
    rows.push_back(std::move(row));
  }
  return rows;
}

ModelFile model_from_json(const json& document) {
  if (!document.is_object()) {
    throw_invalid("model", "expected a JSON object, got " + type_name(document));
  }
  ModelFile file = (document.contains("nx") && document.contains("B1"))
                       ? compleib_from_json(document)
                       : kestrel_model_from_json(document);
  if (const json* name = find_field(document, "name"); name != nullptr && name->is_string()) {
    file.name = name->get<std::string>();
  }
  return file;
}

namespace {

// Rejects a key seen twice in one object (nlohmann keeps the last: a second "A" would silently
// replace the first). One key set per open object; the path names where the repeat is.
class DuplicateKeyCheck {
 public:
  bool operator()(int /*depth*/, json::parse_event_t event, json& parsed) {
    switch (event) {
      case json::parse_event_t::object_start:
        open_.emplace_back();
        break;
      case json::parse_event_t::key: {
        Open& object = open_.back();
        object.key = parsed.get<std::string>();
        if (!object.seen.insert(object.key).second) {
          std::string path;
          for (std::size_t k = 0; k + 1 < open_.size(); ++k) path += "/" + open_[k].key;
          throw InvalidInput("duplicate key \"" + object.key + "\" in the object at " +
                             (path.empty() ? "the top level" : path));
        }
        break;
      }
      case json::parse_event_t::object_end:
        open_.pop_back();
        break;
      default:
        break;
    }
    return true;
  }

 private:
  struct Open {
    std::set<std::string> seen;
    std::string key;  // the latest key: the path to a nested object
  };
  std::vector<Open> open_;
};

}  // namespace

json parse_json(std::string_view text) {
  try {
    DuplicateKeyCheck check;
    return json::parse(text.begin(), text.end(), std::ref(check));
  } catch (const json::exception& e) {  // parse_error, or out_of_range for 1e999
    // Drop nlohmann's "[json.exception.parse_error.101] " prefix: users want the position.
    std::string what = e.what();
    if (auto pos = what.find("] ");
        what.rfind("[json.exception", 0) == 0 && pos != std::string::npos) {
      what = what.substr(pos + 2);
    }
    throw InvalidInput("malformed JSON: " + what);
  }
}

ModelFile read_model(const std::filesystem::path& path) {
  // The one place that picks a model reader: by extension.
  std::string extension = path.extension().string();
  for (char& c : extension) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (extension == ".mat") return read_model_mat(path);
  const std::string text = read_file(path);
  try {
    return model_from_json(parse_json(text));
  } catch (const InvalidInput& e) {
    throw InvalidInput(path.string() + ": " + e.what());
  }
}

json model_to_json(const lti::StateSpace& model, const std::optional<PlantPartition>& partition) {
  json document;
  document["A"] = matrix_to_json(model.A());
  document["B"] = matrix_to_json(model.B());
  document["C"] = matrix_to_json(model.C());
  document["D"] = matrix_to_json(model.D());
  document["Ts"] = model.sample_time();
  document["n"] = model.num_states();
  document["m"] = model.num_inputs();
  document["p"] = model.num_outputs();
  document["inputs"] = model.input_names();
  document["outputs"] = model.output_names();
  if (partition) {
    document["ncon"] = partition->ncon;
    document["nmeas"] = partition->nmeas;
  }
  return document;
}

void write_model(const std::filesystem::path& path, const lti::StateSpace& model,
                 const std::optional<PlantPartition>& partition) {
  write_file_atomically(path, model_to_json(model, partition).dump(1) + "\n");
}

}  // namespace kestrel::io
