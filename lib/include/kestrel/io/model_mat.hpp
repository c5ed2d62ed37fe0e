// MATLAB .mat model files (v4, v5, v7.3, read through io::MatReader): the variables A (n x n),
// B (n x m), C (p x n) and D (p x m), real double, and optionally Ts (a scalar, seconds; absent
// or 0: continuous), as MATLAB writes them with save('G.mat', '-struct', 'S') from
// S = struct('A', sys.A, 'B', sys.B, 'C', sys.C, 'D', sys.D, 'Ts', sys.Ts). Empty matrices may be
// 0 x 0 (a static gain's A, B, C). io::read_model picks this reader for a ".mat" extension.
#pragma once

#include <filesystem>

#include "kestrel/io/model_json.hpp"

namespace kestrel::io {

// Throws InvalidInput "<path>: ..." naming the variable, the expected and the actual shape;
// a missing variable lists the variables the file holds.
ModelFile read_model_mat(const std::filesystem::path& path);

}  // namespace kestrel::io
