// JSON, YAML and TOML read into one JSON tree: the same document in the three formats gives the
// same tree, scalars keep their types, and malformed or unsupported input is named.
#include "kestrel/io/structured_document.hpp"

#include <gtest/gtest.h>

#include "kestrel/base/format.hpp"
#include "kestrel/base/invalid_input.hpp"

namespace kestrel::io {
namespace {

const char* kJson = R"({"weights": {"source": "measured_frf", "rho_gimbal": "auto",
  "rho_lens": 37.0, "max_order": 6, "gimbal_frf": ["a.csv", "b.csv"]},
  "controller": {"sample_time": 1e-4}, "flag": true, "none": null})";

const char* kYaml = R"(# the same document in YAML
weights:
  source: measured_frf
  rho_gimbal: auto
  rho_lens: 37.0
  max_order: 6
  gimbal_frf: [a.csv, b.csv]
controller:
  sample_time: 1e-4
flag: true
none: ~
)";

const char* kToml = R"(# the same document in TOML (no null in TOML: "none" left out)
flag = true
[weights]
source = "measured_frf"
rho_gimbal = "auto"
rho_lens = 37.0
max_order = 6
gimbal_frf = ["a.csv", "b.csv"]
[controller]
sample_time = 1e-4
)";

void expect_invalid(std::string_view text, DocumentFormat format, const std::string& fragment) {
  try {
    parse_document(text, format);
    ADD_FAILURE() << "accepted: " << text;
  } catch (const InvalidInput& error) {
    EXPECT_NE(std::string(error.what()).find(fragment), std::string::npos) << error.what();
  }
}

TEST(StructuredDocument, TheThreeFormatsGiveTheSameTree) {
  const nlohmann::json json = parse_document(kJson, DocumentFormat::json);
  const nlohmann::json yaml = parse_document(kYaml, DocumentFormat::yaml);
  nlohmann::json toml = parse_document(kToml, DocumentFormat::toml);
  EXPECT_EQ(yaml, json);
  toml["none"] = nullptr;
  EXPECT_EQ(toml, json);
  // Types survive: integers stay integers, 37.0 a float, "auto" a string.
  EXPECT_TRUE(yaml["weights"]["max_order"].is_number_integer());
  EXPECT_TRUE(yaml["weights"]["rho_lens"].is_number_float());
  EXPECT_TRUE(toml["weights"]["max_order"].is_number_integer());
  EXPECT_DOUBLE_EQ(yaml["controller"]["sample_time"].get<double>(), 1e-4);
}

TEST(StructuredDocument, QuotedYamlScalarsStayStrings) {
  const nlohmann::json doc = parse_document(
      "a: \"6\"\nb: 'true'\nc: 6\nd: true\ne: -2.5\nf: 0x10\n", DocumentFormat::yaml);
  EXPECT_EQ(doc["a"], "6");
  EXPECT_EQ(doc["b"], "true");
  EXPECT_EQ(doc["c"], 6);
  EXPECT_EQ(doc["d"], true);
  EXPECT_EQ(doc["e"], -2.5);
  EXPECT_EQ(doc["f"], "0x10");  // not a YAML 1.2 core-schema integer in this reader: a string
}

TEST(StructuredDocument, BadInputIsNamed) {
  expect_invalid("a: 1\na: 2\n", DocumentFormat::yaml, "line 2, column 1: duplicate key \"a\"");
  expect_invalid("a: [1, 2\n", DocumentFormat::yaml, "malformed YAML: line");
  expect_invalid("a: .inf\n", DocumentFormat::yaml, "not allowed");
  expect_invalid("? [1, 2]\n: x\n", DocumentFormat::yaml, "a mapping key must be a scalar");
  expect_invalid("a = 1\nb = \n", DocumentFormat::toml, "malformed TOML: line 2");
  expect_invalid("a = 1\na = 2\n", DocumentFormat::toml, "malformed TOML: line 2");
  expect_invalid("when = 2026-12-16\n", DocumentFormat::toml, "line 1, column 8: dates");
  expect_invalid("x = inf\n", DocumentFormat::toml, "not allowed");
  expect_invalid("{\"a\": 1,}", DocumentFormat::json, "malformed JSON");
  try {
    document_format("config.ini");
    ADD_FAILURE() << "accepted .ini";
  } catch (const InvalidInput& error) {
    EXPECT_NE(std::string(error.what()).find("unknown configuration format \".ini\""),
              std::string::npos)
        << error.what();
  }
  EXPECT_EQ(document_format("A.YML"), DocumentFormat::yaml);
}

}  // namespace
}  // namespace kestrel::io
