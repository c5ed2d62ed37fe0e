#include "kestrel/io/mat_file.hpp"

#include <matio.h>
#include <zlib.h>

#include <algorithm>
#include <bit>
#include <cstdint>
#include <cstring>
#include <fstream>

#include "kestrel/base/format.hpp"
#include "kestrel/base/invalid_input.hpp"

namespace kestrel::io {

void MatVariableFree::operator()(matvar_t* variable) const {
  if (variable) Mat_VarFree(variable);
}

struct MatReader::Handle {
  mat_t* file = nullptr;
  ~Handle() {
    if (file) Mat_Close(file);
  }
};

namespace {

[[noreturn]] void fail(const std::string& where, const std::string& what) {
  throw InvalidInput(where + ": " + what);
}

// zlib's largest compression ratio: no deflated variable holds more bytes per byte of file.
constexpr std::uintmax_t kMaxDeflateRatio = 1032;

// Data types of v5 elements (MathWorks, "MAT-File Format", table 1-1).
enum : std::uint32_t {
  miINT8 = 1, miUINT8 = 2, miINT16 = 3, miUINT16 = 4, miINT32 = 5, miUINT32 = 6, miSINGLE = 7,
  miDOUBLE = 9, miINT64 = 12, miUINT64 = 13, miMATRIX = 14, miCOMPRESSED = 15, miUTF8 = 16,
  miUTF16 = 17, miUTF32 = 18
};

std::uint64_t stored_size(std::uint32_t type) {
  switch (type) {
    case miINT8: case miUINT8: case miUTF8: return 1;
    case miINT16: case miUINT16: case miUTF16: return 2;
    case miINT32: case miUINT32: case miSINGLE: case miUTF32: return 4;
    case miDOUBLE: case miINT64: case miUINT64: return 8;
    default: return 0;
  }
}

bool is_numeric_class(int matlab_class) {
  return matlab_class >= MAT_C_DOUBLE && matlab_class <= MAT_C_UINT64;
}

std::string class_text(int matlab_class) {
  switch (matlab_class) {
    case MAT_C_CELL: return "a cell array";
    case MAT_C_STRUCT: return "a structure";
    case MAT_C_OBJECT: return "an object";
    case MAT_C_CHAR: return "a character array";
    case MAT_C_FUNCTION: return "a function handle";
    case MAT_C_OPAQUE: return "a MATLAB object (classdef, e.g. an frd or ss saved as such)";
    default: return "class " + std::to_string(matlab_class);
  }
}

std::string dims_text(const std::vector<std::size_t>& dims) {
  std::string out;
  for (std::size_t d : dims) out += (out.empty() ? "" : " x ") + std::to_string(d);
  return out;
}

// Element count of the dimensions, saturating at 2^62 (more than any file holds).
std::uint64_t element_count(const std::vector<std::size_t>& dims) {
  constexpr std::uint64_t kHuge = std::uint64_t{1} << 62;
  std::uint64_t count = 1;
  for (std::size_t d : dims) {
    if (d == 0) return 0;
    count = count > kHuge / d ? kHuge : count * d;
  }
  return count;
}

void silent_log(int, char*) {}  // matio's messages would add lines to stderr; errors are ours

// The bytes of one element, read at non-decreasing offsets.
class ElementBytes {
 public:
  virtual ~ElementBytes() = default;
  // Copies n bytes at offset; false when they lie past the end.
  virtual bool read(std::uint64_t offset, unsigned char* out, std::size_t n) = 0;
  // The element's length (a compressed one is inflated to its end, keeping nothing).
  virtual std::uint64_t size() = 0;
};

class FileBytes final : public ElementBytes {
 public:
  FileBytes(std::ifstream& file, std::uint64_t begin, std::uint64_t length)
      : file_(file), begin_(begin), length_(length) {}
  bool read(std::uint64_t offset, unsigned char* out, std::size_t n) override {
    if (offset > length_ || n > length_ - offset) return false;
    file_.clear();
    file_.seekg(static_cast<std::streamoff>(begin_ + offset));
    file_.read(reinterpret_cast<char*>(out), static_cast<std::streamsize>(n));
    return file_.gcount() == static_cast<std::streamsize>(n);
  }
  std::uint64_t size() override { return length_; }

 private:
  std::ifstream& file_;
  std::uint64_t begin_, length_;
};

class InflatedBytes final : public ElementBytes {
 public:
  InflatedBytes(std::ifstream& file, std::uint64_t begin, std::uint64_t length, std::string where)
      : file_(file), begin_(begin), length_(length), where_(std::move(where)) {
    if (inflateInit(&stream_) != Z_OK) fail(where_, "zlib cannot start");
  }
  ~InflatedBytes() override { inflateEnd(&stream_); }
  bool read(std::uint64_t offset, unsigned char* out, std::size_t n) override {
    std::size_t copied = 0;
    while (copied < n) {
      const std::uint64_t want = offset + copied;
      if (want < chunk_begin_) return false;  // behind the window: offsets must not decrease
      if (want < chunk_begin_ + chunk_length_) {
        const std::size_t at = static_cast<std::size_t>(want - chunk_begin_);
        const std::size_t take = std::min(n - copied, chunk_length_ - at);
        std::memcpy(out + copied, chunk_ + at, take);
        copied += take;
      } else if (!next_chunk()) {
        return false;
      }
    }
    return true;
  }
  std::uint64_t size() override {
    while (next_chunk()) {
    }
    return chunk_begin_ + chunk_length_;
  }

 private:
  // Inflates the next chunk into the window; false at the end of the stream.
  bool next_chunk() {
    if (ended_) return false;
    chunk_begin_ += chunk_length_;
    stream_.next_out = chunk_;
    stream_.avail_out = sizeof chunk_;
    while (stream_.avail_out > 0) {
      if (stream_.avail_in == 0) {
        const std::uint64_t left = length_ - consumed_;
        if (left == 0)
          fail(where_, "the compressed data end before their stream does (truncated or corrupt)");
        const std::size_t take = static_cast<std::size_t>(std::min<std::uint64_t>(left, sizeof input_));
        file_.clear();
        file_.seekg(static_cast<std::streamoff>(begin_ + consumed_));
        file_.read(reinterpret_cast<char*>(input_), static_cast<std::streamsize>(take));
        if (file_.gcount() != static_cast<std::streamsize>(take))
          fail(where_, "cannot read the compressed data");
        consumed_ += take;
        stream_.next_in = input_;
        stream_.avail_in = static_cast<uInt>(take);
      }
      const int status = inflate(&stream_, Z_NO_FLUSH);
      if (status == Z_STREAM_END) {
        ended_ = true;
        break;
      }
      if (status != Z_OK)
        fail(where_, std::string("corrupt compressed data (zlib: ") +
                         (stream_.msg ? stream_.msg : "error " + std::to_string(status)) + ")");
    }
    chunk_length_ = sizeof chunk_ - stream_.avail_out;
    return chunk_length_ > 0;
  }

  std::ifstream& file_;
  std::uint64_t begin_, length_, consumed_ = 0;
  std::string where_;
  z_stream stream_{};
  bool ended_ = false;
  unsigned char input_[1 << 16];
  unsigned char chunk_[1 << 16];
  std::uint64_t chunk_begin_ = 0;
  std::size_t chunk_length_ = 0;
};

struct Tag {
  std::uint32_t type = 0;
  std::uint64_t bytes = 0, data = 0, next = 0;
};

// Structures and cells nest miMATRIX elements; deeper than this is refused (the walk recurses).
constexpr int kMaxNesting = 16;

// Reads the subelements of one v5 miMATRIX element whose content is [base, base + length).
class MatrixParser {
 public:
  MatrixParser(ElementBytes& bytes, bool swap, std::uint64_t base, std::uint64_t length,
               std::string where, int depth = 0)
      : bytes_(bytes),
        swap_(swap),
        base_(base),
        end_(base + length),
        where_(std::move(where)),
        depth_(depth) {}

  std::uint32_t u32(std::uint64_t offset) {
    unsigned char b[4];
    if (!bytes_.read(offset, b, 4)) fail(where_, "ends inside its header (truncated)");
    std::uint32_t x = 0;
    std::memcpy(&x, b, 4);
    return swap_ ? __builtin_bswap32(x) : x;
  }

  Tag tag(std::uint64_t offset, const char* what) {
    Tag t;
    const std::uint32_t first = u32(offset);
    if ((first >> 16) != 0) {  // small data element: type, byte count and data in 8 bytes
      t.type = first & 0xffff;
      t.bytes = first >> 16;
      t.data = offset + 4;
      t.next = offset + 8;
      if (t.bytes > 4) fail(where_, std::string(what) + ": malformed small data element");
    } else {
      t.type = first;
      t.bytes = u32(offset + 4);
      t.data = offset + 8;
      t.next = t.data + ((t.bytes + 7) / 8) * 8;
    }
    if (t.data + t.bytes > end_)
      fail(where_, std::string(what) + " declares " + std::to_string(t.bytes) +
                       " bytes, more than its element holds (truncated or corrupt)");
    return t;
  }

  // Class, dimensions and name; then the data subelements checked against the dimensions.
  MatReader::Entry parse(std::string& name) {
    MatReader::Entry entry;
    const Tag flags = tag(base_, "array flags");
    if (flags.type != miUINT32 || flags.bytes != 8) fail(where_, "malformed array flags");
    const std::uint32_t word = u32(flags.data);
    entry.matlab_class = static_cast<int>(word & 0xff);
    const bool complex = (word & 0x0800) != 0;
    const Tag dims = tag(flags.next, "dimensions");
    if (dims.type != miINT32 || dims.bytes % 4 != 0 || dims.bytes < 8)
      fail(where_, "malformed dimensions");
    for (std::uint64_t k = 0; k < dims.bytes / 4; ++k) {
      const auto d = static_cast<std::int32_t>(u32(dims.data + 4 * k));
      if (d < 0) fail(where_, "negative dimension " + std::to_string(d));
      entry.dims.push_back(static_cast<std::size_t>(d));
    }
    const Tag name_tag = tag(dims.next, "array name");
    if (name_tag.type != miINT8 || name_tag.bytes > 4096) fail(where_, "malformed array name");
    name.resize(static_cast<std::size_t>(name_tag.bytes));
    if (!name.empty() &&
        !bytes_.read(name_tag.data, reinterpret_cast<unsigned char*>(name.data()), name.size()))
      fail(where_, "ends inside its name (truncated)");
    if (!name.empty()) where_ = where_ + " ('" + name + "')";  // fields and cells have none
    const std::uint64_t count = element_count(entry.dims);
    const std::string declared = dims_text(entry.dims);
    if (is_numeric_class(entry.matlab_class)) {
      const Tag real = values(name_tag.next, count, "real part", declared);
      if (complex) values(real.next, count, "imaginary part", declared);
    } else if (entry.matlab_class == MAT_C_SPARSE) {
      if (entry.dims.size() != 2) fail(where_, "a sparse array of rank " + std::to_string(entry.dims.size()));
      const Tag ir = tag(name_tag.next, "row indices");
      const std::uint64_t ir_size = stored_size(ir.type);
      if (ir_size == 0 || ir.bytes % ir_size != 0) fail(where_, "malformed row indices");
      const Tag jc = tag(ir.next, "column pointers");
      const std::uint64_t jc_size = stored_size(jc.type);
      if (jc_size == 0 || jc.bytes != jc_size * (entry.dims[1] + std::uint64_t{1}))
        fail(where_, "dimensions " + declared + " call for " + std::to_string(entry.dims[1] + 1) +
                         " column pointers, the file holds " +
                         std::to_string(jc_size ? jc.bytes / jc_size : 0) + " (corrupt)");
      const Tag pr = tag(jc.next, "values");
      const std::uint64_t pr_size = stored_size(pr.type);
      if (pr_size == 0 || pr.bytes % pr_size != 0 || pr.bytes / pr_size > ir.bytes / ir_size)
        fail(where_, "more values than row indices (corrupt)");
      if (complex) {
        const Tag pi = tag(pr.next, "imaginary values");
        const std::uint64_t pi_size = stored_size(pi.type);
        if (pi_size == 0 || pi.bytes / pi_size != pr.bytes / pr_size)
          fail(where_, "imaginary values do not match the real ones (corrupt)");
      }
    } else if (entry.matlab_class == MAT_C_CHAR) {
      characters(name_tag.next, count, declared);
    } else if (entry.matlab_class == MAT_C_STRUCT || entry.matlab_class == MAT_C_CELL) {
      nested(entry, name_tag.next, count);
    } else {
      entry.problem = "expected a numeric or sparse array, got " + class_text(entry.matlab_class);
    }
    return entry;
  }

 private:
  // A numeric data subelement must hold exactly one stored value per declared element.
  Tag values(std::uint64_t offset, std::uint64_t count, const char* what,
             const std::string& declared) {
    const Tag t = tag(offset, what);
    const std::uint64_t size = stored_size(t.type);
    if (size == 0) fail(where_, std::string(what) + ": unknown data type " + std::to_string(t.type));
    if (t.bytes % size != 0 || t.bytes / size != count)
      fail(where_, "dimensions " + declared + " declare " + std::to_string(count) +
                       " values, its " + what + " holds " + std::to_string(t.bytes / size) +
                       " (truncated or corrupt)");
    return t;
  }

  // Text: one stored value per character (UTF-16 / UCS-2 / 8-bit), or 1-4 bytes each in UTF-8.
  void characters(std::uint64_t offset, std::uint64_t count, const std::string& declared) {
    const Tag t = tag(offset, "characters");
    const std::uint64_t size = stored_size(t.type);
    if (size == 0) fail(where_, "characters: unknown data type " + std::to_string(t.type));
    const bool fits = t.type == miUTF8 ? t.bytes >= count && t.bytes <= 4 * count
                                       : t.bytes % size == 0 && t.bytes / size == count;
    if (!fits)
      fail(where_, "dimensions " + declared + " declare " + std::to_string(count) +
                       " characters, its data hold " + std::to_string(t.bytes) +
                       " bytes (truncated or corrupt)");
  }

  // A structure's field names, then (structures and cells alike) one miMATRIX element per
  // element (per field), each walked as a variable of its own.
  void nested(MatReader::Entry& entry, std::uint64_t offset, std::uint64_t count) {
    if (depth_ >= kMaxNesting)
      fail(where_, "structures or cells nested deeper than " + std::to_string(kMaxNesting));
    std::uint64_t per_element = 1;
    if (entry.matlab_class == MAT_C_STRUCT) {
      const Tag length = tag(offset, "field name length");
      if (length.type != miINT32 || length.bytes != 4) fail(where_, "malformed field name length");
      const std::uint32_t name_length = u32(length.data);
      const Tag names = tag(length.next, "field names");
      if (names.type != miINT8 || name_length == 0 || name_length > 4096 ||
          names.bytes % name_length != 0)
        fail(where_, "malformed field names");
      per_element = names.bytes / name_length;
      std::string all(static_cast<std::size_t>(names.bytes), '\0');
      if (!all.empty() &&
          !bytes_.read(names.data, reinterpret_cast<unsigned char*>(all.data()), all.size()))
        fail(where_, "ends inside its field names (truncated)");
      for (std::uint64_t k = 0; k < per_element; ++k) {
        const std::string field = all.substr(static_cast<std::size_t>(k * name_length), name_length);
        entry.fields.push_back(field.substr(0, field.find('\0')));
      }
      offset = names.next;
    }
    // Each element takes at least its 8-byte tag: a count the bytes cannot hold is corrupt.
    const std::uint64_t room = offset <= end_ ? (end_ - offset) / 8 : 0;
    if (count > room || (per_element > 0 && count > room / per_element))
      fail(where_, "declares " + std::to_string(count) + " elements of " +
                       std::to_string(per_element) + " field(s), its data hold at most " +
                       std::to_string(room) + " (truncated or corrupt)");
    for (std::uint64_t k = 0; k < count * per_element; ++k) {
      const std::string part =
          entry.matlab_class == MAT_C_STRUCT
              ? "field '" + entry.fields[static_cast<std::size_t>(k % per_element)] + "'"
              : "cell " + std::to_string(k + 1);
      const Tag t = tag(offset, part.c_str());
      if (t.type != miMATRIX) fail(where_, part + ": expected a matrix element");
      if (t.bytes > 0) {
        std::string ignored;
        MatrixParser inner(bytes_, swap_, t.data, t.bytes, where_ + " " + part, depth_ + 1);
        const MatReader::Entry element = inner.parse(ignored);
        if (entry.problem.empty() && !element.problem.empty())
          entry.problem = part + ": " + element.problem;
      }
      offset = t.next;
    }
  }

  ElementBytes& bytes_;
  bool swap_;
  std::uint64_t base_, end_;
  std::string where_;
  int depth_ = 0;
};

}  // namespace

MatReader::MatReader(const std::filesystem::path& path)
    : source_(path.string()), handle_(std::make_unique<Handle>()) {
  Mat_LogInitFunc("kestrel", silent_log);
  std::error_code error;
  if (!std::filesystem::is_regular_file(path, error)) fail(source_, "not a regular file");
  file_size_ = std::filesystem::file_size(path, error);
  if (file_size_ == 0) fail(source_, "empty file");
  handle_->file = Mat_Open(source_.c_str(), MAT_ACC_RDONLY);
  if (!handle_->file) fail(source_, "cannot open as a MATLAB .mat file (v4, v5 or v7.3)");
  const mat_ft version = Mat_GetVersion(handle_->file);
  if (version == MAT_FT_MAT73) return;  // HDF5: its library checks the file's structure
  std::ifstream file(path, std::ios::binary);
  if (!file) fail(source_, "cannot open for reading");
  walked_ = true;
  const std::uint64_t size = file_size_;
  FileBytes whole(file, 0, size);
  auto record = [&](std::string name, Entry entry) { entries_.emplace(std::move(name), entry); };

  if (version == MAT_FT_MAT4) {
    // Each variable: type, rows, columns, imaginary flag, name length (int32), name, data.
    std::uint64_t offset = 0;
    for (int k = 1; offset < size; ++k) {
      const std::string where = source_ + ": variable " + std::to_string(k) + " (at byte " +
                                std::to_string(offset) + ")";
      unsigned char raw[20];
      if (!whole.read(offset, raw, 20)) fail(where, "truncated header");
      std::uint32_t h[5];
      std::memcpy(h, raw, 20);
      if (h[0] > 4052)
        for (auto& x : h) x = __builtin_bswap32(x);
      const std::uint32_t precision = (h[0] / 10) % 10, kind = h[0] % 10;
      constexpr std::uint64_t kSizes[] = {8, 4, 4, 2, 2, 1};
      if (precision > 5 || kind > 2 || (h[0] / 100) % 10 != 0) fail(where, "malformed type field");
      const std::uint64_t data = std::uint64_t{h[1]} * h[2] * kSizes[precision] * (h[3] ? 2 : 1);
      const std::uint64_t need = 20 + std::uint64_t{h[4]} + data;
      if (need > size - offset)
        fail(where, "declares " + std::to_string(h[1]) + " x " + std::to_string(h[2]) + " (" +
                        std::to_string(need) + " bytes), the file holds " +
                        std::to_string(size - offset) + " from there (truncated or corrupt)");
      std::string name(h[4], '\0');
      whole.read(offset + 20, reinterpret_cast<unsigned char*>(name.data()), name.size());
      name = name.substr(0, name.find('\0'));
      Entry entry;
      entry.matlab_class = kind == 2 ? MAT_C_SPARSE : MAT_C_DOUBLE;
      if (kind == 0) entry.dims = {h[1], h[2]};
      if (kind == 1) entry.problem = "expected a numeric or sparse array, got text";
      record(name, entry);
      offset += need;
    }
    return;
  }

  // v5: a 128-byte header (its last two bytes give the byte order), then tagged elements.
  unsigned char header[128];
  if (!whole.read(0, header, 128)) fail(source_, "shorter than a .mat header (128 bytes)");
  const bool little = header[126] == 'I' && header[127] == 'M';
  const bool swap = little != (std::endian::native == std::endian::little);
  std::uint64_t offset = 128;
  for (int k = 1; offset < size; ++k) {
    const std::string where = source_ + ": variable " + std::to_string(k) + " (at byte " +
                              std::to_string(offset) + ")";
    if (size - offset < 8)
      fail(where, std::to_string(size - offset) +
                      " trailing bytes, too few for an element tag (truncated)");
    unsigned char raw[8];
    whole.read(offset, raw, 8);
    std::uint32_t type = 0, bytes = 0;
    std::memcpy(&type, raw, 4);
    std::memcpy(&bytes, raw + 4, 4);
    if (swap) type = __builtin_bswap32(type), bytes = __builtin_bswap32(bytes);
    const std::uint64_t data = offset + 8;
    if (bytes > size - data)
      fail(where, "declares " + std::to_string(bytes) + " bytes, the file holds " +
                      std::to_string(size - data) + " after its tag (truncated)");
    std::string name;
    if (type == miMATRIX) {
      FileBytes element(file, data, bytes);
      if (bytes > 0) {
        Entry entry = MatrixParser(element, swap, 0, bytes, where).parse(name);
        record(name, entry);
      }
      offset = data + (std::uint64_t{bytes} + 7) / 8 * 8;
    } else if (type == miCOMPRESSED) {
      InflatedBytes element(file, data, bytes, where);
      MatrixParser outer(element, swap, 0, 8, where);
      const std::uint32_t inner_type = outer.u32(0), inner_bytes = outer.u32(4);
      if (inner_type != miMATRIX) fail(where, "compressed data do not hold a matrix");
      if (inner_bytes > 0) {
        Entry entry = MatrixParser(element, swap, 8, inner_bytes, where).parse(name);
        record(name, entry);
      }
      if (element.size() < 8 + std::uint64_t{inner_bytes})
        fail(where + " ('" + name + "')",
             "its compressed data inflate to fewer bytes than its header declares (corrupt)");
      offset = data + bytes;
    } else {
      offset = data + (std::uint64_t{bytes} + 7) / 8 * 8;  // not a variable: skipped
    }
  }
}

MatReader::~MatReader() = default;

MatVariable MatReader::read(const std::string& name) { return read_variable(name, false); }

MatVariable MatReader::read_any(const std::string& name) { return read_variable(name, true); }

std::vector<std::string> MatReader::variable_names() {
  std::vector<std::string> names;
  if (walked_) {
    for (const auto& [name, entry] : entries_) names.push_back(name);
    return names;
  }
  Mat_Rewind(handle_->file);
  while (MatVariable info{Mat_VarReadNextInfo(handle_->file)}) {
    if (info->name != nullptr) names.emplace_back(info->name);
  }
  Mat_Rewind(handle_->file);
  std::sort(names.begin(), names.end());
  return names;
}

int MatReader::matlab_class(const std::string& name) {
  if (walked_) {
    const auto it = entries_.find(name);
    return it == entries_.end() ? 0 : it->second.matlab_class;
  }
  MatVariable info(Mat_VarReadInfo(handle_->file, name.c_str()));
  return info ? static_cast<int>(info->class_type) : 0;
}

std::string MatReader::describe(const std::string& name) {
  std::vector<std::size_t> dims;
  int matlab_class = 0;
  std::vector<std::string> fields;
  if (walked_) {
    const auto it = entries_.find(name);
    if (it == entries_.end()) return name;
    dims = it->second.dims;
    matlab_class = it->second.matlab_class;
    fields = it->second.fields;
  } else {
    MatVariable info(Mat_VarReadInfo(handle_->file, name.c_str()));
    if (!info) return name;
    dims.assign(info->dims, info->dims + info->rank);
    matlab_class = info->class_type;
    if (matlab_class == MAT_C_STRUCT) {
      char* const* list = Mat_VarGetStructFieldnames(info.get());
      for (unsigned k = 0; list != nullptr && k < Mat_VarGetNumberOfFields(info.get()); ++k)
        fields.emplace_back(list[k] ? list[k] : "");
    }
  }
  std::string text = name + " (" + dims_text(dims);
  if (matlab_class == MAT_C_STRUCT) {
    text += " struct:";
    for (std::size_t k = 0; k < fields.size(); ++k) text += (k ? ", " : " ") + fields[k];
  } else if (!is_numeric_class(matlab_class) && matlab_class != MAT_C_SPARSE) {
    text += " " + class_text(matlab_class);
  }
  return text + ")";
}

MatVariable MatReader::read_variable(const std::string& name, bool any_class) {
  const std::string where = source_ + ": variable '" + name + "'";
  auto readable = [&](int matlab_class) {
    return is_numeric_class(matlab_class) || matlab_class == MAT_C_SPARSE ||
           (any_class && (matlab_class == MAT_C_CHAR || matlab_class == MAT_C_STRUCT ||
                          matlab_class == MAT_C_CELL));
  };
  const Entry* entry = nullptr;
  if (walked_) {
    const auto it = entries_.find(name);
    if (it == entries_.end()) return nullptr;
    entry = &it->second;
    if (!readable(entry->matlab_class))
      fail(where, "expected a numeric or sparse array, got " + class_text(entry->matlab_class));
    if (!entry->problem.empty()) fail(where, entry->problem);
  } else {
    MatVariable info(Mat_VarReadInfo(handle_->file, name.c_str()));
    if (!info) return nullptr;
    if (!readable(info->class_type))
      fail(where, "expected a numeric or sparse array, got " + class_text(info->class_type));
    std::vector<std::size_t> dims(info->dims, info->dims + info->rank);
    const std::uint64_t count = element_count(dims);
    if (info->class_type != MAT_C_SPARSE && count / kMaxDeflateRatio > file_size_)
      fail(where, "dimensions " + dims_text(dims) + " declare " + std::to_string(count) +
                      " values, more than a " + std::to_string(file_size_) +
                      "-byte file can hold (corrupt)");
  }
  MatVariable variable(Mat_VarRead(handle_->file, name.c_str()));
  if (!variable) fail(where, "matio cannot read it");
  if (entry != nullptr) {
    const std::vector<std::size_t> dims(variable->dims, variable->dims + variable->rank);
    if (variable->class_type != entry->matlab_class || (!entry->dims.empty() && dims != entry->dims))
      fail(where, "matio read " + dims_text(dims) + " where the file declares " +
                      dims_text(entry->dims));
  }
  return variable;
}

}  // namespace kestrel::io
