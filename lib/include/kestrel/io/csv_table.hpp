// Numeric CSV tables with one header row: time series for lsim, responses, FRF data.
//
// Separator ',' ';' or tab, detected from the header. With ';' a decimal comma is
// accepted (European locale exports). Lines starting with '#' and blank lines are
// skipped. Every value must be a finite number.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "kestrel/base/format.hpp"
#include "kestrel/base/invalid_input.hpp"

namespace kestrel::io {

struct CsvTable {
  std::vector<std::string> header;
  Matrix values;  // rows x header.size()

  // Index of the named column; throws InvalidInput listing the available names.
  Index column(std::string_view name) const;
};

// Throws InvalidInput "<source>:<line>: ..." naming the line and column of a defect.
CsvTable parse_csv_table(std::string_view text, std::string_view source = "csv");
// Reads the file and requires its last line to end with a line break (see below).
CsvTable read_csv_table(const std::filesystem::path& path);

// A data file read from disk must end with a line break: a file cut inside its last number
// ("1.2345" -> "1.23") would otherwise parse as different, valid data. Every text writer ends
// its last line; a hand-edited file missing it is refused with a message saying how to fix it.
// Empty text passes (the parsers name that defect themselves).
void require_final_line_break(std::string_view text, std::string_view source);

// The field as RFC 4180 writes it: as it is, or in double quotes (inner quotes doubled) when it
// holds a separator, quote or line break, starts with '#', has edge blanks or is empty.
std::string quote_csv_field(std::string_view field);

// Header row (names quoted by quote_csv_field), then one row per matrix row in shortest
// round-trip form.
std::string format_csv_table(const std::vector<std::string>& header, const Matrix& values);

}  // namespace kestrel::io
