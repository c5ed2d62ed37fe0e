#include "kestrel/io/structured_document.hpp"

#include <toml++/toml.h>
#include <yaml-cpp/eventhandler.h>
#include <yaml-cpp/yaml.h>

#include <cctype>
#include <charconv>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>
#include <string>

#include "kestrel/io/model_json.hpp"
#include "kestrel/base/format.hpp"
#include "kestrel/base/invalid_input.hpp"

namespace kestrel::io {
namespace {

std::string lowercase(std::string text) {
  for (char& c : text) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return text;
}

std::string where(const YAML::Mark& mark) {
  if (mark.is_null()) return "unknown position";
  return "line " + std::to_string(mark.line + 1) + ", column " + std::to_string(mark.column + 1);
}

// A plain (unquoted) YAML scalar typed the way YAML 1.2's core schema does, without the
// special floats: a configuration must not carry .inf or .nan.
nlohmann::json yaml_scalar(const YAML::Node& node) {
  const std::string& text = node.Scalar();
  if (node.Tag() == "!") return text;  // quoted: always a string
  if (text.empty() || text == "~" || text == "null" || text == "Null" || text == "NULL")
    return nullptr;
  if (text == "true" || text == "True" || text == "TRUE") return true;
  if (text == "false" || text == "False" || text == "FALSE") return false;
  const char* first = text.data();
  const char* last = text.data() + text.size();
  if (*first == '+') ++first;
  long long integer = 0;
  if (auto [end, error] = std::from_chars(first, last, integer);
      error == std::errc() && end == last)
    return integer;
  double real = 0.0;
  if (auto [end, error] = std::from_chars(first, last, real); error == std::errc() && end == last) {
    if (!std::isfinite(real))
      throw InvalidInput(where(node.Mark()) + ": number out of range: " + text);
    return real;
  }
  const std::string lower = lowercase(text);
  if (lower == ".inf" || lower == "-.inf" || lower == "+.inf" || lower == ".nan")
    throw InvalidInput(where(node.Mark()) + ": " + text + " is not allowed in a configuration");
  return text;
}

nlohmann::json from_yaml(const YAML::Node& node) {
  switch (node.Type()) {
    case YAML::NodeType::Null:
    case YAML::NodeType::Undefined:
      return nullptr;
    case YAML::NodeType::Scalar:
      return yaml_scalar(node);
    case YAML::NodeType::Sequence: {
      nlohmann::json out = nlohmann::json::array();
      for (const YAML::Node& item : node) out.push_back(from_yaml(item));
      return out;
    }
    case YAML::NodeType::Map: {
      nlohmann::json out = nlohmann::json::object();
      for (const auto& entry : node) {
        if (!entry.first.IsScalar())
          throw InvalidInput(where(entry.first.Mark()) + ": a mapping key must be a scalar");
        const std::string& key = entry.first.Scalar();
        if (out.contains(key))
          throw InvalidInput(where(entry.first.Mark()) + ": duplicate key \"" + key + "\"");
        out[key] = from_yaml(entry.second);
      }
      return out;
    }
  }
  return nullptr;
}

// A configuration needs no anchors or aliases, and one alias of an alias of ... expands
// exponentially ("billion laughs": ten lines, gigabytes of nodes). Scanning the parser's events
// before building any node refuses them, and a second document, which YAML::Load would ignore.
class AliasRefusal : public YAML::EventHandler {
 public:
  void OnDocumentStart(const YAML::Mark& mark) override {
    if (++documents_ > 1)
      throw InvalidInput(where(mark) + ": a second YAML document; a configuration is one document");
  }
  void OnDocumentEnd() override {}
  void OnNull(const YAML::Mark& mark, YAML::anchor_t anchor) override { check(mark, anchor); }
  void OnAlias(const YAML::Mark& mark, YAML::anchor_t) override { refuse(mark); }
  void OnScalar(const YAML::Mark& mark, const std::string&, YAML::anchor_t anchor,
                const std::string&) override {
    check(mark, anchor);
  }
  void OnSequenceStart(const YAML::Mark& mark, const std::string&, YAML::anchor_t anchor,
                       YAML::EmitterStyle::value) override {
    check(mark, anchor);
  }
  void OnSequenceEnd() override {}
  void OnMapStart(const YAML::Mark& mark, const std::string&, YAML::anchor_t anchor,
                  YAML::EmitterStyle::value) override {
    check(mark, anchor);
  }
  void OnMapEnd() override {}
  void OnAnchor(const YAML::Mark& mark, const std::string&) override { refuse(mark); }

 private:
  static void check(const YAML::Mark& mark, YAML::anchor_t anchor) {
    if (anchor != YAML::NullAnchor) refuse(mark);
  }
  [[noreturn]] static void refuse(const YAML::Mark& mark) {
    throw InvalidInput(where(mark) +
                       ": YAML anchors and aliases (& and *) are not allowed in a configuration");
  }
  int documents_ = 0;
};

nlohmann::json from_yaml_text(const std::string& text) {
  {
    std::istringstream stream(text);
    YAML::Parser parser(stream);
    AliasRefusal refusal;
    while (parser.HandleNextDocument(refusal)) {
    }
  }
  return from_yaml(YAML::Load(text));
}

std::string where(const toml::source_region& source) {
  return "line " + std::to_string(source.begin.line) + ", column " +
         std::to_string(source.begin.column);
}

nlohmann::json from_toml(const toml::node& node) {
  if (const toml::table* table = node.as_table()) {
    nlohmann::json out = nlohmann::json::object();
    for (const auto& [key, value] : *table) out[std::string(key.str())] = from_toml(value);
    return out;
  }
  if (const toml::array* array = node.as_array()) {
    nlohmann::json out = nlohmann::json::array();
    for (const toml::node& item : *array) out.push_back(from_toml(item));
    return out;
  }
  if (const auto* text = node.as_string()) return text->get();
  if (const auto* integer = node.as_integer()) return integer->get();
  if (const auto* real = node.as_floating_point()) {
    if (!std::isfinite(real->get()))
      throw InvalidInput(where(node.source()) + ": inf and nan are not allowed in a configuration");
    return real->get();
  }
  if (const auto* boolean = node.as_boolean()) return boolean->get();
  throw InvalidInput(where(node.source()) + ": dates and times are not configuration values");
}

}  // namespace

DocumentFormat document_format(const std::filesystem::path& path) {
  const std::string extension = lowercase(path.extension().string());
  if (extension == ".json") return DocumentFormat::json;
  if (extension == ".yaml" || extension == ".yml") return DocumentFormat::yaml;
  if (extension == ".toml") return DocumentFormat::toml;
  throw InvalidInput(path.string() + ": unknown configuration format \"" + extension +
                     "\" (expected .json, .yaml, .yml or .toml)");
}

nlohmann::json parse_document(std::string_view text, DocumentFormat format) {
  switch (format) {
    case DocumentFormat::json:
      return parse_json(text);
    case DocumentFormat::yaml:
      try {
        return from_yaml_text(std::string(text));
      } catch (const YAML::Exception& error) {
        throw InvalidInput("malformed YAML: " + where(error.mark) + ": " + error.msg);
      }
    case DocumentFormat::toml:
      try {
        return from_toml(toml::parse(text));
      } catch (const toml::parse_error& error) {
        throw InvalidInput("malformed TOML: " + where(error.source()) + ": " +
                           std::string(error.description()));
      }
  }
  return nullptr;
}

nlohmann::json read_document(const std::filesystem::path& path) {
  const DocumentFormat format = document_format(path);
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InvalidInput(path.string() + ": cannot open the file");
  std::ostringstream text;
  text << in.rdbuf();
  try {
    return parse_document(text.str(), format);
  } catch (const InvalidInput& error) {
    throw InvalidInput(path.string() + ": " + error.what());
  }
}

}  // namespace kestrel::io
