#include "kestrel/io/connect_config.hpp"

#include <string>
#include <vector>

#include "kestrel/io/json_fields.hpp"
#include "kestrel/io/structured_document.hpp"
#include "kestrel/lti/transfer_function.hpp"

namespace kestrel::io {

using nlohmann::json;

namespace {

std::string type_name(const json& value) { return value.type_name(); }

// Refuses near misses with the known name, then any other unknown field.
void reject_unknown(const json& object, std::initializer_list<std::string_view> known,
                    const std::string& prefix) {
  reject_near_miss_fields(object, known, prefix);
  for (const auto& [key, value] : object.items()) {
    bool found = false;
    for (std::string_view k : known) found = found || k == key;
    if (found) continue;
    std::string list;
    for (std::string_view k : known) list += (list.empty() ? "" : ", ") + std::string(k);
    throw_invalid(prefix + key, "unknown field (known: " + list + ")");
  }
}

const json& require_object(const json& value, const std::string& where) {
  if (!value.is_object()) throw_invalid(where, "expected an object, got " + type_name(value));
  return value;
}

// A name or a list of names.
std::vector<std::string> names(const json& value, const std::string& where) {
  if (value.is_string()) return {value.get<std::string>()};
  if (!value.is_array())
    throw_invalid(where, "expected a signal name or a list of them, got " + type_name(value));
  std::vector<std::string> list;
  for (std::size_t k = 0; k < value.size(); ++k) {
    if (!value[k].is_string())
      throw_invalid(where + "[" + std::to_string(k) + "]",
                    "expected a signal name, got " + type_name(value[k]));
    list.push_back(value[k].get<std::string>());
  }
  return list;
}

std::vector<std::string> required_names(const json& object, const char* key,
                                        const std::string& prefix) {
  const auto it = object.find(key);
  if (it == object.end()) throw_invalid(prefix + key, "missing (required)");
  return names(*it, prefix + key);
}

Vector coefficients(const json& value, const std::string& where) {
  if (!value.is_array() || value.empty())
    throw_invalid(where, "expected a non-empty list of coefficients (descending powers), got " +
                             value.dump());
  Vector c(static_cast<Index>(value.size()));
  for (std::size_t k = 0; k < value.size(); ++k) {
    if (!value[k].is_number())
      throw_invalid(where + "[" + std::to_string(k) + "]",
                    "expected a number, got " + type_name(value[k]));
    c(static_cast<Index>(k)) = value[k].get<double>();
  }
  return c;
}

double sample_time_field(const json& object, const std::string& prefix) {
  const auto it = object.find("Ts");
  if (it == object.end()) return 0.0;
  if (!it->is_number() || it->get<double>() < 0.0)
    throw_invalid(prefix + "Ts", "expected a sample time >= 0 (0: continuous), got " + it->dump());
  return it->get<double>();
}

lti::StateSpace block_model(const json& block, const std::string& prefix,
                            const std::filesystem::path& base) {
  const int kinds = int(block.contains("model")) + int(block.contains("gain")) +
                    int(block.contains("tf"));
  if (kinds != 1)
    throw_invalid(prefix.substr(0, prefix.size() - 1),
                  "expected exactly one of model (a file), gain (a matrix) or tf "
                  "({num, den}), got " + std::to_string(kinds));
  if (const auto it = block.find("model"); it != block.end()) {
    if (!it->is_string()) throw_invalid(prefix + "model", "expected a file path, got " +
                                                               type_name(*it));
    std::filesystem::path file = it->get<std::string>();
    if (file.is_relative()) file = base / file;
    if (block.contains("Ts"))
      throw_invalid(prefix + "Ts", "a model file carries its own sample time");
    try {
      return read_model(file).model;
    } catch (const InvalidInput& e) {
      throw_invalid(prefix + "model", e.what());
    } catch (const std::runtime_error& e) {  // the file cannot be opened
      throw_invalid(prefix + "model", e.what());
    }
  }
  const double ts = sample_time_field(block, prefix);
  if (const auto it = block.find("gain"); it != block.end()) {
    if (it->is_number()) return lti::StateSpace::gain(Matrix::Constant(1, 1, it->get<double>()), ts);
    Matrix K = matrix_from_json(*it, prefix + "gain");
    if (K.size() == 0) throw_invalid(prefix + "gain", "expected a non-empty matrix");
    return lti::StateSpace::gain(std::move(K), ts);
  }
  const json& tf = require_object(block["tf"], prefix + "tf");
  reject_unknown(tf, {"num", "den"}, prefix + "tf.");
  if (!tf.contains("num")) throw_invalid(prefix + "tf.num", "missing (required)");
  if (!tf.contains("den")) throw_invalid(prefix + "tf.den", "missing (required)");
  const Vector num = coefficients(tf["num"], prefix + "tf.num");
  const Vector den = coefficients(tf["den"], prefix + "tf.den");
  try {
    return lti::transfer_function(num, den, ts);
  } catch (const InvalidInput& e) {
    throw_invalid(prefix + "tf", e.what());
  }
}

Index partition_count(const json& document, const char* key) {
  const json& value = document[key];
  if (!value.is_number_integer() || value.get<long long>() < 0)
    throw_invalid(key, "expected a non-negative integer, got " + value.dump());
  return static_cast<Index>(value.get<long long>());
}

}  // namespace

ConnectConfig connect_config_from_json(const json& document, const std::filesystem::path& base) {
  require_object(document, "configuration");
  reject_unknown(document,
                 {"inputs", "outputs", "blocks", "sums", "ncon", "nmeas", "minimal", "name",
                  "description"},
                 "");
  ConnectConfig config;
  config.spec.inputs = required_names(document, "inputs", "");
  config.spec.outputs = required_names(document, "outputs", "");
  if (const auto it = document.find("blocks"); it != document.end()) {
    if (!it->is_array()) throw_invalid("blocks", "expected a list, got " + type_name(*it));
    for (std::size_t k = 0; k < it->size(); ++k) {
      const std::string prefix = "blocks[" + std::to_string(k) + "].";
      const json& block = require_object((*it)[k], "blocks[" + std::to_string(k) + "]");
      reject_unknown(block,
                     {"name", "model", "gain", "tf", "Ts", "inputs", "outputs", "description"},
                     prefix);
      std::string name = "#" + std::to_string(k + 1);
      if (const auto n = block.find("name"); n != block.end()) {
        if (!n->is_string() || n->get<std::string>().empty())
          throw_invalid(prefix + "name", "expected a non-empty string, got " + n->dump());
        name = n->get<std::string>();
      }
      config.spec.blocks.push_back({name, block_model(block, prefix, base),
                                    required_names(block, "inputs", prefix),
                                    required_names(block, "outputs", prefix)});
    }
  }
  if (const auto it = document.find("sums"); it != document.end()) {
    if (!it->is_array()) throw_invalid("sums", "expected a list of 'e = r - y' strings");
    for (std::size_t k = 0; k < it->size(); ++k) {
      const std::string where = "sums[" + std::to_string(k) + "]";
      if (!(*it)[k].is_string())
        throw_invalid(where, "expected a string such as 'e = r - y', got " +
                                 type_name((*it)[k]));
      try {
        config.spec.sums.push_back(lti::parse_sum((*it)[k].get<std::string>()));
      } catch (const InvalidInput& e) {
        throw_invalid(where, e.what());
      }
    }
  }
  if (document.contains("ncon") || document.contains("nmeas")) {
    if (!document.contains("ncon")) throw_invalid("ncon", "missing (required when nmeas is given)");
    if (!document.contains("nmeas")) throw_invalid("nmeas", "missing (required when ncon is given)");
    config.partition = PlantPartition{partition_count(document, "ncon"),
                                      partition_count(document, "nmeas")};
  }
  if (const auto it = document.find("minimal"); it != document.end()) {
    if (!it->is_boolean()) throw_invalid("minimal", "expected true or false, got " + it->dump());
    config.options.minimal = it->get<bool>();
  }
  return config;
}

ConnectConfig read_connect_config(const std::filesystem::path& path) {
  std::error_code error;
  if (!std::filesystem::is_regular_file(path, error))
    throw InvalidInput(path.string() + ": cannot open the configuration file");
  const json document = read_document(path);  // its messages start with the path
  try {
    return connect_config_from_json(document, path.parent_path());
  } catch (const InvalidInput& e) {
    throw InvalidInput(path.string() + ": " + e.what());
  }
}

}  // namespace kestrel::io
