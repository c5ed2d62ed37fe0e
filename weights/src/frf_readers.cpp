#include "kestrel/weights/frf_readers.hpp"

#include <matio.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <numbers>

#include "kestrel/io/atomic_file.hpp"
#include "kestrel/io/csv_table.hpp"
#include "kestrel/io/mat_file.hpp"

namespace kestrel::weights {

namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;

[[noreturn]] void fail_at(std::string_view source, std::size_t line, const std::string& what) {
  throw InvalidInput(std::string(source) + ":" + std::to_string(line) + ": " + what);
}
[[noreturn]] void fail_file(std::string_view source, const std::string& what) {
  throw InvalidInput(std::string(source) + ": " + what);
}

std::string_view trim(std::string_view s) {
  const auto first = s.find_first_not_of(" \t\r");
  if (first == std::string_view::npos) return {};
  const auto last = s.find_last_not_of(" \t\r");
  return s.substr(first, last - first + 1);
}

std::string lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

// A line of text with its 1-based number.
struct Line {
  std::string_view text;
  std::size_t number;
};

std::vector<Line> split_lines(std::string_view text) {
  std::vector<Line> lines;
  std::size_t position = 0, number = 0;
  if (text.size() >= 3 && text.substr(0, 3) == "\xEF\xBB\xBF") position = 3;  // UTF-8 BOM
  while (position < text.size()) {
    const std::size_t end = std::min(text.find('\n', position), text.size());
    std::string_view line = text.substr(position, end - position);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    lines.push_back({line, ++number});
    position = end + 1;
  }
  return lines;
}

// Parses a whole field as a double (optional leading '+'); false on any defect.
bool parse_double(std::string_view field, double& value, bool decimal_comma = false,
                  bool fortran_exponent = false) {
  std::string text(field);
  if (decimal_comma) std::replace(text.begin(), text.end(), ',', '.');
  if (fortran_exponent) {
    for (char& c : text)
      if (c == 'D' || c == 'd') c = 'E';
  }
  const char* first = text.data();
  const char* last = text.data() + text.size();
  if (first != last && *first == '+') ++first;
  if (first == last) return false;
  const auto [ptr, ec] = std::from_chars(first, last, value);
  return ec == std::errc() && ptr == last;
}

// ---------------------------------------------------------------- CSV

std::vector<std::string_view> split_fields(std::string_view line, char separator) {
  std::vector<std::string_view> fields;
  std::size_t start = 0;
  while (true) {
    const std::size_t end = line.find(separator, start);
    std::string_view field =
        trim(line.substr(start, end == std::string_view::npos ? end : end - start));
    if (field.size() >= 2 && field.front() == '"' && field.back() == '"')
      field = trim(field.substr(1, field.size() - 2));
    fields.push_back(field);
    if (end == std::string_view::npos) break;
    start = end + 1;
  }
  return fields;
}

std::string unit_text(std::string_view unit) {
  std::string u = lower(trim(unit));
  if (u.size() >= 2 &&
      ((u.front() == '[' && u.back() == ']') || (u.front() == '(' && u.back() == ')')))
    u = lower(trim(std::string_view(u).substr(1, u.size() - 2)));
  return u;
}

std::optional<FrequencyUnit> frequency_unit_from_text(std::string_view unit) {
  const std::string u = unit_text(unit);
  if (u == "hz") return FrequencyUnit::kHertz;
  if (u == "rad/s" || u == "rad/sec" || u == "rad s^-1") return FrequencyUnit::kRadPerSecond;
  return std::nullopt;
}

std::optional<PhaseUnit> phase_unit_from_text(std::string_view unit) {
  const std::string u = unit_text(unit);
  if (u == "deg" || u == "degree" || u == "degrees" || u == "°") return PhaseUnit::kDegrees;
  if (u == "rad" || u == "radian" || u == "radians") return PhaseUnit::kRadians;
  return std::nullopt;
}

const char* to_string(FrequencyUnit u) { return u == FrequencyUnit::kHertz ? "Hz" : "rad/s"; }
const char* to_string(PhaseUnit u) { return u == PhaseUnit::kDegrees ? "deg" : "rad"; }
const char* to_string(MagnitudeUnit u) { return u == MagnitudeUnit::kDecibel ? "dB" : "linear"; }

bool is_known_unit(std::string_view unit) {
  return frequency_unit_from_text(unit) || phase_unit_from_text(unit) || unit_text(unit) == "db";
}

// One header cell as instruments and MATLAB write them: "Frequency (Hz)", "f [Hz]",
// "Magnitude (dB)", "Re(H)". `name` is what the column is recognised by (lowercase, inner
// spaces single, a trailing "(unit)" / "[unit]" and a trailing '.' removed); `unit` is that
// unit as written ("Hz"), empty when there is none or when the brackets hold the argument of a
// function ("Re(H)"). A magnitude's unit other than dB ("Magnitude (rad/V)") labels a linear
// magnitude; units of re/im columns are not checked.
struct HeaderColumn {
  std::string text, name, unit;
};

HeaderColumn parse_header_cell(std::string_view text) {
  static const char* const kFunctions[] = {"re", "real", "im", "imag", "imaginary", "mag",
                                           "magnitude", "abs", "amplitude", "phase", "angle",
                                           "arg"};
  HeaderColumn column{std::string(text), {}, {}};
  std::string_view base = text;
  std::string inner;
  const char close = text.empty() ? '\0' : text.back();
  if (close == ')' || close == ']') {
    const auto open = text.rfind(close == ')' ? '(' : '[');
    if (open != std::string_view::npos && open > 0) {
      base = trim(text.substr(0, open));
      inner = std::string(trim(text.substr(open + 1, text.size() - open - 2)));
    }
  }
  std::string name;
  for (char c : lower(base)) {
    if (c == ' ' || c == '\t') {
      if (!name.empty() && name.back() != ' ') name += ' ';
    } else {
      name += c;
    }
  }
  while (!name.empty() && (name.back() == '.' || name.back() == ' ')) name.pop_back();
  if (name.empty()) return {std::string(text), lower(text), {}};  // "(x)" alone: a plain name
  const bool is_function =
      std::find(std::begin(kFunctions), std::end(kFunctions), name) != std::end(kFunctions);
  // "Re(H)", "Phase(G1)", "abs(S21)": the brackets name the function's argument, a signal of at
  // most 3 letters and digits that is no unit ("Phase (grad)" is an unknown unit, an error).
  const bool signal = !inner.empty() && inner.size() <= 3 &&
                      std::isalpha(static_cast<unsigned char>(inner[0])) &&
                      std::all_of(inner.begin(), inner.end(),
                                  [](char c) { return std::isalnum(static_cast<unsigned char>(c)); });
  column.name = name;
  if (!inner.empty() && !(is_function && signal && !is_known_unit(inner))) column.unit = inner;
  return column;
}

std::string column_list(const std::vector<HeaderColumn>& header) {
  std::string available;
  for (const auto& h : header) available += (available.empty() ? "" : ", ") + h.text;
  return available;
}

// The names parse_frf_csv recognises, for the message of a header it cannot map.
constexpr const char* kRecognisedColumns =
    "recognised, case-insensitive, a unit may follow in parentheses or brackets as in "
    "'Frequency (Hz)' or 'f [Hz]': frequency: freq_hz, f_hz, freq_rad_s, w_rad_s, w, omega, "
    "freq, frequency, f; response: re + im (real, re(H), imag, imaginary, im(H)), or a magnitude "
    "(mag, mag_db, magnitude, amplitude, abs(H)) + a phase (phase, phase_deg, phase_rad, angle); "
    "or map the columns explicitly (FrfCsvOptions; kestrel: --freq-col, --re-col, --im-col, "
    "--mag-col, --phase-col)";

// Resolves a column: the explicit name (must exist; matched against the cell as written or
// its recognised name) or the first candidate name present; -1 if none.
Index find_column(const std::vector<HeaderColumn>& header, const std::string& explicit_name,
                  std::initializer_list<std::string_view> candidates, std::string_view source,
                  std::string_view role) {
  if (!explicit_name.empty()) {
    const std::string wanted = lower(trim(explicit_name));
    for (std::size_t i = 0; i < header.size(); ++i)
      if (lower(header[i].text) == wanted) return static_cast<Index>(i);
    for (std::size_t i = 0; i < header.size(); ++i)
      if (header[i].name == wanted) return static_cast<Index>(i);
    fail_file(source, "no " + std::string(role) + " column named '" + explicit_name +
                          "' (columns: " + column_list(header) + ")");
  }
  for (auto candidate : candidates)
    for (std::size_t i = 0; i < header.size(); ++i)
      if (header[i].name == candidate) return static_cast<Index>(i);
  return -1;
}

// The unit a header cell states in brackets, or the one its name implies ("freq_hz"). A stated
// unit is a statement about the data, as a unit row is: it must agree with the name and with an
// explicit option (which only overrides what a name implies).
template <typename Unit>
std::optional<Unit> unit_of_header(const HeaderColumn& column, std::optional<Unit> from_name,
                                   std::optional<Unit> from_option,
                                   std::optional<Unit> (*parse)(std::string_view),
                                   std::string_view source, Index index, std::string_view what) {
  if (column.unit.empty()) return from_name;
  const std::optional<Unit> stated = parse(column.unit);
  if (!stated) {
    fail_file(source, "column " + std::to_string(index + 1) + " ('" + column.text +
                          "'): unknown " + std::string(what) + " unit '" + column.unit + "'");
  }
  if (from_name && *from_name != *stated) {
    fail_file(source, "column " + std::to_string(index + 1) + " ('" + column.text +
                          "'): the unit in the header contradicts the name");
  }
  if (from_option && *from_option != *stated) {
    fail_file(source, "column " + std::to_string(index + 1) + " ('" + column.text +
                          "'): the header says " + to_string(*stated) + " but the options say " +
                          to_string(*from_option));
  }
  return stated;
}

// Combines the unit implied by a column name / option with the one in the unit row.
template <typename Unit>
Unit resolve_unit(std::optional<Unit> from_option, std::optional<Unit> from_name,
                  const std::optional<std::string_view>& unit_row_text,
                  std::optional<Unit> (*parse)(std::string_view), Unit fallback,
                  std::string_view source, std::size_t unit_line, Index column,
                  const std::string& column_name, std::string_view what) {
  std::optional<Unit> from_row;
  if (unit_row_text && !unit_text(*unit_row_text).empty()) {
    from_row = parse(*unit_row_text);
    if (!from_row) {
      fail_at(source, unit_line,
              "column " + std::to_string(column + 1) + " ('" + column_name + "'): unknown " +
                  std::string(what) + " unit '" + std::string(*unit_row_text) + "'");
    }
  }
  const std::optional<Unit> chosen = from_option ? from_option : from_name;
  if (chosen && from_row && *chosen != *from_row) {
    fail_at(source, unit_line,
            "column " + std::to_string(column + 1) + " ('" + column_name + "'): unit row says '" +
                std::string(*unit_row_text) + "' but the " +
                (from_option ? "options say " : "column name implies ") + to_string(*chosen));
  }
  if (chosen) return *chosen;
  if (from_row) return *from_row;
  return fallback;
}

std::optional<MagnitudeUnit> magnitude_unit_from_text(std::string_view unit) {
  const std::string u = unit_text(unit);
  if (u == "db") return MagnitudeUnit::kDecibel;
  // Any other unit ("-", "1", "lin", "rad/V", "m/N", ...) is a linear magnitude.
  return MagnitudeUnit::kLinear;
}

}  // namespace

lti::FrequencyResponse parse_frf_csv(std::string_view text, const FrfCsvOptions& options,
                                     std::string_view source) {
  if (options.separator != 0 && options.separator != ',' && options.separator != ';' &&
      options.separator != '\t') {
    throw_invalid("FrfCsvOptions::separator", "expected 0 (auto), ',', ';' or tab, got '" +
                                                  std::string(1, options.separator) + "'");
  }
  const std::vector<Line> all_lines = split_lines(text);
  std::vector<Line> lines;
  for (const Line& l : all_lines) {
    const std::string_view t = trim(l.text);
    if (!t.empty() && t.front() != '#') lines.push_back({t, l.number});
  }
  if (lines.empty()) {
    fail_at(source, all_lines.empty() ? 1 : all_lines.back().number,
            "empty file (expected a header row)");
  }
  char separator = options.separator;
  if (separator == 0) {
    separator = ',';
    for (char c : {'\t', ';', ','}) {
      if (lines[0].text.find(c) != std::string_view::npos) {
        separator = c;
        break;
      }
    }
  }
  const bool decimal_comma = separator == ';' || separator == '\t';
  std::vector<HeaderColumn> header;
  for (auto field : split_fields(lines[0].text, separator)) {
    if (field.empty()) fail_at(source, lines[0].number, "empty column name in the header");
    header.push_back(parse_header_cell(field));
  }
  auto text_of = [&](Index column) -> const std::string& {
    return header[static_cast<std::size_t>(column)].text;
  };

  // Frequency column.
  const Index fcol = find_column(header, options.frequency_column,
                                 {"freq_hz", "freq_rad_s", "w_rad_s", "freq", "frequency", "f_hz",
                                  "frequency_hz", "w", "omega", "f"},
                                 source, "frequency");
  if (fcol < 0) {
    fail_file(source, "no frequency column (columns: " + column_list(header) + "; " +
                          kRecognisedColumns + ")");
  }
  // Unit row.
  std::size_t first_data = 1;
  std::vector<std::string_view> units;
  std::size_t unit_line = 0;
  if (options.unit_row != UnitRow::kAbsent && lines.size() > 1) {
    const auto fields = split_fields(lines[1].text, separator);
    bool is_unit_row = options.unit_row == UnitRow::kPresent;
    if (!is_unit_row && static_cast<std::size_t>(fcol) < fields.size()) {
      double value = 0;
      is_unit_row = !parse_double(fields[static_cast<std::size_t>(fcol)], value, decimal_comma);
    }
    if (is_unit_row) {
      if (fields.size() != header.size()) {
        fail_at(source, lines[1].number,
                "unit row: expected " + std::to_string(header.size()) + " columns, got " +
                    std::to_string(fields.size()));
      }
      units = fields;
      unit_line = lines[1].number;
      first_data = 2;
    }
  } else if (options.unit_row == UnitRow::kPresent) {
    fail_at(source, lines[0].number, "expected a unit row after the header, got end of file");
  }
  auto unit_of = [&](Index column) -> std::optional<std::string_view> {
    if (units.empty()) return std::nullopt;
    return units[static_cast<std::size_t>(column)];
  };

  const std::string& fname = header[static_cast<std::size_t>(fcol)].name;
  std::optional<FrequencyUnit> unit_from_name;
  if (fname == "freq_hz" || fname == "f_hz" || fname == "frequency_hz")
    unit_from_name = FrequencyUnit::kHertz;
  if (fname == "freq_rad_s" || fname == "w_rad_s" || fname == "w" || fname == "omega")
    unit_from_name = FrequencyUnit::kRadPerSecond;
  unit_from_name = unit_of_header<FrequencyUnit>(header[static_cast<std::size_t>(fcol)],
                                                 unit_from_name, options.frequency_unit,
                                                 &frequency_unit_from_text,
                                                 source, fcol, "frequency");
  const FrequencyUnit frequency_unit = resolve_unit<FrequencyUnit>(
      options.frequency_unit, unit_from_name, unit_of(fcol), &frequency_unit_from_text,
      FrequencyUnit::kHertz, source, unit_line, fcol, text_of(fcol), "frequency");

  // Response columns.
  ResponseLayout layout = ResponseLayout::kRealImaginary;
  Index col_a = -1, col_b = -1;  // re/im or mag/phase
  const Index re_col = find_column(header, options.real_column, {"re", "real"}, source, "real");
  const Index im_col = find_column(header, options.imaginary_column,
                                   {"im", "imag", "imaginary"}, source, "imaginary");
  const Index mag_col = options.layout == ResponseLayout::kRealImaginary
                            ? -1
                            : find_column(header, options.magnitude_column,
                                          {"mag", "mag_db", "magnitude", "magnitude_db",
                                           "amplitude", "abs"},
                                          source, "magnitude");
  const Index ph_col =
      options.layout == ResponseLayout::kRealImaginary
          ? -1
          : find_column(header, options.phase_column,
                        {"phase_deg", "phase_rad", "phase", "angle", "arg"}, source, "phase");
  const std::string no_response = "no response columns (columns: " + column_list(header) +
                                  "; " + kRecognisedColumns + ")";
  if (options.layout) {
    layout = *options.layout;
  } else if (re_col >= 0 && im_col >= 0) {
    layout = ResponseLayout::kRealImaginary;
  } else if (mag_col >= 0 || ph_col >= 0) {
    layout = ResponseLayout::kMagnitudePhase;
  } else {
    fail_file(source, no_response);
  }
  if (layout == ResponseLayout::kRealImaginary) {
    if (re_col < 0 || im_col < 0) {
      fail_file(source, std::string("no ") + (re_col < 0 ? "real" : "imaginary") +
                            " column (columns: " + column_list(header) + "; " +
                            kRecognisedColumns + ")");
    }
    col_a = re_col;
    col_b = im_col;
  } else {
    if (mag_col < 0 || ph_col < 0) {
      fail_file(source, std::string("no ") + (mag_col < 0 ? "magnitude" : "phase") +
                            " column (columns: " + column_list(header) + "; " +
                            kRecognisedColumns + ")");
    }
    col_a = mag_col;
    col_b = ph_col;
  }
  MagnitudeUnit magnitude_unit = MagnitudeUnit::kLinear;
  PhaseUnit phase_unit = PhaseUnit::kDegrees;
  if (layout == ResponseLayout::kMagnitudePhase) {
    const std::string& mname = header[static_cast<std::size_t>(col_a)].name;
    const std::string& pname = header[static_cast<std::size_t>(col_b)].name;
    std::optional<MagnitudeUnit> mag_from_name;
    if (mname == "mag_db" || mname == "magnitude_db") mag_from_name = MagnitudeUnit::kDecibel;
    mag_from_name = unit_of_header<MagnitudeUnit>(header[static_cast<std::size_t>(col_a)],
                                                  mag_from_name, options.magnitude_unit,
                                                  &magnitude_unit_from_text,
                                                  source, col_a, "magnitude");
    // A unit-row entry other than dB on a magnitude column only labels it (e.g. "rad/V").
    std::optional<std::string_view> mag_row = unit_of(col_a);
    if (mag_row && unit_text(*mag_row) != "db") mag_row.reset();
    if (mag_from_name == MagnitudeUnit::kDecibel && unit_of(col_a) &&
        !unit_text(*unit_of(col_a)).empty() && unit_text(*unit_of(col_a)) != "db" &&
        !options.magnitude_unit) {
      fail_at(source, unit_line,
              "column " + std::to_string(col_a + 1) + " ('" + text_of(col_a) +
                  "'): unit row says '" + std::string(*unit_of(col_a)) +
                  "' but the column name implies dB");
    }
    magnitude_unit = resolve_unit<MagnitudeUnit>(
        options.magnitude_unit, mag_from_name, mag_row, &magnitude_unit_from_text,
        MagnitudeUnit::kLinear, source, unit_line, col_a, text_of(col_a), "magnitude");
    std::optional<PhaseUnit> phase_from_name;
    if (pname == "phase_deg") phase_from_name = PhaseUnit::kDegrees;
    if (pname == "phase_rad") phase_from_name = PhaseUnit::kRadians;
    phase_from_name = unit_of_header<PhaseUnit>(header[static_cast<std::size_t>(col_b)],
                                                phase_from_name, options.phase_unit,
                                                &phase_unit_from_text, source, col_b, "phase");
    phase_unit = resolve_unit<PhaseUnit>(options.phase_unit, phase_from_name, unit_of(col_b),
                                         &phase_unit_from_text, PhaseUnit::kDegrees, source,
                                         unit_line, col_b, text_of(col_b), "phase");
  }
  const Index coh_col =
      find_column(header, options.coherence_column, {"coherence"}, source, "coherence");

  // Data rows.
  const double frequency_scale = frequency_unit == FrequencyUnit::kHertz ? kTwoPi : 1.0;
  std::vector<double> w;
  std::vector<ComplexMatrix> response;
  std::vector<Matrix> coherence;
  std::vector<double> raw_frequency;
  std::size_t previous_line = 0;
  for (std::size_t r = first_data; r < lines.size(); ++r) {
    const Line& line = lines[r];
    const auto fields = split_fields(line.text, separator);
    if (fields.size() != header.size()) {
      fail_at(source, line.number,
              "expected " + std::to_string(header.size()) + " columns, got " +
                  std::to_string(fields.size()));
    }
    auto number = [&](Index column) {
      double value = 0;
      const auto field = fields[static_cast<std::size_t>(column)];
      const std::string where = "column " + std::to_string(column + 1) + " ('" +
                                text_of(column) + "')";
      if (!parse_double(field, value, decimal_comma)) {
        fail_at(source, line.number,
                where + ": expected a number, got '" + std::string(field) + "'");
      }
      if (!std::isfinite(value)) fail_at(source, line.number, where + ": value is not finite");
      return value;
    };
    const double f = number(fcol);
    const std::string fwhere = "column " + std::to_string(fcol + 1) + " ('" +
                               text_of(fcol) + "')";
    if (f < 0.0) {
      fail_at(source, line.number, fwhere + ": negative frequency " + format_double(f));
    }
    if (!raw_frequency.empty() && !(f > raw_frequency.back())) {
      fail_at(source, line.number,
              fwhere + ": frequencies must be strictly increasing, got " + format_double(f) +
                  (f == raw_frequency.back() ? " again (duplicate of line " : " after ") +
                  (f == raw_frequency.back() ? std::to_string(previous_line) + ")"
                                             : format_double(raw_frequency.back()) + " on line " +
                                                   std::to_string(previous_line)));
    }
    const double a = number(col_a);
    const double b = number(col_b);
    Complex h;
    if (layout == ResponseLayout::kRealImaginary) {
      h = Complex(a, b);
    } else {
      double magnitude = a;
      if (magnitude_unit == MagnitudeUnit::kDecibel) {
        magnitude = std::pow(10.0, a / 20.0);
      } else if (a < 0.0) {
        fail_at(source, line.number,
                "column " + std::to_string(col_a + 1) + " ('" + text_of(col_a) +
                    "'): negative magnitude " +
                    format_double(a));
      }
      const double phase = phase_unit == PhaseUnit::kDegrees ? b * std::numbers::pi / 180.0 : b;
      h = std::polar(magnitude, phase);
      if (!std::isfinite(h.real()) || !std::isfinite(h.imag())) {
        fail_at(source, line.number, "magnitude " + format_double(a) + " overflows");
      }
    }
    if (coh_col >= 0) {
      const double g = number(coh_col);
      if (g < 0.0 || g > 1.0) {
        fail_at(source, line.number,
                "column " + std::to_string(coh_col + 1) + " ('" + text_of(coh_col) +
                    "'): coherence must lie in [0, 1], got " + format_double(g));
      }
      coherence.push_back(Matrix::Constant(1, 1, g));
    }
    raw_frequency.push_back(f);
    previous_line = line.number;
    w.push_back(f * frequency_scale);
    response.push_back(ComplexMatrix::Constant(1, 1, h));
  }
  if (w.empty()) {
    fail_at(source, lines.back().number, "no data rows after the header");
  }
  // Scaling by 2 pi is monotone, but two distinct Hz values can round to one rad/s value.
  for (std::size_t k = 1; k < w.size(); ++k) {
    if (!(w[k] > w[k - 1])) {
      fail_file(source, "frequencies " + format_double(raw_frequency[k - 1]) + " and " +
                            format_double(raw_frequency[k]) + " coincide in rad/s");
    }
  }
  return lti::FrequencyResponse(Eigen::Map<const Vector>(w.data(), static_cast<Index>(w.size())),
                                std::move(response), std::move(coherence), options.channels);
}

lti::FrequencyResponse read_frf_csv(const std::filesystem::path& path,
                                    const FrfCsvOptions& options) {
  const std::string text = io::read_file(path);
  io::require_final_line_break(text, path.string());
  return parse_frf_csv(text, options, path.string());
}

std::string format_frf_csv(const lti::FrequencyResponse& data, Index output, Index input,
                           const std::vector<std::string>& comments) {
  if (output < 0 || output >= data.num_outputs()) {
    throw_invalid("output", "expected an index in [0, " + std::to_string(data.num_outputs()) +
                                "), got " + std::to_string(output));
  }
  if (input < 0 || input >= data.num_inputs()) {
    throw_invalid("input", "expected an index in [0, " + std::to_string(data.num_inputs()) +
                               "), got " + std::to_string(input));
  }
  std::string out;
  for (const auto& c : comments) out += "# " + c + "\n";
  out += data.has_coherence() ? "freq_hz,re,im,coherence\n" : "freq_hz,re,im\n";
  for (Index k = 0; k < data.num_frequencies(); ++k) {
    const Complex h = data.at(k)(output, input);
    out += format_double(data.frequencies()(k) / kTwoPi) + "," + format_double(h.real()) + "," +
           format_double(h.imag());
    if (data.has_coherence()) out += "," + format_double(data.coherence()[k](output, input));
    out += "\n";
  }
  return out;
}

// ---------------------------------------------------------------- UFF 58

namespace {

// Fixed-width field [begin, begin + width) of a record; shorter lines give a shorter field.
std::string_view field_at(std::string_view line, std::size_t begin, std::size_t width) {
  if (begin >= line.size()) return {};
  return line.substr(begin, std::min(width, line.size() - begin));
}

int int_field(const Line& line, std::size_t begin, std::size_t width, std::string_view source,
              std::string_view what, bool required, std::string_view record) {
  const std::string_view f = trim(field_at(line.text, begin, width));
  const std::string where = std::string(record) + " " + std::string(what) + " (columns " +
                            std::to_string(begin + 1) + "-" + std::to_string(begin + width) + ")";
  if (f.empty()) {
    if (required) fail_at(source, line.number, where + ": missing");
    return 0;
  }
  long long value = 0;
  const char* first = f.data();
  if (*first == '+') ++first;
  const auto [ptr, ec] = std::from_chars(first, f.data() + f.size(), value);
  if (ec != std::errc() || ptr != f.data() + f.size() || value < -2147483647 ||
      value > 2147483647) {
    fail_at(source, line.number, where + ": expected an integer, got '" + std::string(f) + "'");
  }
  return static_cast<int>(value);
}

double real_field(const Line& line, std::size_t begin, std::size_t width, std::string_view source,
                  std::string_view what, std::string_view record) {
  const std::string_view f = trim(field_at(line.text, begin, width));
  if (f.empty()) return 0.0;
  double value = 0;
  if (!parse_double(f, value, false, true) || !std::isfinite(value)) {
    fail_at(source, line.number,
            std::string(record) + " " + std::string(what) + " (columns " +
                std::to_string(begin + 1) + "-" + std::to_string(begin + width) +
                "): expected a finite number, got '" + std::string(f) + "'");
  }
  return value;
}

bool is_delimiter(std::string_view line) { return trim(line) == "-1"; }

// Record 12's values, point after point ([x,] re [, im]), into the function's arrays.
void fill_function(UffFunction& fn, const std::vector<double>& values, int count,
                   std::size_t per_point, bool complex, double x_min, double dx) {
  fn.abscissa.resize(count);
  fn.ordinate.resize(count);
  for (Index k = 0; k < count; ++k) {
    std::size_t q = static_cast<std::size_t>(k) * per_point;
    fn.abscissa(k) = fn.even_spacing ? x_min + static_cast<double>(k) * dx : values[q++];
    const double re = values[q++];
    const double im = complex ? values[q] : 0.0;
    fn.ordinate(k) = Complex(re, im);
  }
}

// The binary layout that a "58b" dataset line declares (after "    58b", format 4I6,2I12,...):
// byte ordering 1 = little endian, 2 = big endian; floating-point format 2 = IEEE 754; the
// number of ASCII lines (records 1..11) and of bytes of record 12 that follow them.
struct BinaryLayout {
  bool big_endian = false;
  std::size_t bytes = 0;
};

BinaryLayout binary_layout(const Line& id, std::string_view source) {
  const int ordering = int_field(id, 7, 6, source, "byte ordering", true, "58b header");
  const int format = int_field(id, 13, 6, source, "floating-point format", true, "58b header");
  const int ascii_lines = int_field(id, 19, 12, source, "ASCII lines", true, "58b header");
  const int bytes = int_field(id, 31, 12, source, "bytes", true, "58b header");
  if (ordering != 1 && ordering != 2)
    fail_at(source, id.number,
            "58b header byte ordering (columns 8-13): expected 1 (little endian) or 2 (big "
            "endian), got " +
                std::to_string(ordering));
  if (format != 2)
    fail_at(source, id.number,
            "58b header floating-point format (columns 14-19): expected 2 (IEEE 754), got " +
                std::to_string(format) + " (1 = DEC VMS, 3 = IBM are not supported)");
  if (ascii_lines != 11)
    fail_at(source, id.number,
            "58b header ASCII lines (columns 20-31): expected 11 (records 1-11), got " +
                std::to_string(ascii_lines));
  if (bytes <= 0)
    fail_at(source, id.number,
            "58b header bytes (columns 32-43): expected a positive count, got " +
                std::to_string(bytes));
  return {ordering == 2, static_cast<std::size_t>(bytes)};
}

// IEEE 754 values of `size` bytes (4 or 8) in the given byte order.
std::vector<double> decode_binary(std::string_view bytes, std::size_t size, bool big_endian) {
  std::vector<double> values(bytes.size() / size);
  const bool swap = big_endian != (std::endian::native == std::endian::big);
  for (std::size_t k = 0; k < values.size(); ++k) {
    std::array<char, 8> raw{};
    std::memcpy(raw.data(), bytes.data() + k * size, size);
    if (swap) std::reverse(raw.begin(), raw.begin() + static_cast<std::ptrdiff_t>(size));
    if (size == 4) {
      float f;
      std::memcpy(&f, raw.data(), 4);
      values[k] = f;
    } else {
      std::memcpy(&values[k], raw.data(), 8);
    }
  }
  return values;
}

}  // namespace

std::vector<UffFunction> parse_uff58(std::string_view text, std::string_view source) {
  // A binary 58b block may hold any byte, newlines included: after one, the rest of the file
  // is split into lines anew (numbered on from the bytes consumed).
  std::vector<Line> lines = split_lines(text);
  std::vector<UffFunction> functions;
  std::size_t i = 0;
  std::size_t n = lines.size();
  auto end_line = [&]() { return n == 0 ? std::size_t{1} : lines.back().number; };
  while (i < n) {
    if (trim(lines[i].text).empty()) {
      ++i;
      continue;
    }
    if (!is_delimiter(lines[i].text)) {
      fail_at(
          source, lines[i].number,
          "expected a dataset delimiter '    -1', got '" + std::string(trim(lines[i].text)) + "'");
    }
    ++i;
    if (i >= n) fail_at(source, end_line(), "truncated file: dataset number missing after '-1'");
    // By value: a 58b record re-splits `lines` after its bytes, which would leave a reference
    // to the old vector dangling (found by fuzz_uff58).
    const Line id = lines[i];
    // Dataset number, I6; binary files put "58b" and the binary layout on this line.
    std::string_view number_field = trim(id.text);
    number_field = number_field.substr(0, number_field.find_first_of(" \t"));
    ++i;
    const bool binary = number_field == "58b";
    BinaryLayout layout;
    if (binary) layout = binary_layout(id, source);
    if (number_field != "58" && !binary) {
      // Another dataset (units 164, nodes 2411, ...): skip to its closing delimiter.
      while (i < n && !is_delimiter(lines[i].text)) ++i;
      if (i >= n) {
        fail_at(source, end_line(),
                "truncated file: dataset " + std::string(number_field) + " (line " +
                    std::to_string(id.number) + ") has no closing '-1'");
      }
      ++i;
      continue;
    }
    UffFunction fn;
    fn.first_line = id.number;
    auto record = [&](int r) -> const Line& {
      if (i >= n || is_delimiter(lines[i].text)) {
        fail_at(source, i >= n ? end_line() : lines[i].number,
                "truncated dataset 58 (line " + std::to_string(id.number) + "): record " +
                    std::to_string(r) + " missing");
      }
      return lines[i++];
    };
    for (int r = 1; r <= 5; ++r) fn.id_lines.emplace_back(trim(record(r).text));
    // Record 6: Format(2(I5,I10),2(1X,10A1,I10,I4)).
    const Line& r6 = record(6);
    fn.function_type = int_field(r6, 0, 5, source, "function type", true, "record 6");
    fn.function_id = int_field(r6, 5, 10, source, "function id", false, "record 6");
    fn.version = int_field(r6, 15, 5, source, "version", false, "record 6");
    fn.load_case = int_field(r6, 20, 10, source, "load case", false, "record 6");
    fn.response_entity = trim(field_at(r6.text, 31, 10));
    fn.response_node = int_field(r6, 41, 10, source, "response node", false, "record 6");
    fn.response_direction = int_field(r6, 51, 4, source, "response direction", false, "record 6");
    fn.reference_entity = trim(field_at(r6.text, 56, 10));
    fn.reference_node = int_field(r6, 66, 10, source, "reference node", false, "record 6");
    fn.reference_direction = int_field(r6, 76, 4, source, "reference direction", false, "record 6");
    // Record 7: Format(3I10,3E13.5).
    const Line& r7 = record(7);
    fn.ordinate_type = int_field(r7, 0, 10, source, "ordinate data type", true, "record 7");
    const int count = int_field(r7, 10, 10, source, "number of points", true, "record 7");
    const int spacing = int_field(r7, 20, 10, source, "abscissa spacing", true, "record 7");
    const double x_min = real_field(r7, 30, 13, source, "abscissa minimum", "record 7");
    const double dx = real_field(r7, 43, 13, source, "abscissa increment", "record 7");
    if (fn.ordinate_type != 2 && fn.ordinate_type != 4 && fn.ordinate_type != 5 &&
        fn.ordinate_type != 6) {
      fail_at(source, r7.number,
              "record 7 ordinate data type: expected 2, 4 (real) or 5, 6 (complex), got " +
                  std::to_string(fn.ordinate_type));
    }
    if (spacing != 0 && spacing != 1) {
      fail_at(source, r7.number,
              "record 7 abscissa spacing: expected 0 (uneven) or 1 (even), got " +
                  std::to_string(spacing));
    }
    if (count < 1 || count > 100000000) {
      fail_at(source, r7.number,
              "record 7 number of points: expected a positive count, got " + std::to_string(count));
    }
    fn.even_spacing = spacing == 1;
    // Records 8..11: Format(I10,3I5,2(1X,20A1)).
    const Line& r8 = record(8);
    fn.abscissa_label = trim(field_at(r8.text, 26, 20));
    fn.abscissa_units = trim(field_at(r8.text, 47, 20));
    const Line& r9 = record(9);
    fn.ordinate_label = trim(field_at(r9.text, 26, 20));
    fn.ordinate_units = trim(field_at(r9.text, 47, 20));
    record(10);
    record(11);
    // Record 12: field widths per line by the (type, spacing) case of the format.
    const bool complex = fn.ordinate_type >= 5;
    const bool double_precision = fn.ordinate_type == 4 || fn.ordinate_type == 6;
    std::vector<std::size_t> pattern;
    if (!double_precision) {
      pattern = {13};  // 6E13.5
    } else if (fn.even_spacing) {
      pattern = {20};  // 4E20.12
    } else if (complex) {
      pattern = {13, 20, 20};  // E13.5,2E20.12
    } else {
      pattern = {13, 20};  // 2(E13.5,E20.12)
    }
    const std::size_t per_point = (complex ? 2u : 1u) + (fn.even_spacing ? 0u : 1u);
    const std::size_t expected = per_point * static_cast<std::size_t>(count);
    if (binary) {
      // Record 12 as raw values of one precision (the abscissa too, when uneven), then '-1'.
      const std::size_t size = double_precision ? 8 : 4;
      if (layout.bytes != expected * size)
        fail_at(source, id.number,
                "58b header bytes: expected " + std::to_string(expected * size) + " (" +
                    std::to_string(count) + " points of " + std::to_string(per_point) + " x " +
                    std::to_string(size) + " bytes), got " + std::to_string(layout.bytes));
      const std::size_t start =
          i < n ? static_cast<std::size_t>(lines[i].text.data() - text.data()) : text.size();
      if (start + layout.bytes > text.size())
        fail_at(source, i < n ? lines[i].number : end_line(),
                "truncated 58b record 12: expected " + std::to_string(layout.bytes) +
                    " bytes, the file has " + std::to_string(text.size() - start));
      const std::vector<double> values =
          decode_binary(text.substr(start, layout.bytes), size, layout.big_endian);
      const std::size_t record12_line = i < n ? lines[i].number : end_line();
      for (std::size_t v = 0; v < values.size(); ++v) {
        if (!std::isfinite(values[v]))
          fail_at(source, record12_line,
                  "58b record 12 value " + std::to_string(v + 1) + ": expected a finite number");
      }
      // The rest of the file: optional end of line, then the closing delimiter.
      std::size_t rest = start + layout.bytes;
      if (text.compare(rest, 2, "\r\n") == 0)
        rest += 2;
      else if (text.compare(rest, 1, "\n") == 0)
        rest += 1;
      const std::size_t base = record12_line - 1 +
                               static_cast<std::size_t>(std::count(
                                   text.begin() + static_cast<std::ptrdiff_t>(start),
                                   text.begin() + static_cast<std::ptrdiff_t>(rest), '\n'));
      lines = split_lines(text.substr(rest));
      for (Line& l : lines) l.number += base;
      n = lines.size();
      i = 0;
      if (n == 0 || !is_delimiter(lines[0].text))
        fail_at(source, n == 0 ? base + 1 : lines[0].number,
                "58b (line " + std::to_string(id.number) +
                    "): expected the closing '    -1' right after the " +
                    std::to_string(layout.bytes) + " bytes of record 12");
      ++i;
      fill_function(fn, values, count, per_point, complex, x_min, dx);
      functions.push_back(std::move(fn));
      continue;
    }
    std::vector<double> values;
    values.reserve(std::min(expected, text.size() / 13 + 1));  // count is untrusted
    while (i < n && !is_delimiter(lines[i].text)) {
      const Line& line = lines[i++];
      std::string_view t = line.text;
      const auto last = t.find_last_not_of(" \t\r");
      t = last == std::string_view::npos ? std::string_view{} : t.substr(0, last + 1);
      std::size_t position = 0, p = 0;
      while (position < t.size()) {
        const std::size_t width = pattern[p % pattern.size()];
        const std::string_view f = trim(field_at(t, position, width));
        double value = 0;
        if (f.empty() || !parse_double(f, value, false, true) || !std::isfinite(value)) {
          fail_at(source, line.number,
                  "record 12 columns " + std::to_string(position + 1) + "-" +
                      std::to_string(position + width) + ": expected a finite number, got '" +
                      std::string(f) + "'");
        }
        if (values.size() == expected) {
          fail_at(source, line.number,
                  "record 12: more values than the " + std::to_string(count) +
                      " points record 7 declares");
        }
        values.push_back(value);
        position += width;
        ++p;
      }
    }
    if (i >= n) {
      fail_at(source, end_line(),
              "truncated dataset 58 (line " + std::to_string(id.number) +
                  "): no closing '-1' after record 12 (" + std::to_string(values.size()) + " of " +
                  std::to_string(expected) + " values)");
    }
    if (values.size() != expected) {
      fail_at(source, lines[i].number,
              "truncated record 12: expected " + std::to_string(expected) + " values (" +
                  std::to_string(count) + " points), got " + std::to_string(values.size()));
    }
    ++i;  // closing delimiter
    fill_function(fn, values, count, per_point, complex, x_min, dx);
    functions.push_back(std::move(fn));
  }
  return functions;
}

std::vector<UffFrf> parse_uff58_frf(std::string_view text, std::string_view source) {
  const std::vector<UffFunction> functions = parse_uff58(text, source);
  auto grid_of = [&](const UffFunction& fn) {
    std::optional<FrequencyUnit> unit;
    const std::string u = unit_text(fn.abscissa_units);
    if (u.empty() || u == "none" || u == "hz") {
      unit = FrequencyUnit::kHertz;
    } else {
      unit = frequency_unit_from_text(fn.abscissa_units);
    }
    if (!unit) {
      fail_at(source, fn.first_line + 8,
              "record 8 (dataset 58 of line " + std::to_string(fn.first_line) +
                  "): unknown abscissa unit '" + fn.abscissa_units + "' (expected Hz or rad/s)");
    }
    for (Index k = 0; k < fn.abscissa.size(); ++k) {
      const double x = fn.abscissa(k);
      if (x < 0.0) {
        fail_at(source, fn.first_line,
                "dataset 58: negative frequency " + format_double(x) + " at point " +
                    std::to_string(k + 1));
      }
      if (k > 0 && !(x > fn.abscissa(k - 1))) {
        fail_at(source, fn.first_line,
                "dataset 58: frequencies must be strictly increasing, got " + format_double(x) +
                    " after " + format_double(fn.abscissa(k - 1)) + " at point " +
                    std::to_string(k + 1));
      }
    }
    return Vector(fn.abscissa * (*unit == FrequencyUnit::kHertz ? kTwoPi : 1.0));
  };
  std::vector<UffFrf> frfs;
  for (const UffFunction& fn : functions) {
    if (fn.function_type != 4) continue;
    if (fn.ordinate_type != 5 && fn.ordinate_type != 6) {
      fail_at(source, fn.first_line + 7,
              "record 7 (dataset 58 of line " + std::to_string(fn.first_line) +
                  "): an FRF needs a complex ordinate (type 5 or 6), got " +
                  std::to_string(fn.ordinate_type));
    }
    const Vector w = grid_of(fn);
    std::vector<ComplexMatrix> response(static_cast<std::size_t>(w.size()));
    for (Index k = 0; k < w.size(); ++k)
      response[k] = ComplexMatrix::Constant(1, 1, fn.ordinate(k));
    std::vector<Matrix> coherence;
    for (const UffFunction& c : functions) {
      if (c.function_type != 6 || c.response_node != fn.response_node ||
          c.response_direction != fn.response_direction || c.reference_node != fn.reference_node ||
          c.reference_direction != fn.reference_direction ||
          c.abscissa.size() != fn.abscissa.size())
        continue;
      if (grid_of(c) != w) continue;
      for (Index k = 0; k < w.size(); ++k) {
        const double g = c.ordinate(k).real();
        if (!(g >= 0.0 && g <= 1.0) || c.ordinate(k).imag() != 0.0) {
          fail_at(source, c.first_line,
                  "coherence dataset: value " + format_double(g) + " at point " +
                      std::to_string(k + 1) + " is not a real number in [0, 1]");
        }
        coherence.push_back(Matrix::Constant(1, 1, g));
      }
      break;
    }
    lti::FrequencyResponseChannels channels;
    channels.input_names = {fn.reference_entity.empty() || fn.reference_entity == "NONE"
                                ? "ref" + std::to_string(fn.reference_node) + ":" +
                                      std::to_string(fn.reference_direction)
                                : fn.reference_entity};
    channels.output_names = {fn.response_entity.empty() || fn.response_entity == "NONE"
                                 ? "res" + std::to_string(fn.response_node) + ":" +
                                       std::to_string(fn.response_direction)
                                 : fn.response_entity};
    UffFrf frf{lti::FrequencyResponse(w, std::move(response), std::move(coherence), channels),
               fn.response_node,
               fn.response_direction,
               fn.reference_node,
               fn.reference_direction,
               fn.id_lines.empty() ? std::string() : fn.id_lines[0]};
    frfs.push_back(std::move(frf));
  }
  if (frfs.empty()) {
    fail_file(source, "no FRF (dataset 58 with function type 4) in the file (" +
                          std::to_string(functions.size()) + " dataset-58 functions read)");
  }
  return frfs;
}

std::vector<UffFrf> read_uff58_frf(const std::filesystem::path& path) {
  return parse_uff58_frf(io::read_file(path), path.string());
}

namespace {

// Dataset 58 of every FRF (and its coherence), ASCII or binary 58b in the given byte order.
std::string format_uff58_datasets(const std::vector<UffFrf>& frfs, bool binary, bool big_endian) {
  std::string out;
  char buffer[160];
  auto put = [&](const char* format, auto... args) {
    std::snprintf(buffer, sizeof buffer, format, args...);
    out += buffer;
  };
  auto put_binary = [&](double value) {
    std::array<char, 8> raw;
    std::memcpy(raw.data(), &value, 8);
    if (big_endian != (std::endian::native == std::endian::big))
      std::reverse(raw.begin(), raw.end());
    out.append(raw.data(), 8);
  };
  int function_id = 0;
  for (const UffFrf& frf : frfs) {
    for (int kind = 0; kind < (frf.data.has_coherence() ? 2 : 1); ++kind) {
      const bool is_coherence = kind == 1;
      const Index nw = frf.data.num_frequencies();
      const std::size_t values = static_cast<std::size_t>(nw) * (is_coherence ? 2 : 3);
      if (binary)
        put("%6d\n%6d%c%6d%6d%12d%12zu%6d%6d%12d%12d\n", -1, 58, 'b', big_endian ? 2 : 1, 2, 11,
            8 * values, 0, 0, 0, 0);
      else
        put("%6d\n%6d\n", -1, 58);
      const std::string name = frf.name.empty() ? "Kestrel FRF" : frf.name.substr(0, 80);
      put("%s\n", is_coherence ? ("Coherence " + name).substr(0, 80).c_str() : name.c_str());
      put("NONE\nNONE\nNONE\nNONE\n");
      put("%5d%10d%5d%10d %-10s%10d%4d %-10s%10d%4d\n", is_coherence ? 6 : 4, ++function_id, 1, 0,
          "NONE", frf.response_node, frf.response_direction, "NONE", frf.reference_node,
          frf.reference_direction);
      put("%10d%10d%10d%13.5E%13.5E%13.5E\n", is_coherence ? 4 : 6, static_cast<int>(nw), 0, 0.0,
          0.0, 0.0);
      put("%10d%5d%5d%5d %-20s %-20s\n", 18, 0, 0, 0, "Frequency", "Hz");
      put("%10d%5d%5d%5d %-20s %-20s\n", 0, 0, 0, 0, is_coherence ? "Coherence" : "FRF", "NONE");
      put("%10d%5d%5d%5d %-20s %-20s\n", 0, 0, 0, 0, "NONE", "NONE");
      put("%10d%5d%5d%5d %-20s %-20s\n", 0, 0, 0, 0, "NONE", "NONE");
      for (Index k = 0; k < nw; ++k) {
        const double f = frf.data.frequencies()(k) / kTwoPi;
        const Complex h = frf.data.at(k)(0, 0);
        if (binary) {  // the abscissa in full precision too (58b stores it as the ordinate)
          put_binary(f);
          if (is_coherence) {
            put_binary(frf.data.coherence()[k](0, 0));
          } else {
            put_binary(h.real());
            put_binary(h.imag());
          }
        } else if (is_coherence) {
          put("%13.5E%20.12E", f, frf.data.coherence()[k](0, 0));
          if (k % 2 == 1 || k == nw - 1) out += "\n";
        } else {
          put("%13.5E%20.12E%20.12E\n", f, h.real(), h.imag());
        }
      }
      if (binary) out += "\n";
      put("%6d\n", -1);
    }
  }
  return out;
}

}  // namespace

std::string format_uff58(const std::vector<UffFrf>& frfs) {
  return format_uff58_datasets(frfs, false, false);
}

std::string format_uff58b(const std::vector<UffFrf>& frfs, bool big_endian) {
  return format_uff58_datasets(frfs, true, big_endian);
}

// ---------------------------------------------------------------- MATLAB .mat

namespace {

struct MatFileCloser {
  void operator()(mat_t* m) const {
    if (m) Mat_Close(m);
  }
};
struct MatVarFree {
  void operator()(matvar_t* v) const {
    if (v) Mat_VarFree(v);
  }
};
using MatFile = std::unique_ptr<mat_t, MatFileCloser>;
using MatVar = std::unique_ptr<matvar_t, MatVarFree>;

std::size_t element_count(const matvar_t& v) {
  std::size_t count = 1;
  for (int d = 0; d < v.rank; ++d) count *= v.dims[d];
  return count;
}

std::string dims_text(const matvar_t& v) {
  std::string out;
  for (int d = 0; d < v.rank; ++d) out += (d ? " x " : "") + std::to_string(v.dims[d]);
  return out;
}

// Real and imaginary parts of a numeric double/single variable as doubles.
void numeric_data(const matvar_t& v, std::string_view where, std::vector<double>& re,
                  std::vector<double>& im) {
  if (v.class_type != MAT_C_DOUBLE && v.class_type != MAT_C_SINGLE) {
    fail_file(where, "expected a double or single array");
  }
  if (v.data == nullptr && element_count(v) > 0) fail_file(where, "no data");
  const std::size_t count = element_count(v);
  re.assign(count, 0.0);
  im.assign(count, 0.0);
  auto copy = [&](const void* source, std::vector<double>& target) {
    for (std::size_t i = 0; i < count; ++i) {
      target[i] = v.class_type == MAT_C_DOUBLE ? static_cast<const double*>(source)[i]
                                               : static_cast<const float*>(source)[i];
    }
  };
  if (v.isComplex) {
    const auto* split = static_cast<const mat_complex_split_t*>(v.data);
    copy(split->Re, re);
    copy(split->Im, im);
  } else {
    copy(v.data, re);
  }
  for (std::size_t i = 0; i < count; ++i) {
    if (!std::isfinite(re[i]) || !std::isfinite(im[i])) {
      fail_file(where, "entry " + std::to_string(i + 1) + " is not finite (NaN or Inf)");
    }
  }
}

bool is_vector(const matvar_t& v) {
  std::size_t non_singleton = 0;
  for (int d = 0; d < v.rank; ++d)
    if (v.dims[d] != 1) ++non_singleton;
  return v.rank <= 2 && non_singleton <= 1;
}

}  // namespace

namespace {

// A character array as text (8-bit, UTF-8 or UTF-16 code units; non-ASCII units become '?').
std::string mat_text(const matvar_t& v, const std::string& where) {
  if (v.class_type != MAT_C_CHAR) fail_file(where, "expected text (a character array)");
  const std::size_t count = element_count(v);
  if (count > 0 && v.data == nullptr) fail_file(where, "no data");
  std::string text;
  if (v.data_type == MAT_T_UINT16 || v.data_type == MAT_T_UTF16 || v.data_type == MAT_T_INT16) {
    const auto* units = static_cast<const std::uint16_t*>(v.data);
    for (std::size_t i = 0; i < count; ++i)
      text += units[i] < 128 ? static_cast<char>(units[i]) : '?';
  } else if (v.data_type == MAT_T_UINT8 || v.data_type == MAT_T_UTF8 || v.data_type == MAT_T_INT8) {
    text.assign(static_cast<const char*>(v.data), v.nbytes);
  } else {
    fail_file(where, "unsupported character encoding (matio data type " +
                         std::to_string(static_cast<int>(v.data_type)) + ")");
  }
  return std::string(trim(text));
}

// rad/s per unit of a MATLAB FrequencyUnit ('rad/TimeUnit' and 'cycles/TimeUnit' with the
// TimeUnit given, 'seconds' when there is none).
double matlab_frequency_scale(const std::string& unit, const std::string& time_unit,
                              const std::string& where) {
  static const std::pair<const char*, double> kTimeUnits[] = {
      {"nanoseconds", 1e-9}, {"microseconds", 1e-6}, {"milliseconds", 1e-3}, {"seconds", 1.0},
      {"minutes", 60.0},     {"hours", 3600.0},      {"days", 86400.0},     {"weeks", 604800.0}};
  const std::string u = lower(unit);
  if (u == "rad/s" || u == "rad/sec" || u == "rad/second") return 1.0;
  if (u == "hz") return kTwoPi;
  if (u == "khz") return kTwoPi * 1e3;
  if (u == "mhz") return kTwoPi * 1e6;
  if (u == "ghz") return kTwoPi * 1e9;
  if (u == "rpm") return kTwoPi / 60.0;
  if (u == "rad/timeunit" || u == "cycles/timeunit") {
    const std::string t = time_unit.empty() ? "seconds" : lower(time_unit);
    for (const auto& [name, seconds] : kTimeUnits)
      if (t == name) return (u == "rad/timeunit" ? 1.0 : kTwoPi) / seconds;
    fail_file(where, "TimeUnit '" + time_unit +
                         "': expected nanoseconds, microseconds, milliseconds, seconds, minutes, "
                         "hours, days or weeks");
  }
  fail_file(where, "FrequencyUnit '" + unit +
                       "': expected rad/s, Hz, kHz, MHz, GHz, rpm, rad/TimeUnit or "
                       "cycles/TimeUnit");
}

// The frequencies (scaled to rad/s), the response and the optional coherence of a .mat FRF,
// wherever they were found.
lti::FrequencyResponse mat_frequency_response(const matvar_t& fv, const std::string& fwhere,
                                              double scale, const matvar_t& hv,
                                              const std::string& hwhere, const matvar_t* cv,
                                              const std::string& cwhere) {
  if (!is_vector(fv)) fail_file(fwhere, "expected a vector, got " + dims_text(fv));
  if (fv.isComplex) fail_file(fwhere, "expected real frequencies, got a complex array");
  std::vector<double> fre, fim;
  numeric_data(fv, fwhere, fre, fim);
  const std::size_t nw = fre.size();
  if (nw == 0) fail_file(fwhere, "empty");
  Vector w(static_cast<Index>(nw));
  for (std::size_t k = 0; k < nw; ++k) {
    if (fre[k] < 0.0) {
      fail_file(fwhere, "negative frequency " + format_double(fre[k]) + " at entry " +
                            std::to_string(k + 1));
    }
    if (k > 0 && !(fre[k] > fre[k - 1])) {
      fail_file(fwhere, "frequencies must be strictly increasing, got " + format_double(fre[k]) +
                            " after " + format_double(fre[k - 1]) + " at entry " +
                            std::to_string(k + 1));
    }
    w(static_cast<Index>(k)) = scale == 1.0 ? fre[k] : scale * fre[k];
  }
  std::vector<double> hre, him;
  numeric_data(hv, hwhere, hre, him);
  Index ny = 1, nu = 1;
  if (is_vector(hv)) {
    if (hre.size() != nw) {
      fail_file(hwhere, "expected " + std::to_string(nw) + " entries (one per frequency), got " +
                            dims_text(hv));
    }
  } else {
    const std::size_t last = hv.rank == 3 ? hv.dims[2] : 1;
    if (hv.rank > 3 || last != nw) {
      fail_file(hwhere, "expected ny x nu x " + std::to_string(nw) + ", got " + dims_text(hv));
    }
    ny = static_cast<Index>(hv.dims[0]);
    nu = static_cast<Index>(hv.dims[1]);
  }
  std::vector<ComplexMatrix> response(nw, ComplexMatrix(ny, nu));
  for (std::size_t k = 0; k < nw; ++k)
    for (Index j = 0; j < nu; ++j)
      for (Index i = 0; i < ny; ++i) {
        const std::size_t at = static_cast<std::size_t>(i + ny * (j + nu * static_cast<Index>(k)));
        response[k](i, j) = Complex(hre[at], him[at]);
      }
  std::vector<Matrix> coherence;
  if (cv != nullptr) {
    if (cv->isComplex) fail_file(cwhere, "expected a real array, got a complex one");
    std::vector<double> cre, cim;
    numeric_data(*cv, cwhere, cre, cim);
    if (cre.size() != hre.size()) {
      fail_file(cwhere, "expected the shape of the response (" + dims_text(hv) + "), got " +
                            dims_text(*cv));
    }
    coherence.assign(nw, Matrix(ny, nu));
    for (std::size_t k = 0; k < nw; ++k)
      for (Index j = 0; j < nu; ++j)
        for (Index i = 0; i < ny; ++i) {
          const std::size_t at =
              static_cast<std::size_t>(i + ny * (j + nu * static_cast<Index>(k)));
          if (cre[at] < 0.0 || cre[at] > 1.0) {
            fail_file(cwhere, "entry " + std::to_string(at + 1) + " = " + format_double(cre[at]) +
                                  " is outside [0, 1]");
          }
          coherence[k](i, j) = cre[at];
        }
  }
  return lti::FrequencyResponse(std::move(w), std::move(response), std::move(coherence));
}

// "variables found: H (2 x 1), sys (1 x 1 struct: Frequency, Ts)" for a message.
std::string mat_variables_found(io::MatReader& file) {
  const std::vector<std::string> names = file.variable_names();
  if (names.empty()) return "the file holds no variables";
  std::string text = "variables found: ";
  bool object = false;
  for (std::size_t k = 0; k < names.size(); ++k) {
    text += (k ? ", " : "") + file.describe(names[k]);
    object = object || file.matlab_class(names[k]) == MAT_C_OPAQUE;
  }
  if (object) {
    text += "; a MATLAB object cannot be read: save struct(sys), or [resp, freq] = frdata(sys) "
            "and save resp and freq";
  }
  return text;
}

// A MATLAB frd saved as a structure (s = struct(sys), or fields set by hand): the one 1 x 1
// structure with fields Frequency and ResponseData.
lti::FrequencyResponse frd_structure(io::MatReader& file) {
  const std::string& source = file.source();
  std::vector<std::string> frds;
  for (const std::string& name : file.variable_names()) {
    if (file.matlab_class(name) != MAT_C_STRUCT) continue;
    const io::MatVariable v = file.read_any(name);
    if (Mat_VarGetStructFieldByName(v.get(), "Frequency", 0) != nullptr &&
        Mat_VarGetStructFieldByName(v.get(), "ResponseData", 0) != nullptr)
      frds.push_back(name);
  }
  if (frds.empty()) {
    fail_file(source, "no frequency variable: expected 'w' (rad/s), 'f' (Hz) or 'freq' (rad/s, "
                      "or the unit in 'FrequencyUnit'), or a MATLAB frd saved as a structure "
                      "with fields Frequency and ResponseData (struct(sys)); " +
                          mat_variables_found(file));
  }
  if (frds.size() > 1) {
    fail_file(source, "several frd structures (" + frds[0] + ", " + frds[1] +
                          (frds.size() > 2 ? ", ..." : "") + "): save one per file");
  }
  const io::MatVariable s = file.read_any(frds[0]);
  const std::string where = source + ": variable '" + frds[0] + "'";
  if (element_count(*s) != 1) fail_file(where, "expected a 1 x 1 structure, got " + dims_text(*s));
  auto field = [&](const char* name) -> const matvar_t* {
    return Mat_VarGetStructFieldByName(s.get(), name, 0);
  };
  const std::string unit_where = where + ", field 'FrequencyUnit'";
  const std::string unit = field("FrequencyUnit") ? mat_text(*field("FrequencyUnit"), unit_where)
                                                  : std::string("rad/TimeUnit");
  const std::string time_unit =
      field("TimeUnit") ? mat_text(*field("TimeUnit"), where + ", field 'TimeUnit'") : "";
  const double scale = matlab_frequency_scale(unit, time_unit, unit_where);
  return mat_frequency_response(*field("Frequency"), where + ", field 'Frequency'", scale,
                                *field("ResponseData"), where + ", field 'ResponseData'", nullptr,
                                "");
}

}  // namespace

lti::FrequencyResponse read_frf_mat(const std::filesystem::path& path) {
  io::MatReader file(path);  // every variable's declared size checked against the file
  const std::string& source = file.source();
  // Plain variables: w (rad/s), f (Hz), or freq in FrequencyUnit (MATLAB's default rad/s).
  std::string frequency_name;
  io::MatVariable frequency;
  for (const char* name : {"w", "f", "freq"}) {
    frequency = file.read(name);
    if (frequency) {
      frequency_name = name;
      break;
    }
  }
  if (!frequency) return frd_structure(file);
  if (!is_vector(*frequency)) {
    fail_file(source + ": variable '" + frequency_name + "'",
              "expected a vector, got " + dims_text(*frequency));
  }
  double scale = frequency_name == "w" ? 1.0 : kTwoPi;
  if (frequency_name == "freq") {
    const io::MatVariable unit = file.read_any("FrequencyUnit");
    const std::string where = source + ": variable 'FrequencyUnit'";
    scale = unit ? matlab_frequency_scale(mat_text(*unit, where), "", where) : 1.0;
  }
  std::string response_name = "H";
  io::MatVariable response = file.read("H");
  if (!response) {
    response_name = "resp";
    response = file.read("resp");
  }
  if (!response) {
    fail_file(source, "no response variable: expected 'H' or 'resp' beside '" + frequency_name +
                          "'; " + mat_variables_found(file));
  }
  io::MatVariable coherence = file.read("coherence");
  const std::string prefix = source + ": variable '";
  return mat_frequency_response(*frequency, prefix + frequency_name + "'", scale, *response,
                                prefix + response_name + "'", coherence.get(),
                                prefix + "coherence'");
}

bool write_frf_mat(const std::filesystem::path& path, const lti::FrequencyResponse& data,
                   MatVersion version) {
  std::filesystem::path temporary = path;
  temporary += ".tmp";
  std::error_code ignored;
  std::filesystem::remove(temporary, ignored);
  MatFile file(Mat_CreateVer(temporary.string().c_str(), nullptr,
                             version == MatVersion::kV73 ? MAT_FT_MAT73 : MAT_FT_MAT5));
  if (!file) {
    std::filesystem::remove(temporary, ignored);
    if (version == MatVersion::kV73) return false;
    fail_file(path.string(), "cannot create the .mat file");
  }
  const Index nw = data.num_frequencies(), ny = data.num_outputs(), nu = data.num_inputs();
  std::vector<double> w(data.frequencies().data(), data.frequencies().data() + nw);
  const std::size_t count = static_cast<std::size_t>(ny * nu * nw);
  std::vector<double> re(count), im(count), coherence(data.has_coherence() ? count : 0);
  for (Index k = 0; k < nw; ++k)
    for (Index j = 0; j < nu; ++j)
      for (Index i = 0; i < ny; ++i) {
        const std::size_t at = static_cast<std::size_t>(i + ny * (j + nu * k));
        re[at] = data.at(k)(i, j).real();
        im[at] = data.at(k)(i, j).imag();
        if (data.has_coherence()) coherence[at] = data.coherence()[k](i, j);
      }
  bool ok = true;
  auto write = [&](const char* name, int rank, std::size_t* dims, void* values, int flags) {
    MatVar v(Mat_VarCreate(name, MAT_C_DOUBLE, MAT_T_DOUBLE, rank, dims, values, flags));
    ok = ok && v && Mat_VarWrite(file.get(), v.get(), MAT_COMPRESSION_NONE) == 0;
  };
  std::size_t w_dims[2] = {static_cast<std::size_t>(nw), 1};
  write("w", 2, w_dims, w.data(), 0);
  std::size_t h_dims[3] = {static_cast<std::size_t>(ny), static_cast<std::size_t>(nu),
                           static_cast<std::size_t>(nw)};
  mat_complex_split_t split{re.data(), im.data()};
  write("H", 3, h_dims, &split, MAT_F_COMPLEX);
  if (data.has_coherence()) write("coherence", 3, h_dims, coherence.data(), 0);
  file.reset();
  if (!ok) {
    std::filesystem::remove(temporary, ignored);
    fail_file(path.string(), "matio failed to write a variable");
  }
  std::filesystem::rename(temporary, path);
  return true;
}

// ---------------------------------------------------------------- several measurements

namespace {

bool same_frequency(double a, double b, double tolerance) {
  return std::abs(a - b) <= tolerance * std::max(std::abs(a), std::abs(b));
}

// Index of the point of grid matching x, or -1.
Index find_match(const Vector& grid, double x, double tolerance) {
  const auto* begin = grid.data();
  const auto* end = grid.data() + grid.size();
  const auto* it = std::lower_bound(begin, end, x);
  for (const auto* candidate : {it, it == begin ? it : it - 1}) {
    if (candidate != end && same_frequency(*candidate, x, tolerance))
      return static_cast<Index>(candidate - begin);
  }
  return -1;
}

// Phase of each entry unwrapped along frequency.
std::vector<Matrix> unwrapped_phase(const lti::FrequencyResponse& data) {
  std::vector<Matrix> phase(static_cast<std::size_t>(data.num_frequencies()));
  for (Index k = 0; k < data.num_frequencies(); ++k) {
    phase[k] = data.at(k).array().arg().matrix();
    if (k == 0) continue;
    for (Index e = 0; e < phase[k].size(); ++e) {
      const double previous = phase[k - 1](e);
      double& p = phase[k](e);
      p += kTwoPi * std::round((previous - p) / kTwoPi);
    }
  }
  return phase;
}

}  // namespace

MeasurementSet combine_measurements(const std::vector<lti::FrequencyResponse>& measurements,
                                    const CombineOptions& options) {
  if (measurements.empty()) throw_invalid("measurements", "expected at least 1, got 0");
  if (!(options.relative_tolerance >= 0.0 && options.relative_tolerance < 0.5)) {
    throw_invalid("CombineOptions::relative_tolerance",
                  "expected a value in [0, 0.5), got " + format_double(options.relative_tolerance));
  }
  const Index ny = measurements[0].num_outputs(), nu = measurements[0].num_inputs();
  for (std::size_t i = 1; i < measurements.size(); ++i) {
    if (measurements[i].num_outputs() != ny || measurements[i].num_inputs() != nu) {
      throw_invalid("measurements[" + std::to_string(i) + "]",
                    "expected " + std::to_string(ny) + " x " + std::to_string(nu) +
                        " like measurements[0], got " +
                        std::to_string(measurements[i].num_outputs()) + " x " +
                        std::to_string(measurements[i].num_inputs()));
    }
  }
  const double tol = options.relative_tolerance;
  const std::size_t count = measurements.size();
  MeasurementSet set;
  set.dropped.assign(count, 0);
  set.interpolated.assign(count, 0);

  bool same = true;
  for (std::size_t i = 1; i < count && same; ++i) {
    const Vector& a = measurements[0].frequencies();
    const Vector& b = measurements[i].frequencies();
    same = a.size() == b.size();
    for (Index k = 0; same && k < a.size(); ++k) same = same_frequency(a(k), b(k), tol);
  }
  if (same) {
    set.frequencies = measurements[0].frequencies();
    set.combination = GridCombination::kSameGrid;
    for (const auto& m : measurements) {
      set.measurements.emplace_back(set.frequencies, m.response(), m.coherence(), m.channels());
    }
    set.message = std::to_string(count) + " measurement(s) on one grid of " +
                  std::to_string(set.frequencies.size()) + " points";
    return set;
  }
  if (options.policy == GridPolicy::kRequireSame) {
    throw_invalid("measurements", "grids differ (policy kRequireSame): measurements[0] has " +
                                      std::to_string(measurements[0].num_frequencies()) +
                                      " points; use kIntersect or kInterpolate");
  }

  // Intersection: points of grid 0 present in every grid.
  std::vector<Index> common;
  for (Index k = 0; k < measurements[0].num_frequencies(); ++k) {
    const double x = measurements[0].frequencies()(k);
    bool everywhere = true;
    for (std::size_t i = 1; i < count && everywhere; ++i)
      everywhere = find_match(measurements[i].frequencies(), x, tol) >= 0;
    if (everywhere) common.push_back(k);
  }
  Index smallest = measurements[0].num_frequencies();
  for (const auto& m : measurements) smallest = std::min(smallest, m.num_frequencies());
  bool intersect = options.policy == GridPolicy::kIntersect;
  if (options.policy == GridPolicy::kAuto)
    intersect = 2 * static_cast<Index>(common.size()) >= smallest && !common.empty();
  if (intersect) {
    if (common.empty()) {
      throw_invalid("measurements", "the grids have no frequency in common (policy kIntersect)");
    }
    set.combination = GridCombination::kIntersection;
    set.frequencies.resize(static_cast<Index>(common.size()));
    for (std::size_t c = 0; c < common.size(); ++c)
      set.frequencies(static_cast<Index>(c)) = measurements[0].frequencies()(common[c]);
    for (std::size_t i = 0; i < count; ++i) {
      const auto& m = measurements[i];
      std::vector<ComplexMatrix> response;
      std::vector<Matrix> coherence;
      for (Index c = 0; c < set.frequencies.size(); ++c) {
        const Index k = find_match(m.frequencies(), set.frequencies(c), tol);
        response.push_back(m.at(k));
        if (m.has_coherence()) coherence.push_back(m.coherence()[k]);
      }
      set.dropped[i] = m.num_frequencies() - set.frequencies.size();
      set.measurements.emplace_back(set.frequencies, std::move(response), std::move(coherence),
                                    m.channels());
    }
    set.message = "grids differ: kept the " + std::to_string(set.frequencies.size()) +
                  " frequencies common to all " + std::to_string(count) + " measurements";
    return set;
  }

  // Interpolation in log frequency onto grid 0 restricted to the common range.
  double low = measurements[0].frequencies()(0);
  double high = measurements[0].frequencies()(measurements[0].num_frequencies() - 1);
  for (const auto& m : measurements) {
    low = std::max(low, m.frequencies()(0));
    high = std::min(high, m.frequencies()(m.num_frequencies() - 1));
  }
  std::vector<double> grid;
  for (Index k = 0; k < measurements[0].num_frequencies(); ++k) {
    const double x = measurements[0].frequencies()(k);
    if (x >= low * (1.0 - tol) && x <= high * (1.0 + tol)) grid.push_back(x);
  }
  if (grid.empty()) {
    throw_invalid("measurements", "the grids do not overlap (common range " + format_double(low) +
                                      " .. " + format_double(high) + " rad/s is empty)");
  }
  set.combination = GridCombination::kInterpolation;
  set.frequencies = Eigen::Map<const Vector>(grid.data(), static_cast<Index>(grid.size()));
  for (std::size_t i = 0; i < count; ++i) {
    const auto& m = measurements[i];
    const Vector& x = m.frequencies();
    const std::vector<Matrix> phase = unwrapped_phase(m);
    std::vector<ComplexMatrix> response;
    std::vector<Matrix> coherence;
    for (Index c = 0; c < set.frequencies.size(); ++c) {
      const double t = set.frequencies(c);
      const Index k = find_match(x, t, tol);
      if (k >= 0) {
        response.push_back(m.at(k));
        if (m.has_coherence()) coherence.push_back(m.coherence()[k]);
        continue;
      }
      // x(j) < t < x(j + 1): t lies strictly inside the range of x.
      const Index j =
          static_cast<Index>(std::upper_bound(x.data(), x.data() + x.size(), t) - x.data()) - 1;
      const double x0 = x(j), x1 = x(j + 1);
      // Linear in log w; a segment starting at w = 0 is linear in w.
      const double s = x0 > 0.0 ? std::log(t / x0) / std::log(x1 / x0) : (t - x0) / (x1 - x0);
      ComplexMatrix h(ny, nu);
      for (Index e = 0; e < h.size(); ++e) {
        const Complex h0 = m.at(j)(e), h1 = m.at(j + 1)(e);
        if (h0 == 0.0 || h1 == 0.0) {
          h(e) = (1.0 - s) * h0 + s * h1;  // log|H| undefined: linear in H
        } else {
          const double log_magnitude =
              (1.0 - s) * std::log(std::abs(h0)) + s * std::log(std::abs(h1));
          const double p = (1.0 - s) * phase[j](e) + s * phase[j + 1](e);
          h(e) = std::polar(std::exp(log_magnitude), p);
        }
      }
      response.push_back(h);
      if (m.has_coherence())
        coherence.push_back((1.0 - s) * m.coherence()[j] + s * m.coherence()[j + 1]);
      ++set.interpolated[i];
    }
    Index inside = 0;
    for (Index k = 0; k < x.size(); ++k)
      if (x(k) >= low * (1.0 - tol) && x(k) <= high * (1.0 + tol)) ++inside;
    set.dropped[i] = x.size() - inside;
    set.measurements.emplace_back(set.frequencies, std::move(response), std::move(coherence),
                                  m.channels());
  }
  Index total_interpolated = 0;
  for (Index v : set.interpolated) total_interpolated += v;
  set.message = "grids differ: interpolated in log frequency onto the " +
                std::to_string(set.frequencies.size()) + " points of measurement 0 in " +
                format_double(low) + " .. " + format_double(high) + " rad/s (" +
                std::to_string(total_interpolated) + " interpolated values)";
  return set;
}

}  // namespace kestrel::weights
