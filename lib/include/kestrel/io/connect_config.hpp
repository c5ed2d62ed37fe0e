// The configuration of `kestrel connect` (docs/user-guide.md, "Interconnection"): blocks joined
// by named signals, read from JSON, YAML or TOML (io/structured_document.hpp: duplicate keys,
// YAML anchors and aliases refused) into an lti::ConnectSpec.
//
//   inputs: [r]                 # external inputs (a name or a list)
//   outputs: [y, e]             # external outputs
//   blocks:
//     - {name: G, model: G.json, inputs: u, outputs: y}         # model file (.json or .mat),
//     - {name: K, tf: {num: [2, 1], den: [1, 0]}, inputs: e, outputs: u}  # relative to the
//     - {name: F, gain: [[1, 0], [0, 2]], inputs: [a, b], outputs: f}     # config's folder
//   sums: ["e = r - y"]
//   ncon: 1                     # optional, both or neither: the hinfsyn partition
//   nmeas: 1
//   minimal: true               # optional (default true)
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>

#include "kestrel/io/model_json.hpp"
#include "kestrel/lti/connect.hpp"

namespace kestrel::io {

struct ConnectConfig {
  lti::ConnectSpec spec;
  lti::ConnectOptions options;
  std::optional<PlantPartition> partition;
};

// `base` resolves relative model paths. Throws InvalidInput naming the field
// ("blocks[1].tf.den: ..."); unknown fields are refused (near misses with the known name).
ConnectConfig connect_config_from_json(const nlohmann::json& document,
                                       const std::filesystem::path& base);
// Every message starts with the path.
ConnectConfig read_connect_config(const std::filesystem::path& path);

}  // namespace kestrel::io
