#include "kestrel/io/csv_table.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>

#include "kestrel/io/atomic_file.hpp"

#include "test_support.hpp"

namespace kestrel::io {
namespace {

std::string csv_error(const std::string& text) {
  try {
    parse_csv_table(text, "u.csv");
  } catch (const InvalidInput& e) {
    return e.what();
  }
  return "";
}

TEST(CsvTable, ParsesHeaderSeparatorsAndComments) {
  const CsvTable t = parse_csv_table("# recorded input\nt,u1,u2\n0,1,2\n\n0.5,-3e-2,+4\n");
  EXPECT_EQ(t.header, (std::vector<std::string>{"t", "u1", "u2"}));
  Matrix expected(2, 3);
  expected << 0, 1, 2, 0.5, -0.03, 4;
  EXPECT_EQ(t.values, expected);
  EXPECT_EQ(t.column("u2"), 2);
  const CsvTable semicolon = parse_csv_table("f;mag\r\n1,5;2,25\r\n");
  EXPECT_EQ(semicolon.values(0, 0), 1.5);
  EXPECT_EQ(semicolon.values(0, 1), 2.25);
  const CsvTable tabs = parse_csv_table("a\tb\n1\t2\n");
  EXPECT_EQ(tabs.values(0, 1), 2.0);
}

TEST(CsvTable, RoundTripsEveryBit) {
  const Matrix values = testing::random_matrix(17, 4, 7) * 1e-9;
  const CsvTable back = parse_csv_table(format_csv_table({"a", "b", "c", "d"}, values));
  EXPECT_EQ(back.values, values);
}

TEST(CsvTable, RejectsDefectsWithLineAndColumn) {
  EXPECT_EQ(csv_error("t,u\n0,1\n1\n"), "u.csv:3: expected 2 columns, got 1");
  EXPECT_EQ(csv_error("t,u\n0,abc\n"), "u.csv:2: column 2 ('u'): expected a number, got 'abc'");
  EXPECT_EQ(csv_error("t,u\n0,nan\n"), "u.csv:2: column 2 ('u'): value is not finite");
  EXPECT_EQ(csv_error("t,u\n0,\n"), "u.csv:2: column 2 ('u'): expected a number, got ''");
  EXPECT_EQ(csv_error(""), "u.csv:0: empty file (expected a header row)");
  EXPECT_EQ(csv_error("t,u\n"), "u.csv:1: no data rows after the header");
  EXPECT_EQ(csv_error("t,,u\n1,2,3\n"), "u.csv:1: empty column name in the header");
  EXPECT_THROW(parse_csv_table("t\n1\n").column("u"), InvalidInput);
}

// RFC 4180 on the header: names with separators, quotes and line breaks round-trip; plain
// names stay unquoted (the files of every other writer and reader are unchanged).
TEST(CsvTable, QuotesHeaderNamesThatNeedItAndReadsThemBack) {
  EXPECT_EQ(quote_csv_field("y1"), "y1");
  EXPECT_EQ(quote_csv_field("y,evil"), "\"y,evil\"");
  EXPECT_EQ(quote_csv_field("say \"hi\""), "\"say \"\"hi\"\"\"");
  EXPECT_EQ(quote_csv_field(" padded"), "\" padded\"");
  EXPECT_EQ(quote_csv_field("#1"), "\"#1\"");
  const std::vector<std::string> header = {"#t",        "y,evil",      "a;b",
                                           "tab\there", "line\nbreak", "cr\r\nlf",
                                           "q\"uote\"", " edge ",      "plain"};
  const Matrix values = testing::random_matrix(3, static_cast<Index>(header.size()), 11);
  const std::string text = format_csv_table(header, values);
  const CsvTable back = parse_csv_table(text);
  EXPECT_EQ(back.header, header);
  EXPECT_EQ(back.values, values);
  // The separator is found outside quotes: a quoted ';' or tab does not make it one.
  const CsvTable comma = parse_csv_table("\"a;b\",\"c\td\"\n1,2\n");
  EXPECT_EQ(comma.header, (std::vector<std::string>{"a;b", "c\td"}));
  // Blanks around a quoted name are dropped, those inside kept; CRLF endings are fine.
  EXPECT_EQ(parse_csv_table(" \" y \" ,z\r\n1,2\r\n").header,
            (std::vector<std::string>{" y ", "z"}));
  // A line break inside quotes counts for the line numbers of later errors.
  EXPECT_EQ(csv_error("t,\"y\nz\"\n0,1\n1\n"), "u.csv:4: expected 2 columns, got 1");
  EXPECT_EQ(csv_error("t,\"y\n0,1\n"), "u.csv:1: unterminated quote in the header");
  EXPECT_EQ(csv_error("t,\"y\"z\n0,1\n"), "u.csv:1: text after the closing quote of column 2");
  EXPECT_EQ(csv_error("t,\"\"\n0,1\n"), "u.csv:1: empty column name in the header");
}

// A file cut inside its last number parses as other valid data ("0.25" -> "0.2"), so a file
// read from disk must end with a line break; a complete file with one reads as before.
TEST(CsvTable, FileWithoutFinalLineBreakIsRefusedAsTruncated) {
  const std::filesystem::path path =
      std::filesystem::temp_directory_path() / ("kestrel_csv_cut_" + std::to_string(::getpid()) + ".csv");
  io::write_file_atomically(path, "t,u\n0,1\n1,0.2");
  try {
    read_csv_table(path);
    ADD_FAILURE() << "a file without its final line break was accepted";
  } catch (const InvalidInput& e) {
    EXPECT_EQ(std::string(e.what()), path.string() +
                                         ":3: the last line has no line break: the file looks "
                                         "truncated (if it is complete, end it with a newline)");
  }
  io::write_file_atomically(path, "t,u\r\n0,1\r\n1,0.25\r\n");
  EXPECT_EQ(read_csv_table(path).values(1, 1), 0.25);
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace kestrel::io
