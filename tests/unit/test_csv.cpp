#include <gtest/gtest.h>

#include <cmath>
#include <sstream>

#include "csv.hpp"

using namespace imufuse::codec;

TEST(Csv, ParsesRowWithEmptyCellAsNaN) {
  std::vector<double> v(3);
  CsvError e;
  ASSERT_TRUE(csv_parse_row("1.5,,-2e-3", v, e));
  EXPECT_DOUBLE_EQ(v[0], 1.5);
  EXPECT_TRUE(std::isnan(v[1]));
  EXPECT_DOUBLE_EQ(v[2], -2e-3);
}

TEST(Csv, RejectsNonNumericCellNamingTheColumn) {
  std::vector<double> v(3);
  CsvError e;
  ASSERT_FALSE(csv_parse_row("1,abc,3", v, e));
  EXPECT_EQ(e.column, 2u);
  EXPECT_NE(e.message.find("abc"), std::string::npos);
}

TEST(Csv, RejectsNaNAndInfinity) {
  std::vector<double> v(2);
  CsvError e;
  EXPECT_FALSE(csv_parse_row("1,nan", v, e));
  EXPECT_EQ(e.column, 2u);
  EXPECT_FALSE(csv_parse_row("inf,1", v, e));
  EXPECT_EQ(e.column, 1u);
}

TEST(Csv, RejectsWrongCellCount) {
  std::vector<double> v(3);
  CsvError e;
  EXPECT_FALSE(csv_parse_row("1,2", v, e));
  EXPECT_FALSE(csv_parse_row("1,2,3,4", v, e));
}

TEST(Csv, FormatRoundTripsExactly) {
  std::vector<double> in = {0.1, -1.0 / 3.0, std::nan(""), 6.02214076e23};
  std::string line;
  csv_format_row(in, line);
  EXPECT_EQ(line.back(), '\n');
  std::vector<double> out(in.size());
  CsvError e;
  ASSERT_TRUE(csv_parse_row(std::string_view(line).substr(0, line.size() - 1), out, e));
  EXPECT_EQ(out[0], in[0]);
  EXPECT_EQ(out[1], in[1]);
  EXPECT_TRUE(std::isnan(out[2]));
  EXPECT_EQ(out[3], in[3]);
}

TEST(Csv, ReaderReportsFileLineAndColumnName) {
  std::istringstream s("t,gyro0_x\n0,1\n0.005,x1\n");
  std::string err;
  auto r = CsvReader::open(s, "raw.csv", &err);
  ASSERT_TRUE(r) << err;
  EXPECT_EQ(r->column("gyro0_x"), 1);
  EXPECT_EQ(r->column("nope"), -1);
  std::vector<double> row;
  EXPECT_EQ(r->next(row), CsvReader::Status::Row);
  EXPECT_EQ(r->next(row), CsvReader::Status::Error);
  EXPECT_EQ(r->error().rfind("raw.csv:3:2 (gyro0_x):", 0), 0u) << r->error();
}

TEST(Csv, ReaderRejectsMissingHeaderAndDuplicates) {
  std::string err;
  std::istringstream a("1,2\n");
  EXPECT_FALSE(CsvReader::open(a, "a.csv", &err));
  std::istringstream b("t,t\n");
  EXPECT_FALSE(CsvReader::open(b, "b.csv", &err));
  EXPECT_NE(err.find("duplicate"), std::string::npos);
  std::istringstream c("");
  EXPECT_FALSE(CsvReader::open(c, "c.csv", &err));
}

TEST(Csv, LoadsHeaderlessWhitespaceColumns) {
  std::istringstream s("1 2\n3\t4\n\n5 6\n");
  NumericTable t;
  std::string err;
  ASSERT_TRUE(load_numeric_table(s, "w.txt", {}, t, &err)) << err;
  EXPECT_FALSE(t.had_header);
  ASSERT_EQ(t.names.size(), 2u);
  EXPECT_EQ(t.names[1], "col2");
  EXPECT_EQ(t.columns[1], (std::vector<double>{2, 4, 6}));
}

TEST(Csv, LoadSelectsColumnsAndNamesMissingOnes) {
  std::istringstream s("t,a,b\n0,1,2\n1,3,4\n");
  NumericTable t;
  std::string err;
  std::vector<std::string> want = {"b"};
  ASSERT_TRUE(load_numeric_table(s, "x.csv", want, t, &err)) << err;
  EXPECT_EQ(t.columns[0], (std::vector<double>{2, 4}));
  std::istringstream s2("t,a\n0,1\n");
  std::vector<std::string> bad = {"zz"};
  EXPECT_FALSE(load_numeric_table(s2, "x.csv", bad, t, &err));
  EXPECT_NE(err.find("no column 'zz'"), std::string::npos);
}

TEST(Csv, LoadRejectsRaggedWhitespaceRows) {
  std::istringstream s("1 2\n3\n");
  NumericTable t;
  std::string err;
  EXPECT_FALSE(load_numeric_table(s, "w.txt", {}, t, &err));
  EXPECT_EQ(err.rfind("w.txt:2:", 0), 0u) << err;
}

// ---- hostile input: linear cost, a width limit, escaped quotes --------------

namespace {

std::string repeated(const std::string& cell, std::size_t n, char sep) {
  std::string s;
  s.reserve(n * (cell.size() + 1));
  for (std::size_t i = 0; i < n; ++i) s += (i ? std::string(1, sep) : "") + cell;
  return s;
}

std::string wide_header(std::size_t n) {
  std::string s;
  for (std::size_t i = 0; i < n; ++i) s += (i ? ",c" : "c") + std::to_string(i);
  return s;
}

}  // namespace

// One line of a million numbers: refused at the limit, not split into a
// million columns (the cost used to grow with the square of the width).
TEST(Csv, AMillionWhitespaceColumnsAreRefusedNamingTheLimit) {
  std::istringstream s(repeated("1", 1'000'000, ' ') + "\n" + repeated("2", 1'000'000, ' ') + "\n");
  NumericTable t;
  std::string err;
  EXPECT_FALSE(load_numeric_table(s, "w.txt", {}, t, &err));
  EXPECT_EQ(err, "w.txt:1: more than 4096 columns (the most a row may have)");
  std::vector<double> row;
  CsvError e;
  EXPECT_FALSE(whitespace_parse_row(repeated("1", kMaxColumns + 1, ' '), row, e));
  EXPECT_NE(e.message.find("4096"), std::string::npos);
  EXPECT_TRUE(whitespace_parse_row(repeated("1", kMaxColumns, ' '), row, e));
  EXPECT_EQ(row.size(), kMaxColumns);
}

TEST(Csv, AMillionHeaderColumnsAreRefusedNamingTheLimit) {
  const std::string header = wide_header(1'000'000) + "\n";
  std::string err;
  std::istringstream a(header);
  EXPECT_FALSE(CsvReader::open(a, "h.csv", &err));
  EXPECT_EQ(err, "h.csv:1: more than 4096 columns (the most a row may have)");
  std::istringstream b(header);
  NumericTable t;
  EXPECT_FALSE(load_numeric_table(b, "h.csv", {}, t, &err));
  EXPECT_EQ(err, "h.csv:1: more than 4096 columns (the most a row may have)");
  // Just over the limit, where each name is short enough to fit a line.
  std::istringstream c(wide_header(kMaxColumns + 1) + "\n");
  EXPECT_FALSE(CsvReader::open(c, "h.csv", &err));
  EXPECT_NE(err.find("more than 4096 columns"), std::string::npos) << err;
  std::istringstream d(wide_header(kMaxColumns) + "\n");
  auto r = CsvReader::open(d, "h.csv", &err);
  ASSERT_TRUE(r) << err;
  EXPECT_EQ(r->header().size(), kMaxColumns);
}

// A line with no end is read only as far as the limit.
TEST(Csv, ALineLongerThanTheLimitIsRefused) {
  std::istringstream s("a\n" + std::string(kMaxLineBytes + 10, '7') + "\n");
  NumericTable t;
  std::string err;
  EXPECT_FALSE(load_numeric_table(s, "l.csv", {}, t, &err));
  EXPECT_EQ(err.rfind("l.csv:2: line longer than 1048576 bytes", 0), 0u) << err;
  std::istringstream r("a\n1\n" + std::string(kMaxLineBytes + 1, '7'));
  auto reader = CsvReader::open(r, "l.csv", &err);
  ASSERT_TRUE(reader) << err;
  std::vector<double> row;
  EXPECT_EQ(reader->next(row), CsvReader::Status::Row);
  EXPECT_EQ(reader->next(row), CsvReader::Status::Error);
  EXPECT_EQ(reader->error().rfind("l.csv:3: line longer than", 0), 0u) << reader->error();
}

// Lines longer than the reader's chunk, and a last line without '\n'.
TEST(Csv, LongLinesWithinTheLimitAreReadWhole) {
  const std::string wide = repeated("0.12345678901234567", 4000, ',');  // ~80 kB
  std::istringstream s(wide_header(4000) + "\n" + wide + "\n" + wide);
  std::string err;
  auto r = CsvReader::open(s, "w.csv", &err);
  ASSERT_TRUE(r) << err;
  std::vector<double> row;
  ASSERT_EQ(r->next(row), CsvReader::Status::Row) << r->error();
  EXPECT_EQ(row.size(), 4000u);
  EXPECT_EQ(row[3999], 0.12345678901234567);
  ASSERT_EQ(r->next(row), CsvReader::Status::Row) << r->error();
  EXPECT_EQ(r->next(row), CsvReader::Status::End);
  EXPECT_EQ(r->line_number(), 3u);
}

TEST(Csv, LoadRejectsADuplicateHeaderColumnNamingIt) {
  std::istringstream s("t,a,b,a\n0,1,2,3\n");
  NumericTable t;
  std::string err;
  EXPECT_FALSE(load_numeric_table(s, "d.csv", {}, t, &err));
  EXPECT_EQ(err, "d.csv:1:4: duplicate column 'a' (also column 2)");
}

// Error messages quote input with its control bytes escaped, and cut long.
TEST(Csv, ErrorsEscapeControlBytesAndCutLongCells) {
  std::vector<double> v(2);
  CsvError e;
  ASSERT_FALSE(csv_parse_row("1,\x1b[2J\x1b]0;owned\x07", v, e));
  EXPECT_EQ(e.message, "not a number: '\\x1b[2J\\x1b]0;owned\\x07'");
  ASSERT_FALSE(csv_parse_row("1," + std::string(10000, 'x'), v, e));
  EXPECT_EQ(e.message, "not a number: '" + std::string(40, 'x') + "...' (10000 bytes)");

  std::istringstream s("t,\x1b[31mred\n0,1\n0.1,z\n");
  std::string err;
  auto r = CsvReader::open(s, "e.csv", &err);
  ASSERT_TRUE(r) << err;
  std::vector<double> row;
  EXPECT_EQ(r->next(row), CsvReader::Status::Row);
  EXPECT_EQ(r->next(row), CsvReader::Status::Error);
  EXPECT_EQ(r->error(), "e.csv:3:2 (\\x1b[31mred): not a number: 'z'");

  std::istringstream d("a,\x1b" "c,\x1b" "c\n");
  EXPECT_FALSE(CsvReader::open(d, "d.csv", &err));
  EXPECT_EQ(err.find('\x1b'), std::string::npos) << err;
  EXPECT_NE(err.find("'\\x1bc'"), std::string::npos) << err;

  std::istringstream m("a,\x1b" "b\n1,2\n");
  NumericTable t;
  const std::vector<std::string> want = {"\x1b[0m"};
  EXPECT_FALSE(load_numeric_table(m, "m.csv", want, t, &err));
  EXPECT_EQ(err, "m.csv: no column '\\x1b[0m' (columns: a,\\x1bb)");
}
