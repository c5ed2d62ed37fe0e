// MATLAB .mat files (v4, v5 with or without compression, v7.3) read through matio, with every
// variable's declared size checked against the bytes that hold it before matio allocates
// anything. matio alone reads a truncated file with the missing data as zeros, and allocates
// whatever a corrupted dimension field declares (34 GB from a 1 KB file).
//
// v4 and v5: the file is walked element by element at opening (compressed elements are inflated
// once, without keeping the data); a file that ends inside an element, a compressed stream that
// does not end where its element does, or a numeric or sparse variable whose dimensions call for
// more (or fewer) stored values than its data subelements hold is refused, naming the variable.
// v7.3 (HDF5): HDF5 itself refuses truncated files; a variable may declare at most 1032 values
// per byte of the file (zlib's largest compression ratio).
#pragma once

#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

struct matvar_t;

namespace kestrel::io {

struct MatVariableFree {
  void operator()(matvar_t* variable) const;
};
using MatVariable = std::unique_ptr<matvar_t, MatVariableFree>;

class MatReader {
 public:
  // Opens and walks the file; throws InvalidInput "<path>: ..." when it cannot be read as a
  // .mat file or an element is truncated or inconsistent.
  explicit MatReader(const std::filesystem::path& path);
  ~MatReader();
  MatReader(const MatReader&) = delete;
  MatReader& operator=(const MatReader&) = delete;

  // The variable read whole, or nullptr when the file holds none of that name. Throws
  // InvalidInput "<path>: variable '<name>': ..." for a variable that is not a numeric or sparse
  // array, or whose declared size the file does not hold.
  MatVariable read(const std::string& name);

  // Names of the variables in the file, sorted (for messages that say what the file holds).
  std::vector<std::string> variable_names();

  const std::string& source() const { return source_; }
  std::uintmax_t file_size() const { return file_size_; }

  // What the walk learnt of one variable (v4, v5).
  struct Entry {
    int matlab_class = 0;  // mxDOUBLE_CLASS = 6, mxSPARSE_CLASS = 5, ... (matio's matio_classes)
    std::vector<std::size_t> dims;
    std::string problem;  // empty when the variable can be read
  };

 private:
  std::string source_;
  std::uintmax_t file_size_ = 0;
  bool walked_ = false;                 // false for v7.3: matio's HDF5 reader checks it
  std::map<std::string, Entry> entries_;  // the first variable of each name, as matio reads
  struct Handle;
  std::unique_ptr<Handle> handle_;
};

}  // namespace kestrel::io
