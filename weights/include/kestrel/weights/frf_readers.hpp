// Readers for measured frequency-response functions (FRFs): CSV/TSV tables, UFF/UNV dataset 58
// and MATLAB .mat files, plus the combination of several measurements of one channel.
//
// Every reader returns lti::FrequencyResponse data (w in rad/s, strictly increasing and >= 0:
// an analyser's DC line is kept, H(w_k) complex ny x nu, optional magnitude-squared coherence
// gamma^2 in [0, 1]) and rejects a defect with InvalidInput naming the file and line/column (text
// formats) or variable (.mat): non-increasing or duplicate frequencies, NaN/Inf, negative
// frequencies, missing columns, truncated files, unknown units.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "kestrel/lti/frequency_response_data.hpp"
#include "kestrel/base/format.hpp"
#include "kestrel/base/invalid_input.hpp"

namespace kestrel::weights {

enum class FrequencyUnit { kHertz, kRadPerSecond };
enum class MagnitudeUnit { kLinear, kDecibel };  // dB: |H| = 10^(mag_db / 20)
enum class PhaseUnit { kDegrees, kRadians };
// How the complex response is stored: re/im columns, or magnitude and phase columns.
enum class ResponseLayout { kRealImaginary, kMagnitudePhase };
enum class UnitRow { kAuto, kPresent, kAbsent };

// Column mapping of a CSV/TSV FRF table (one channel per file). Every field left empty/unset is
// found automatically from the header, whose names are matched case-insensitively after a
// trailing unit in parentheses or brackets is split off ("Frequency (Hz)", "f [Hz]",
// "Magnitude (dB)"; "Re(H)", "Phase(G1)": a signal of up to 3 letters and digits after a
// response name is its argument, not a unit):
//   frequency: "freq_hz"/"f_hz" (Hz), "freq_rad_s"/"w_rad_s"/"w"/"omega" (rad/s),
//   "freq"/"frequency"/"f" (unit from the header or the unit row, Hz when there is none);
//   response: "re"/"real" + "im"/"imag"/"imaginary", else a magnitude ("mag", "magnitude",
//   "amplitude", "abs": linear unless dB; "mag_db") + a phase ("phase", "angle", "arg",
//   "phase_deg", "phase_rad"; degrees unless rad);
//   coherence: "coherence" (magnitude-squared, gamma^2 in [0, 1]) if present.
// An explicit column name matches the cell as written or its recognised name. A header nothing
// maps is an InvalidInput listing the columns found and the recognised names; a unit in the
// header must be known (Hz, rad/s, dB, deg, rad; any label on a magnitude) and agree with the
// name, the unit row and the options.
// Phase may be wrapped or unwrapped: only cos/sin of it are used.
// A unit row (the line after the header) holds one unit per column: frequency "Hz" | "rad/s";
// magnitude "dB" | "" | "-" | "1" | "lin" or any response unit (e.g. "rad/V", taken as linear);
// phase "deg" | "degree(s)" | "rad"; other columns are not checked. A unit row that contradicts
// an explicit option or the column name (freq_hz with "rad/s") is rejected.
struct FrfCsvOptions {
  std::string frequency_column;
  std::optional<FrequencyUnit> frequency_unit;
  std::optional<ResponseLayout> layout;
  std::string real_column, imaginary_column;
  std::string magnitude_column, phase_column;
  std::optional<MagnitudeUnit> magnitude_unit;
  std::optional<PhaseUnit> phase_unit;
  // Empty: "coherence" when the header has it. Set: the column must exist.
  std::string coherence_column;
  // kAuto: the line after the header is a unit row when its frequency field is not a number.
  UnitRow unit_row = UnitRow::kAuto;
  // 0: detected from the header (tab, then ';', then ','). With ';' or tab a decimal comma is
  // accepted ("0,5" = 0.5).
  char separator = 0;
  lti::FrequencyResponseChannels channels;  // names/units for the 1 x 1 result
};

// Parses a CSV/TSV FRF table into a 1 x 1 FrequencyResponse. Lines starting with '#' and blank
// lines are skipped; extra columns are ignored. Messages: "<source>:<line>: column <j> ('<name>'):
// ...", "<source>: no frequency column ...".
lti::FrequencyResponse parse_frf_csv(std::string_view text, const FrfCsvOptions& options = {},
                                     std::string_view source = "csv");
lti::FrequencyResponse read_frf_csv(const std::filesystem::path& path,
                                    const FrfCsvOptions& options = {});

// Channel (output, input) of data as "freq_hz,re,im[,coherence]" in shortest round-trip form
// (the default layout, read back bit for bit by parse_frf_csv). Optional '#' comment lines first.
std::string format_frf_csv(const lti::FrequencyResponse& data, Index output = 0, Index input = 0,
                           const std::vector<std::string>& comments = {});

// One function of a UFF dataset 58 (records 1..12 of the I-DEAS universal file format).
struct UffFunction {
  std::vector<std::string> id_lines;  // records 1..5
  int function_type = 0;              // 4 = FRF, 6 = coherence, ...
  int function_id = 0, version = 0, load_case = 0;
  std::string response_entity, reference_entity;
  int response_node = 0, response_direction = 0, reference_node = 0, reference_direction = 0;
  int ordinate_type = 0;  // 2/4 real single/double, 5/6 complex single/double
  bool even_spacing = false;
  std::string abscissa_label, abscissa_units, ordinate_label, ordinate_units;
  Vector abscissa;             // as stored (Hz for frequency functions)
  ComplexVector ordinate;      // imaginary part 0 for real ordinates
  std::size_t first_line = 0;  // line of the dataset's "58" record
};

// All dataset-58 functions of an ASCII UFF/UNV file, in file order; other datasets are skipped.
// Fixed-column parsing of records 6, 7 and 12 as the format defines them (fields may run
// together), Fortran 'D' exponents accepted. Binary 58b datasets (the "58b" line's byte
// ordering 1 little / 2 big endian, floating-point format 2 = IEEE 754 only, 11 ASCII lines,
// byte count; then records 1..11 in ASCII and record 12 as raw 4- or 8-byte values of the
// ordinate's precision, the uneven abscissa included, then '-1') are read as well.
std::vector<UffFunction> parse_uff58(std::string_view text, std::string_view source = "uff");

// One FRF (function type 4) of a UFF file with its coherence, if the file holds a coherence
// function (type 6) for the same response/reference node and direction on the same abscissa.
struct UffFrf {
  lti::FrequencyResponse data;  // 1 x 1, w in rad/s
  int response_node = 0, response_direction = 0, reference_node = 0, reference_direction = 0;
  std::string name;  // record 1
};

// The FRFs of a UFF file (abscissa in Hz unless record 8's units label says rad/s; complex
// ordinates required). Throws when the file holds no FRF.
std::vector<UffFrf> parse_uff58_frf(std::string_view text, std::string_view source = "uff");
std::vector<UffFrf> read_uff58_frf(const std::filesystem::path& path);

// Writes FRFs (channel (0, 0) of each) as dataset 58, complex double, uneven spacing, abscissa
// in Hz, function type 4 (and a type-6 coherence function when the data has coherence).
std::string format_uff58(const std::vector<UffFrf>& frfs);
// The same as binary 58b: complex/real double values, abscissa in double (bit-exact round trip).
std::string format_uff58b(const std::vector<UffFrf>& frfs, bool big_endian = false);

// MATLAB .mat (v5, and v7.3 when matio has HDF5): real vector `w` (rad/s), `f` (Hz) or `freq`
// (unit from a text variable `FrequencyUnit`, else rad/s), complex `H` or `resp` as a vector of
// nw entries (1 x 1 response) or ny x nu x nw, optional real `coherence` of its shape. Without
// those, MATLAB's frd saved as a structure (struct(sys)): the one 1 x 1 structure with fields
// `Frequency` and `ResponseData` (ny x nu x nw), `FrequencyUnit` ('rad/s', 'Hz', 'kHz', 'MHz',
// 'GHz', 'rpm', 'rad/TimeUnit', 'cycles/TimeUnit' with field `TimeUnit`; absent:
// 'rad/TimeUnit' in seconds, MATLAB's default). Messages name the variable (and field):
// "<path>: variable 'H': expected ..."; a missing variable lists the variables found, with each
// structure's fields.
lti::FrequencyResponse read_frf_mat(const std::filesystem::path& path);

enum class MatVersion { kV5, kV73 };
// Writes w (rad/s), H (ny x nu x nw complex double) and coherence (when present). Returns false
// when matio cannot create that version (v7.3 without HDF5); throws on a write error.
bool write_frf_mat(const std::filesystem::path& path, const lti::FrequencyResponse& data,
                   MatVersion version = MatVersion::kV5);

// Reads one measured-FRF file, choosing the reader by extension: .mat (read_frf_mat),
// .uff/.unv (every FRF of dataset 58 in the file, in file order), anything else CSV/TSV
// (read_frf_csv with `csv`). One home for the choice: every command that takes --frf calls this.
std::vector<lti::FrequencyResponse> read_frf_file(const std::filesystem::path& path,
                                                  const FrfCsvOptions& csv = {});

// Several measurements of one channel on a common grid.
enum class GridPolicy {
  kAuto,         // same grid if all agree, else intersection if it keeps >= half of the
                 // smallest grid, else log-frequency interpolation
  kRequireSame,  // all grids equal (relative tolerance), else InvalidInput
  kIntersect,    // frequencies present in every grid (relative tolerance)
  kInterpolate,  // the first grid within the common range; others interpolated in log w
};
enum class GridCombination { kSameGrid, kIntersection, kInterpolation };

struct CombineOptions {
  GridPolicy policy = GridPolicy::kAuto;
  // Two frequencies match when |w1 - w2| <= relative_tolerance * max(w1, w2).
  double relative_tolerance = 1e-9;
};

struct MeasurementSet {
  Vector frequencies;                                // common grid, rad/s
  std::vector<lti::FrequencyResponse> measurements;  // all on `frequencies`
  GridCombination combination = GridCombination::kSameGrid;
  // Per input measurement: points dropped (outside the common grid) and points interpolated.
  std::vector<Index> dropped, interpolated;
  std::string message;  // one line saying what was done
};

// Brings measurements (same ny x nu) to one grid. Interpolation is linear in log w on log|H_ij|
// and on the phase unwrapped along frequency (and linear on coherence), so a power law
// c (jw)^a is reproduced exactly; the error for smooth data is O(h^2), h the log-w step. Throws
// InvalidInput when shapes differ, when grids do not overlap, or when the intersection is empty /
// kRequireSame fails.
MeasurementSet combine_measurements(const std::vector<lti::FrequencyResponse>& measurements,
                                    const CombineOptions& options = {});

}  // namespace kestrel::weights
