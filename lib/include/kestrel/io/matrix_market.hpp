// Matrix Market files (NIST exchange format) for sparse and dense real matrices.
//
// Reads "matrix coordinate real|integer|pattern general|symmetric|skew-symmetric" and
// "matrix array real|integer general|symmetric". Hand-written rather than Eigen's
// loadMarket because that returns only a bool and accepts truncated files silently;
// here every defect is reported with its line number.
#pragma once

#include <Eigen/SparseCore>
#include <filesystem>
#include <string_view>

#include "kestrel/base/format.hpp"
#include "kestrel/base/invalid_input.hpp"

namespace kestrel::io {

using SparseMatrix = Eigen::SparseMatrix<double>;

// Parses Matrix Market text (source names the file in messages).
SparseMatrix parse_matrix_market(std::string_view text, std::string_view source = "matrix market");
SparseMatrix read_matrix_market(const std::filesystem::path& path);

// Coordinate real general, values in shortest round-trip form; written atomically.
std::string format_matrix_market(const SparseMatrix& M);
void write_matrix_market(const std::filesystem::path& path, const SparseMatrix& M);

}  // namespace kestrel::io
