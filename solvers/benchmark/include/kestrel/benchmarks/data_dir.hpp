// Where Kestrel's bundled data (the repository's data/: default configurations, FRFs, models,
// and the benchmark collections of data/README.md) is found at run time. No path outside the
// repository is compiled into a binary; an installed kestrel finds its own share/kestrel/data.
#pragma once

#include <filesystem>
#include <string_view>

namespace kestrel::benchmarks {

// The first that exists of: $KESTREL_DATA; <folder of the running executable>/../share/kestrel/data
// (an installed tree); the source tree's data/ (the build tree's binaries). Empty when none does.
std::filesystem::path bundled_data_dir();

// `explicit_dir` (a --data option) when not empty, else the environment variable `variable`
// when set and not empty, else bundled_data_dir() / collection ("slicot", "compleib", "rail").
// An empty result means "not found": callers say so and name --data and $KESTREL_DATA.
std::filesystem::path collection_dir(std::string_view collection,
                                     const std::filesystem::path& explicit_dir = {},
                                     const char* variable = nullptr);

}  // namespace kestrel::benchmarks
