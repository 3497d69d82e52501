// The fast column reader (column_reader.hpp) against load_numeric_table: the
// same values and the same errors on every input, however the text is cut
// into chunks and however many threads parse it, except for cells of columns
// that were not asked for, which it does not convert.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "column_reader.hpp"
#include "csv.hpp"
#include "temp_dir.hpp"

using namespace imufuse::codec;

namespace {

// Chunk sizes from one line per chunk to the whole text in one, and thread counts.
const std::size_t kChunkSizes[] = {1, 2, 3, 7, 16, 61, 1 << 20};
const unsigned kThreads[] = {1, 2, 3};

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// parse_columns and load_numeric_table agree on `text`: both fail with the
// same message, or both give the same columns, bit for bit.
void expect_same_as_load_table(const std::string& text, const std::vector<std::string>& wanted,
                               const std::string& what) {
  std::istringstream in(text);
  NumericTable want;
  std::string want_err;
  const bool want_ok = load_numeric_table(in, "f.csv", wanted, want, &want_err);
  for (std::size_t chunk : kChunkSizes)
    for (unsigned threads : kThreads) {
      ColumnData got;
      std::string err;
      const bool ok = parse_columns(text, "f.csv", wanted, got, &err, {threads, chunk});
      const std::string where = what + " (chunk " + std::to_string(chunk) + ", threads " +
                                std::to_string(threads) + ")\n" + text;
      ASSERT_EQ(ok, want_ok) << where << "\nload_numeric_table: " << want_err << "\nparse_columns: " << err;
      if (!ok) {
        EXPECT_EQ(err, want_err) << where;
        continue;
      }
      ASSERT_EQ(got.columns.size(), want.columns.size()) << where;
      EXPECT_EQ(got.had_header, want.had_header) << where;
      for (std::size_t c = 0; c < want.columns.size(); ++c) {
        ASSERT_EQ(got.columns[c].size(), want.columns[c].size()) << where;
        EXPECT_EQ(got.rows, want.columns[c].size()) << where;
        std::size_t first_nan = kNoRow;
        for (std::size_t r = 0; r < want.columns[c].size(); ++r) {
          EXPECT_TRUE(same_bits(got.columns[c][r], want.columns[c][r]))
              << where << "\ncolumn " << c << " row " << r << ": " << got.columns[c][r] << " vs "
              << want.columns[c][r];
          if (first_nan == kNoRow && std::isnan(want.columns[c][r])) first_nan = r;
        }
        EXPECT_EQ(got.first_empty[c], first_nan) << where << "\ncolumn " << c;
      }
    }
}

// A cell as a recording might hold it, or (bad) one that must be refused.
std::string random_cell(std::mt19937_64& rng, bool allow_bad) {
  std::uniform_int_distribution<int> kind(0, allow_bad ? 15 : 10);
  std::uniform_real_distribution<double> value(-1e3, 1e3);
  char buf[64];
  switch (kind(rng)) {
    case 0: return "";
    case 1: return " ";
    case 2: std::snprintf(buf, sizeof buf, " %.6g ", value(rng)); return buf;
    case 3: std::snprintf(buf, sizeof buf, "+%.3f", value(rng)); return buf;
    case 4: std::snprintf(buf, sizeof buf, "%.17g", value(rng) * 1e-9); return buf;
    case 5: std::snprintf(buf, sizeof buf, "%.3e", value(rng)); return buf;
    case 6: return std::to_string(static_cast<int>(value(rng)));
    case 7: return "-0";
    case 8: return ".5";
    case 9: return "7.";
    case 10: std::snprintf(buf, sizeof buf, "%.17g", value(rng)); return buf;
    case 11: return "abc";
    case 12: return "nan";
    case 13: return "-inf";
    case 14: return "1e";
    default: return "1.5x";
  }
}

std::string random_csv(std::mt19937_64& rng, std::size_t columns, std::size_t rows, bool allow_bad) {
  std::uniform_int_distribution<int> pct(0, 99);
  const bool crlf = pct(rng) < 30;
  const char* eol = crlf ? "\r\n" : "\n";
  std::string s;
  for (std::size_t c = 0; c < columns; ++c) s += (c ? ",c" : "c") + std::to_string(c);
  s += eol;
  for (std::size_t r = 0; r < rows; ++r) {
    if (pct(rng) < 5) s += pct(rng) < 50 ? "" : " \t";  // a blank line
    else {
      std::size_t cells = columns;
      if (allow_bad && pct(rng) < 3) cells = pct(rng) < 50 ? columns + 1 : columns - 1;
      for (std::size_t c = 0; c < cells; ++c) s += (c ? "," : "") + random_cell(rng, allow_bad && pct(rng) < 4);
    }
    if (r + 1 < rows || pct(rng) < 70) s += eol;  // sometimes no end to the last line
  }
  return s;
}

std::string random_whitespace(std::mt19937_64& rng, std::size_t columns, std::size_t rows, bool allow_bad) {
  std::uniform_int_distribution<int> pct(0, 99);
  std::uniform_real_distribution<double> value(-1e3, 1e3);
  const char* blanks[] = {" ", "\t", "  ", " \t "};
  std::string s = pct(rng) < 20 ? "\n \n" : "";  // leading blank lines
  char buf[64];
  for (std::size_t r = 0; r < rows; ++r) {
    std::size_t cells = columns;
    if (allow_bad && r > 0 && pct(rng) < 3) cells = pct(rng) < 50 ? columns + 1 : columns - 1;
    if (pct(rng) < 30) s += blanks[pct(rng) % 4];
    for (std::size_t c = 0; c < cells; ++c) {
      if (c) s += blanks[pct(rng) % 4];
      if (allow_bad && pct(rng) < 2) {
        s += pct(rng) < 50 ? "x1" : "inf";
      } else {
        std::snprintf(buf, sizeof buf, "%.17g", value(rng));
        s += buf;
      }
    }
    s += pct(rng) < 20 ? "\r\n" : "\n";
  }
  return s;
}

}  // namespace

TEST(ColumnReader, AgreesWithLoadNumericTableOnRandomCsv) {
  std::mt19937_64 rng(20261217);
  for (int i = 0; i < 120; ++i) {
    const std::size_t columns = 1 + rng() % 5, rows = rng() % 30;
    const bool bad = i % 3 == 2;
    expect_same_as_load_table(random_csv(rng, columns, rows, bad), {}, "csv " + std::to_string(i));
    if (HasFatalFailure()) return;
  }
}

TEST(ColumnReader, AgreesWithLoadNumericTableOnRandomWhitespaceColumns) {
  std::mt19937_64 rng(7);
  for (int i = 0; i < 80; ++i) {
    const std::size_t columns = 1 + rng() % 4, rows = 1 + rng() % 25;
    expect_same_as_load_table(random_whitespace(rng, columns, rows, i % 2 == 1), {}, "ws " + std::to_string(i));
    if (HasFatalFailure()) return;
  }
}

TEST(ColumnReader, AgreesOnTheFormatErrorsOfTheFirstLine) {
  for (const char* text : {"", "\n \n", "1,2\n3,4\n", "a,,b\n1,2,3\n", "a,b,a\n1,2,3\n", "1 2 abc\n", "t,a\n",
                           "  \n\t\nt,a\r\n0,1\r\n"})
    expect_same_as_load_table(text, {}, "first line");
  expect_same_as_load_table("t,a\n0,1\n", {"zz"}, "missing column");
  expect_same_as_load_table("a\n" + std::string(kMaxLineBytes + 10, '7') + "\n", {}, "long data line");
  expect_same_as_load_table(std::string(kMaxLineBytes + 10, 'x') + "\n", {}, "long header");
}

TEST(ColumnReader, ChosenColumnsComeInTheOrderAsked) {
  const std::string text = "t,a,b,c\n0,1,2,3\n1,4,5,6\n";
  for (std::size_t chunk : kChunkSizes) {
    ColumnData d;
    std::string err;
    const std::vector<std::string> want = {"c", "a", "c"};
    ASSERT_TRUE(parse_columns(text, "x.csv", want, d, &err, {2, chunk})) << err;
    EXPECT_EQ(d.names, (std::vector<std::string>{"t", "a", "b", "c"}));
    ASSERT_EQ(d.columns.size(), 3u);
    EXPECT_EQ(d.columns[0], (std::vector<double>{3, 6}));
    EXPECT_EQ(d.columns[1], (std::vector<double>{1, 4}));
    EXPECT_EQ(d.columns[2], d.columns[0]);  // asked for twice
    EXPECT_EQ(d.rows, 2u);
  }
}

// The one difference from load_numeric_table: a column not asked for is not
// converted. Its cells are still counted.
TEST(ColumnReader, CellsOfColumnsNotAskedForAreCountedNotConverted) {
  const std::string text = "t,a,junk,b\n0,1,what,2\n1,3,,4\n";
  ColumnData d;
  std::string err;
  const std::vector<std::string> want = {"a", "b"};
  ASSERT_TRUE(parse_columns(text, "x.csv", want, d, &err)) << err;
  EXPECT_EQ(d.columns[0], (std::vector<double>{1, 3}));
  EXPECT_EQ(d.columns[1], (std::vector<double>{2, 4}));
  const std::vector<std::string> first_two = {"t", "a"};
  EXPECT_FALSE(parse_columns("t,a,b,c\n0,1,2,3\n1,2,3\n", "x.csv", first_two, d, &err));
  EXPECT_EQ(err, "x.csv:3: 3 cells where the header has 4");
  EXPECT_FALSE(parse_columns("t,a,b,c\n0,1,2,3\n1,2,3,4,5\n", "x.csv", first_two, d, &err));
  EXPECT_EQ(err, "x.csv:3: more cells than the header's 4 columns");
}

// A bad cell far into the file, in a chunk parsed by another thread, is
// reported with its own line and column, and the first bad cell wins.
TEST(ColumnReader, ABadCellInALaterChunkNamesItsLineAndColumn) {
  std::string text = "t,gyro_x,gyro_y\n";
  for (int i = 0; i < 5000; ++i) text += std::to_string(i) + ",0.25,-1.5e-3\n";  // lines 2..5001
  std::string late = text + "5000,0.25,oops\n";                                   // line 5002
  for (int i = 0; i < 100; ++i) late += "1,2,3\n";
  for (unsigned threads : kThreads)
    for (std::size_t chunk : {std::size_t{64}, std::size_t{4096}, std::size_t{1} << 20}) {
      ColumnData d;
      std::string err;
      EXPECT_FALSE(parse_columns(late, "r.csv", {}, d, &err, {threads, chunk}));
      EXPECT_EQ(err, "r.csv:5002:3 (gyro_y): not a number: 'oops'") << threads << " " << chunk;
      std::string two = late;
      two.replace(two.find("\n4000,0.25,") + 1, 4, "4x00");  // line 4002, before it
      EXPECT_FALSE(parse_columns(two, "r.csv", {}, d, &err, {threads, chunk}));
      EXPECT_EQ(err, "r.csv:4002:1 (t): not a number: '4x00'") << threads << " " << chunk;
    }
  // Empty cells are missing samples, not errors; their first row per column is kept.
  std::string gaps = text;
  gaps.replace(gaps.find("\n3000,0.25,-1.5e-3") + 1, 17, "3000,,-1.5e-3");
  ColumnData d;
  std::string err;
  ASSERT_TRUE(parse_columns(gaps, "r.csv", {}, d, &err, {2, 256})) << err;
  EXPECT_EQ(d.first_empty, (std::vector<std::size_t>{kNoRow, 3000, kNoRow}));
  EXPECT_TRUE(std::isnan(d.columns[1][3000]));
  EXPECT_EQ(d.rows, 5000u);
}

TEST(ColumnReader, ReadsCrlfBlankLinesAndALastLineWithoutItsEnd) {
  ColumnData d;
  std::string err;
  ASSERT_TRUE(parse_columns("t,a\r\n0,1\r\n\r\n \t\r\n1, 2 \r\n2,+3", "c.csv", {}, d, &err, {2, 3})) << err;
  EXPECT_EQ(d.columns[0], (std::vector<double>{0, 1, 2}));
  EXPECT_EQ(d.columns[1], (std::vector<double>{1, 2, 3}));
  EXPECT_FALSE(parse_columns("t,a\r\n0,1\r\n\r\n1,nan\r\n", "c.csv", {}, d, &err, {2, 3}));
  EXPECT_EQ(err, "c.csv:4:2 (a): not a finite number: 'nan'");
}

TEST(ColumnReader, HeaderlessWhitespaceColumns) {
  ColumnData d;
  std::string err;
  ASSERT_TRUE(parse_columns("\n  1 2\n3\t4\n\n5 6", "w.txt", {}, d, &err, {2, 1})) << err;
  EXPECT_FALSE(d.had_header);
  EXPECT_EQ(d.names, (std::vector<std::string>{"col1", "col2"}));
  EXPECT_EQ(d.columns[0], (std::vector<double>{1, 3, 5}));
  EXPECT_EQ(d.columns[1], (std::vector<double>{2, 4, 6}));
  const std::vector<std::string> second = {"col2"};
  EXPECT_FALSE(parse_columns("1 2\n3 4\n5\n", "w.txt", second, d, &err, {2, 1}));
  EXPECT_EQ(err, "w.txt:3: 1 columns where the first row has 2");
  EXPECT_FALSE(parse_columns("1 2\n3 x4\n", "w.txt", second, d, &err, {2, 1}));
  EXPECT_EQ(err, "w.txt:2:2: not a number: 'x4'");
}

TEST(ColumnReader, ReadsAFileAndSaysWhenItCannot) {
  imufuse::test::TempDir dir;
  std::string text = "t,a,b\n";
  for (int i = 0; i < 20000; ++i) text += std::to_string(i * 0.005) + "," + std::to_string(i % 7) + ",1\n";
  imufuse::test::write_file(dir.path("in.csv"), text);
  ColumnData d;
  std::string err;
  const std::vector<std::string> want = {"b", "a"};
  ASSERT_EQ(read_columns(dir.path("in.csv"), want, d, &err, {2, 4096}), ReadStatus::Ok) << err;
  ASSERT_EQ(d.rows, 20000u);
  EXPECT_EQ(d.columns[1][19999], 19999 % 7);
  EXPECT_EQ(d.columns[0][123], 1);
  EXPECT_EQ(read_columns(dir.path("absent.csv"), want, d, &err), ReadStatus::CannotOpen);
  EXPECT_EQ(err.rfind("cannot open " + dir.path("absent.csv") + ": ", 0), 0u) << err;
  imufuse::test::write_file(dir.path("empty.csv"), "");
  EXPECT_EQ(read_columns(dir.path("empty.csv"), want, d, &err), ReadStatus::BadData);
  EXPECT_EQ(err, dir.path("empty.csv") + ": empty file");
}
