#include "kestrel/io/csv_table.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <sstream>

#include "kestrel/io/atomic_file.hpp"

namespace kestrel::io {

namespace {

std::string_view trim(std::string_view s) {
  const auto first = s.find_first_not_of(" \t\r");
  if (first == std::string_view::npos) return {};
  const auto last = s.find_last_not_of(" \t\r");
  return s.substr(first, last - first + 1);
}

std::vector<std::string_view> split(std::string_view line, char separator) {
  std::vector<std::string_view> fields;
  std::size_t start = 0;
  while (true) {
    const std::size_t end = line.find(separator, start);
    fields.push_back(trim(line.substr(start, end == std::string_view::npos ? end : end - start)));
    if (end == std::string_view::npos) break;
    start = end + 1;
  }
  return fields;
}

char detect_separator(std::string_view header) {
  for (char c : {'\t', ';', ','})
    if (header.find(c) != std::string_view::npos) return c;
  return ',';  // a single column
}

// The header record starting at `position` (RFC 4180: a field in double quotes may hold
// separators, doubled quotes and line breaks), its separator detected outside quotes. Advances
// `position` past the record and `line_number` by the line breaks inside quotes.
std::vector<std::string> parse_header(std::string_view text, std::size_t& position,
                                      std::size_t& line_number, char& separator,
                                      std::string_view source) {
  auto fail = [&](const std::string& what) {
    throw InvalidInput(std::string(source) + ":" + std::to_string(line_number) + ": " + what);
  };
  std::size_t end = position;
  std::string unquoted;  // what the separator is detected from
  for (bool quoted = false; end < text.size() && (quoted || text[end] != '\n'); ++end) {
    if (text[end] == '"')
      quoted = !quoted;
    else if (!quoted)
      unquoted += text[end];
    if (end + 1 == text.size() && quoted) fail("unterminated quote in the header");
  }
  separator = detect_separator(unquoted);
  const std::string_view record = text.substr(position, end - position);
  position = end + 1;
  std::vector<std::string> fields(1);
  bool quoted = false, was_quoted = false, after_quote = false;
  for (std::size_t k = 0; k < record.size(); ++k) {
    const char c = record[k];
    if (quoted) {
      if (c == '"' && k + 1 < record.size() && record[k + 1] == '"') {
        fields.back() += '"';
        ++k;
      } else if (c == '"') {
        quoted = false;
        after_quote = true;
      } else {
        if (c == '\n') ++line_number;
        fields.back() += c;
      }
    } else if (c == separator) {
      fields.emplace_back();
      was_quoted = after_quote = false;
    } else if (c == '"' && !was_quoted && trim(fields.back()).empty()) {
      fields.back().clear();
      quoted = was_quoted = true;
    } else if (after_quote && c != ' ' && c != '\t' && c != '\r') {
      fail("text after the closing quote of column " + std::to_string(fields.size()));
    } else if (!after_quote) {
      fields.back() += c;
    }
    if (k + 1 == record.size() || record[k + 1] == separator)
      if (!was_quoted) fields.back() = std::string(trim(fields.back()));
  }
  for (const auto& field : fields)
    if (field.empty()) fail("empty column name in the header");
  return fields;
}

}  // namespace

Index CsvTable::column(std::string_view name) const {
  for (std::size_t i = 0; i < header.size(); ++i)
    if (header[i] == name) return static_cast<Index>(i);
  std::string available;
  for (const auto& h : header) available += (available.empty() ? "" : ", ") + h;
  throw_invalid("csv", "no column named '" + std::string(name) + "' (columns: " + available + ")");
}

CsvTable parse_csv_table(std::string_view text, std::string_view source) {
  auto fail = [&](std::size_t line, const std::string& what) -> void {
    throw InvalidInput(std::string(source) + ":" + std::to_string(line) + ": " + what);
  };
  CsvTable table;
  std::vector<double> data;
  char separator = ',';
  std::size_t position = 0, line_number = 0, rows = 0;
  if (text.size() >= 3 && text.substr(0, 3) == "\xEF\xBB\xBF") position = 3;  // UTF-8 BOM
  while (position < text.size()) {
    const std::size_t start = position;
    const std::size_t end = std::min(text.find('\n', position), text.size());
    const std::string_view line = trim(text.substr(position, end - position));
    position = end + 1;
    ++line_number;
    if (line.empty() || line.front() == '#') continue;
    if (table.header.empty()) {
      position = start;
      table.header = parse_header(text, position, line_number, separator, source);
      continue;
    }
    const auto fields = split(line, separator);
    if (fields.size() != table.header.size()) {
      fail(line_number, "expected " + std::to_string(table.header.size()) + " columns, got " +
                            std::to_string(fields.size()));
    }
    for (std::size_t j = 0; j < fields.size(); ++j) {
      std::string field(fields[j]);
      if (separator == ';') std::replace(field.begin(), field.end(), ',', '.');
      double value = 0;
      const char* first = field.data();
      const char* last = field.data() + field.size();
      if (first != last && *first == '+') ++first;
      const auto [ptr, ec] = std::from_chars(first, last, value);
      if (field.empty() || ec != std::errc() || ptr != last) {
        fail(line_number, "column " + std::to_string(j + 1) + " ('" + table.header[j] +
                              "'): expected a number, got '" + std::string(fields[j]) + "'");
      }
      if (!std::isfinite(value)) {
        fail(line_number, "column " + std::to_string(j + 1) + " ('" + table.header[j] +
                              "'): value is not finite");
      }
      data.push_back(value);
    }
    ++rows;
  }
  if (table.header.empty()) fail(line_number, "empty file (expected a header row)");
  if (rows == 0) fail(line_number, "no data rows after the header");
  const Index cols = static_cast<Index>(table.header.size());
  table.values =
      Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
          data.data(), static_cast<Index>(rows), cols);
  return table;
}

CsvTable read_csv_table(const std::filesystem::path& path) {
  const std::string text = read_file(path);
  require_final_line_break(text, path.string());
  return parse_csv_table(text, path.string());
}

void require_final_line_break(std::string_view text, std::string_view source) {
  if (text.empty() || text.back() == '\n' || text.back() == '\r') return;
  const std::size_t lines = static_cast<std::size_t>(std::count(text.begin(), text.end(), '\n'));
  throw InvalidInput(std::string(source) + ":" + std::to_string(lines + 1) +
                     ": the last line has no line break: the file looks truncated (if it is "
                     "complete, end it with a newline)");
}

std::string quote_csv_field(std::string_view field) {
  // Quoted when the reader would otherwise split, trim or skip it: a separator it detects
  // (',' ';' tab), a quote, a line break, edge blanks, a leading '#' (a comment line).
  const bool plain = !field.empty() &&
                     field.find_first_of(",;\t\"\r\n") == std::string_view::npos &&
                     field.front() != ' ' && field.back() != ' ' && field.front() != '#';
  if (plain) return std::string(field);
  std::string out = "\"";
  for (char c : field) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + '"';
}

std::string format_csv_table(const std::vector<std::string>& header, const Matrix& values) {
  if (static_cast<Index>(header.size()) != values.cols()) {
    throw_invalid("header", "expected " + std::to_string(values.cols()) + " names, got " +
                                std::to_string(header.size()));
  }
  std::string out;
  for (std::size_t j = 0; j < header.size(); ++j) {
    if (j) out += ',';
    out += quote_csv_field(header[j]);
  }
  out += '\n';
  for (Index i = 0; i < values.rows(); ++i) {
    for (Index j = 0; j < values.cols(); ++j) {
      if (j) out += ',';
      out += format_double(values(i, j));
    }
    out += '\n';
  }
  return out;
}

}  // namespace kestrel::io
