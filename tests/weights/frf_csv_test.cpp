// CSV/TSV FRF reader: fixtures with every layout, exact error messages, round trips.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <numbers>

#include "kestrel/io/atomic_file.hpp"
#include "kestrel/weights/frf_readers.hpp"
#include "test_support.hpp"

namespace kestrel::weights {
namespace {

using ::testing::HasSubstr;
constexpr double kTwoPi = 2.0 * std::numbers::pi;

std::string message_of(std::string_view text, const FrfCsvOptions& options = {}) {
  try {
    parse_frf_csv(text, options, "t.csv");
  } catch (const InvalidInput& e) {
    return e.what();
  }
  return "no exception";
}

TEST(FrfCsv, DefaultLayoutNeedsNoOptions) {
  const auto data = read_frf_csv(testing::test_data_path("frf/default.csv"));
  ASSERT_EQ(data.num_frequencies(), 3);
  EXPECT_EQ(data.num_outputs(), 1);
  EXPECT_EQ(data.num_inputs(), 1);
  EXPECT_FALSE(data.has_coherence());
  // Hz -> rad/s is one multiplication: exact to one rounding.
  EXPECT_EQ(data.frequencies()(0), 0.1 * kTwoPi);
  EXPECT_EQ(data.frequencies()(2), 10.0 * kTwoPi);
  // Values with short binary expansions are read exactly.
  EXPECT_EQ(data.at(0)(0, 0), Complex(0.5, -0.25));
  EXPECT_EQ(data.at(1)(0, 0), Complex(0.125, -1.5));
  EXPECT_EQ(data.at(2)(0, 0), Complex(-0.0625, 0.03125));
}

TEST(FrfCsv, SemicolonDecimalCommaUnitRowDecibelDegrees) {
  FrfCsvOptions options;
  options.magnitude_column = "Magnitude";
  options.phase_column = "Phase";
  const auto data = read_frf_csv(testing::test_data_path("frf/semicolon_units.csv"), options);
  ASSERT_EQ(data.num_frequencies(), 3);
  EXPECT_DOUBLE_EQ(data.frequencies()(0), 1.5 * kTwoPi);
  // 20 dB at -90 deg is -10j; 0 dB at 180 deg is -1; -40 dB at -450 deg (unwrapped) is -0.01j.
  // polar() and 10^(x/20) are accurate to a few ulps of |H|.
  const double tol = 4e-16;
  EXPECT_NEAR(std::abs(data.at(0)(0, 0) - Complex(0, -10)), 0.0, 10 * tol);
  EXPECT_NEAR(std::abs(data.at(1)(0, 0) - Complex(-1, 0)), 0.0, tol);
  EXPECT_NEAR(std::abs(data.at(2)(0, 0) - Complex(0, -0.01)), 0.0, 0.01 * tol);
  ASSERT_TRUE(data.has_coherence());
  EXPECT_EQ(data.coherence()[0](0, 0), 0.99);
  EXPECT_EQ(data.coherence()[2](0, 0), 0.5);
}

TEST(FrfCsv, TabRadPerSecondLinearMagnitudeRadians) {
  const auto data = read_frf_csv(testing::test_data_path("frf/rad_tab.tsv"));
  ASSERT_EQ(data.num_frequencies(), 2);
  EXPECT_EQ(data.frequencies()(0), 2.0);
  EXPECT_EQ(data.frequencies()(1), 4.0);
  EXPECT_EQ(data.at(0)(0, 0), Complex(0.5, 0.0));
  EXPECT_NEAR(std::abs(data.at(1)(0, 0) - Complex(0.0, -0.25)), 0.0, 1e-16);
}

TEST(FrfCsv, WrappedAndUnwrappedPhaseGiveTheSameResponse) {
  const auto wrapped = parse_frf_csv("freq_hz,mag_db,phase_deg\n1,6,170\n2,0,-170\n3,-6,-10\n");
  const auto unwrapped = parse_frf_csv("freq_hz,mag_db,phase_deg\n1,6,170\n2,0,190\n3,-6,-370\n");
  for (Index k = 0; k < 3; ++k) {
    // cos/sin of angles differing by 360 deg agree to a few ulps of the angle (~ 6.6 rad).
    EXPECT_NEAR(std::abs(wrapped.at(k)(0, 0) - unwrapped.at(k)(0, 0)), 0.0, 1e-14) << k;
  }
}

TEST(FrfCsv, ExplicitMappingAndUnitsOverrideNames) {
  FrfCsvOptions options;
  options.frequency_column = "omega";
  options.frequency_unit = FrequencyUnit::kRadPerSecond;
  options.real_column = "real_part";
  options.imaginary_column = "imag_part";
  options.coherence_column = "gamma2";
  const auto data = parse_frf_csv(
      "note,omega,real_part,imag_part,gamma2\nignored,1,2,3,0.5\nalso ignored,2,4,5,1\n", options);
  EXPECT_EQ(data.frequencies()(1), 2.0);
  EXPECT_EQ(data.at(1)(0, 0), Complex(4, 5));
  EXPECT_EQ(data.coherence()[0](0, 0), 0.5);
}

TEST(FrfCsv, UnitRowWithResponseUnitsAndQuotes) {
  const auto data =
      parse_frf_csv("\"freq\",\"mag\",\"phase\"\n\"[Hz]\",\"rad/V\",\"[rad]\"\n1,2,0\n2,1,3.0\n");
  EXPECT_EQ(data.frequencies()(0), kTwoPi);
  EXPECT_EQ(data.at(0)(0, 0), Complex(2, 0));
  EXPECT_NEAR(std::abs(data.at(1)(0, 0) - std::polar(1.0, 3.0)), 0.0, 1e-16);
}

TEST(FrfCsv, BadFilesNameLineAndColumn) {
  EXPECT_EQ(message_of("freq_hz,re,im\n1,1,0\n2,1,0\n2,0.5,0\n"),
            "t.csv:4: column 1 ('freq_hz'): frequencies must be strictly increasing, got 2 "
            "again (duplicate of line 3)");
  EXPECT_EQ(message_of("freq_hz,re,im\n1,1,0\n3,1,0\n2,0.5,0\n"),
            "t.csv:4: column 1 ('freq_hz'): frequencies must be strictly increasing, got 2 "
            "after 3 on line 3");
  EXPECT_EQ(message_of("freq_hz,re,im\n1,nan,0\n"),
            "t.csv:2: column 2 ('re'): value is not finite");
  EXPECT_EQ(message_of("freq_hz,re,im\n1,1,x\n"),
            "t.csv:2: column 3 ('im'): expected a number, got 'x'");
  EXPECT_EQ(message_of("freq_hz,re,im\n-1,1,0\n"),
            "t.csv:2: column 1 ('freq_hz'): negative frequency -1");
  EXPECT_THAT(message_of("freq_hz,re\n1,1\n"),
              HasSubstr("t.csv: no response columns (columns: freq_hz, re; recognised, "));
  EXPECT_THAT(message_of("hz,re,im\n1,1,0\n"),
              HasSubstr("t.csv: no frequency column (columns: hz, re, im; recognised, "));
  EXPECT_THAT(message_of("freq_hz,mag_db\n1,1\n"),
              HasSubstr("t.csv: no phase column (columns: freq_hz, mag_db; recognised, "));
  // Truncated last line.
  EXPECT_EQ(message_of("freq_hz,re,im\n1,1,0\n2,1"), "t.csv:3: expected 3 columns, got 2");
  EXPECT_EQ(message_of("freq_hz,re,im\n"), "t.csv:1: no data rows after the header");
  EXPECT_EQ(message_of("# only a comment\n\n"), "t.csv:2: empty file (expected a header row)");
  EXPECT_EQ(message_of(""), "t.csv:1: empty file (expected a header row)");
  EXPECT_EQ(message_of("freq,re,im\nkHz,V,V\n1,1,0\n"),
            "t.csv:2: column 1 ('freq'): unknown frequency unit 'kHz'");
  EXPECT_EQ(message_of("freq,mag,phase\nHz,dB,grad\n1,1,0\n"),
            "t.csv:2: column 3 ('phase'): unknown phase unit 'grad'");
  EXPECT_EQ(message_of("freq_hz,re,im\nrad/s,,\n1,1,0\n"),
            "t.csv:2: column 1 ('freq_hz'): unit row says 'rad/s' but the column name implies Hz");
  EXPECT_EQ(message_of("freq_hz,mag_db,phase_deg\nHz,V/V,deg\n1,1,0\n"),
            "t.csv:2: column 2 ('mag_db'): unit row says 'V/V' but the column name implies dB");
  EXPECT_EQ(message_of("freq_hz,mag,phase_deg\n1,-1,0\n"),
            "t.csv:2: column 2 ('mag'): negative magnitude -1");
  EXPECT_EQ(message_of("freq_hz,re,im,coherence\n1,1,0,1.5\n"),
            "t.csv:2: column 4 ('coherence'): coherence must lie in [0, 1], got 1.5");
  EXPECT_EQ(message_of("freq_hz,re,im\nHz,-\n1,1,0\n"),
            "t.csv:2: unit row: expected 3 columns, got 2");
  FrfCsvOptions missing;
  missing.coherence_column = "gamma2";
  EXPECT_EQ(message_of("freq_hz,re,im\n1,1,0\n", missing),
            "t.csv: no coherence column named 'gamma2' (columns: freq_hz, re, im)");
  // Decimal comma is not accepted with ',' as separator (it would split the field).
  EXPECT_EQ(message_of("freq_hz,re,im\n1,0,5,0\n"), "t.csv:2: expected 3 columns, got 4");
  // Path in the message of the file reader.
  try {
    read_frf_csv(testing::test_data_path("frf/duplicate.csv"));
    FAIL() << "no exception";
  } catch (const InvalidInput& e) {
    EXPECT_THAT(e.what(), HasSubstr("duplicate.csv:4: column 1 ('freq_hz'): frequencies must be "
                                    "strictly increasing, got 2 again (duplicate of line 3)"));
  }
}

// Headers as instruments and MATLAB's writetable write them, each against the same data in the
// default layout (read by the path the tests above pin down): bit-identical results.
TEST(FrfCsv, InstrumentAndMatlabHeadersReadLikeTheDefaultLayout) {
  const auto polar = parse_frf_csv("freq_hz,mag_db,phase_deg\n1,20,-90\n2.5,0,180\n4,-6,30\n");
  const auto cartesian = parse_frf_csv("freq_hz,re,im\n1,0.5,-0.25\n2.5,0.125,-1.5\n4,-1,2\n");
  const auto radians = parse_frf_csv("freq_rad_s,mag,phase_rad\n2,0.5,0\n3,1.5,-1\n7,2,3\n");
  struct Case {
    const char* text;
    const lti::FrequencyResponse* expected;
  };
  const Case cases[] = {
      {"Frequency (Hz),Magnitude (dB),Phase (deg)\n1,20,-90\n2.5,0,180\n4,-6,30\n", &polar},
      {"FREQUENCY (HZ),MAGNITUDE (DB),PHASE (DEG)\n1,20,-90\n2.5,0,180\n4,-6,30\n", &polar},
      {"Frequency [Hz],Magnitude [dB],Phase [deg]\n1,20,-90\n2.5,0,180\n4,-6,30\n", &polar},
      {"Frequency,Magnitude,Phase\nHz,dB,deg\n1,20,-90\n2.5,0,180\n4,-6,30\n", &polar},
      {"Freq.(Hz);Amplitude(dB);Phase(°)\n1;20;-90\n2,5;0;180\n4;-6;30\n", &polar},
      {"f [Hz],Re(H),Im(H)\n1,0.5,-0.25\n2.5,0.125,-1.5\n4,-1,2\n", &cartesian},
      {"Frequency [Hz],Real,Imag\n1,0.5,-0.25\n2.5,0.125,-1.5\n4,-1,2\n", &cartesian},
      {"\"Frequency (Hz)\",\"Real\",\"Imaginary\"\n1,0.5,-0.25\n2.5,0.125,-1.5\n4,-1,2\n",
       &cartesian},
      {"Frequency (rad/s),Magnitude (rad/V),Phase (rad)\n2,0.5,0\n3,1.5,-1\n7,2,3\n", &radians},
      {"omega,abs(H),angle (rad)\n2,0.5,0\n3,1.5,-1\n7,2,3\n", &radians},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.text);
    const auto data = parse_frf_csv(c.text);
    ASSERT_EQ(data.num_frequencies(), c.expected->num_frequencies());
    EXPECT_EQ(data.frequencies(), c.expected->frequencies());
    for (Index k = 0; k < data.num_frequencies(); ++k)
      EXPECT_EQ(data.at(k), c.expected->at(k)) << k;
  }
  // And the numbers themselves: 1 Hz is 2 pi rad/s, 20 dB at -90 deg is -10j.
  EXPECT_EQ(polar.frequencies()(0), kTwoPi);
  EXPECT_NEAR(std::abs(polar.at(0)(0, 0) - Complex(0, -10)), 0.0, 4e-15);
}

TEST(FrfCsv, ExplicitMappingOfInstrumentColumns) {
  // A network analyser's S21 export: nothing in it is a recognised name.
  FrfCsvOptions options;
  options.frequency_column = "Freq(Hz)";
  options.magnitude_column = "S21(DB)";  // the unit in the brackets is read: dB
  options.phase_column = "s21(deg)";     // matched case-insensitively
  options.layout = ResponseLayout::kMagnitudePhase;
  const auto data = parse_frf_csv("Freq(Hz),S21(DB),S21(DEG)\n1,20,-90\n2.5,0,180\n", options);
  const auto expected = parse_frf_csv("freq_hz,mag_db,phase_deg\n1,20,-90\n2.5,0,180\n");
  EXPECT_EQ(data.frequencies(), expected.frequencies());
  EXPECT_EQ(data.at(1), expected.at(1));
  // Explicit units for bare names.
  FrfCsvOptions units;
  units.frequency_column = "x";
  units.frequency_unit = FrequencyUnit::kRadPerSecond;
  units.magnitude_column = "y";
  units.magnitude_unit = MagnitudeUnit::kDecibel;
  units.phase_column = "z";
  units.phase_unit = PhaseUnit::kRadians;
  units.layout = ResponseLayout::kMagnitudePhase;
  const auto bare = parse_frf_csv("x,y,z\n2,20,0\n", units);
  EXPECT_EQ(bare.frequencies()(0), 2.0);
  EXPECT_NEAR(std::abs(bare.at(0)(0, 0) - Complex(10, 0)), 0.0, 4e-15);
}

TEST(FrfCsv, HeaderUnitsThatCannotBeTrueAreRejected) {
  EXPECT_EQ(message_of("Frequency (kHz),Re,Im\n1,1,0\n"),
            "t.csv: column 1 ('Frequency (kHz)'): unknown frequency unit 'kHz'");
  EXPECT_EQ(message_of("Frequency (Hz),Magnitude (dB),Phase (grad)\n1,1,0\n"),
            "t.csv: column 3 ('Phase (grad)'): unknown phase unit 'grad'");
  EXPECT_EQ(message_of("freq_hz (rad/s),re,im\n1,1,0\n"),
            "t.csv: column 1 ('freq_hz (rad/s)'): the unit in the header contradicts the name");
  FrfCsvOptions radians;
  radians.frequency_unit = FrequencyUnit::kRadPerSecond;
  EXPECT_EQ(message_of("Frequency (Hz),Re,Im\n1,1,0\n", radians),
            "t.csv: column 1 ('Frequency (Hz)'): the header says Hz but the options say rad/s");
  EXPECT_EQ(message_of("Frequency (Hz),Re,Im\nrad/s,,\n1,1,0\n"),
            "t.csv:2: column 1 ('Frequency (Hz)'): unit row says 'rad/s' but the column name "
            "implies Hz");
  // A header nothing maps: the columns found and the names that would have been recognised.
  const std::string unmapped = message_of("Time (s),Voltage (V)\n0,1\n");
  EXPECT_THAT(unmapped, HasSubstr("t.csv: no frequency column (columns: Time (s), Voltage (V); "
                                  "recognised, case-insensitive"));
  EXPECT_THAT(unmapped, HasSubstr("frequency: freq_hz, f_hz, freq_rad_s"));
  EXPECT_THAT(unmapped, HasSubstr("--freq-col"));
  FrfCsvOptions wrong;
  wrong.magnitude_column = "Gain";
  EXPECT_EQ(message_of("Frequency (Hz),Magnitude (dB),Phase (deg)\n1,1,0\n", wrong),
            "t.csv: no magnitude column named 'Gain' (columns: Frequency (Hz), Magnitude (dB), "
            "Phase (deg))");
}

TEST(FrfCsv, InvalidOptionsAreRejected) {
  FrfCsvOptions options;
  options.separator = '|';
  EXPECT_THROW(parse_frf_csv("freq_hz|re|im\n1|1|0\n", options), InvalidInput);
  FrfCsvOptions present;
  present.unit_row = UnitRow::kPresent;
  EXPECT_EQ(message_of("freq_hz,re,im\n", present),
            "t.csv:1: expected a unit row after the header, got end of file");
}

TEST(FrfCsv, ZeroFrequencyIsAccepted) {
  // The DC line of an FFT analyser; FrequencyResponse allows w = 0.
  const auto data = parse_frf_csv("freq_hz,re,im\n0,2,0\n1,1,-1\n");
  EXPECT_EQ(data.frequencies()(0), 0.0);
}

// The bundled run cut two bytes before its end (inside the last number, the cut the hostile-
// input tally counted as the last silent wrong result) is refused; the whole file reads.
TEST(FrfCsv, RunCutInsideItsLastNumberIsRefused) {
  const std::filesystem::path source = std::filesystem::path(KESTREL_SOURCE_DIR) / "data/frf/gimbal_run1.csv";
  const std::string text = io::read_file(source);
  const std::filesystem::path cut = std::filesystem::temp_directory_path() /
                                    ("kestrel_frf_cut_" + std::to_string(::getpid()) + ".csv");
  io::write_file_atomically(cut, text.substr(0, text.size() - 2));
  EXPECT_THROW(read_frf_csv(cut), InvalidInput);
  io::write_file_atomically(cut, text);
  EXPECT_EQ(read_frf_csv(cut).num_frequencies(), read_frf_csv(source).num_frequencies());
  std::filesystem::remove(cut);
}

TEST(FrfCsv, FormatThenParseIsBitExact) {
  // Random SISO response with coherence; shortest round-trip numbers give back every bit,
  // frequencies included (Hz -> rad/s -> Hz is exact to the printed digits only through
  // format_double's round trip of w/(2 pi) and back).
  const Matrix r = testing::random_matrix(40, 3, 7);
  Vector w(40);
  std::vector<ComplexMatrix> h;
  std::vector<Matrix> g;
  for (Index k = 0; k < 40; ++k) {
    w(k) = std::pow(10.0, -1.0 + 0.1 * static_cast<double>(k)) * (1.0 + 0.01 * r(k, 0));
    h.push_back(ComplexMatrix::Constant(1, 1, Complex(r(k, 1), r(k, 2))));
    g.push_back(Matrix::Constant(1, 1, 0.5 + 0.5 * std::tanh(r(k, 0))));
  }
  const lti::FrequencyResponse data(w, h, g);
  const std::string text = format_frf_csv(data, 0, 0, {"round trip"});
  const auto back = parse_frf_csv(text);
  ASSERT_EQ(back.num_frequencies(), 40);
  for (Index k = 0; k < 40; ++k) {
    EXPECT_EQ(back.at(k)(0, 0), data.at(k)(0, 0));
    EXPECT_EQ(back.coherence()[k](0, 0), data.coherence()[k](0, 0));
    // w -> w/(2 pi) (one rounding, printed exactly) -> times 2 pi (one rounding): 2 ulps.
    EXPECT_NEAR(back.frequencies()(k), w(k), 4 * std::numeric_limits<double>::epsilon() * w(k));
  }
  EXPECT_THROW(format_frf_csv(data, 1, 0), InvalidInput);
}

}  // namespace
}  // namespace kestrel::weights
