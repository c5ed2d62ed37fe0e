// Sparse descriptor models (lti::SparseStateSpace) from files:
//
//   MATLAB .mat (v5 or v7.3, read by matio): variables A, B, C and optionally E, D, each
//     sparse or full real double (the Oberwolfach / MORwiki layout, e.g. data/rail);
//   Matrix Market: <base>.A, <base>.B, <base>.C and optionally <base>.E, <base>.D (the
//     Oberwolfach benchmark naming), each coordinate or array, read as stored;
//   Kestrel JSON (docs/formats.md): {"A_mtx": "a.mtx", "E_mtx": "e.mtx", "B": [[..]], "C": ..}
//     where each of A, E, B, C, D is inline ("A") or a Matrix Market file ("A_mtx", relative
//     to the JSON file's folder).
//
// Every error names the file and the variable.
#pragma once

#include <filesystem>

#include "kestrel/lti/sparse_state_space.hpp"

namespace kestrel::io {

// True for a ".mat" path, a base whose "<base>.A" file exists, or a ".json" model with
// "A_mtx" or "E_mtx".
bool is_sparse_model_path(const std::filesystem::path& path);

lti::SparseStateSpace read_sparse_model(const std::filesystem::path& path);

}  // namespace kestrel::io
