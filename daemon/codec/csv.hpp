// The SPEC §5 CSV format as pure functions over text, plus a line reader that
// adds file:line context to their errors. Empty cell = missing measurement,
// carried as NaN inside the program (a literal NaN in the input is an error).
//
// Every reader here costs time and memory linear in its input, and refuses a
// row wider than kMaxColumns or a line longer than kMaxLineBytes as soon as
// it has read that far, so that one hostile line cannot stall a tool. Input
// bytes repeated in an error go through codec::quote().
#pragma once

#include <cstddef>
#include <istream>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace imufuse::codec {

// At most this many columns in a row. A real recording has well under 100
// (8 sensors x 7 columns, t and the truth); this is far above any of them.
inline constexpr std::size_t kMaxColumns = 4096;
// At most this many bytes in a line: 256 per column at the widest.
inline constexpr std::size_t kMaxLineBytes = 256 * kMaxColumns;

struct CsvError {
  std::size_t column = 0;  // 1-based; 0 = the whole line
  std::string message;
};

// Splits a header row into column names (surrounding blanks trimmed).
std::vector<std::string> csv_parse_header(std::string_view line);

// "PATH: no column 'NAME' (columns: a,b,...)" with the first few names.
std::string csv_missing_column(const std::string& path, std::string_view name,
                               std::span<const std::string> names);

// Parses one comma-separated data row into `out` (out.size() cells expected).
// Empty cells become NaN. Returns false and fills `err` on a non-numeric cell,
// a NaN or infinity, or a wrong number of cells.
bool csv_parse_row(std::string_view line, std::span<double> out, CsvError& err);

// Parses a row of whitespace-separated numbers (the headerless allan input).
// The number of cells is whatever the row holds, up to kMaxColumns.
bool whitespace_parse_row(std::string_view line, std::vector<double>& out, CsvError& err);

// The rules above one piece at a time, for a reader that applies them its own
// way (column_reader.hpp), so that both say the same thing about a file.
// One cell: blanks around it trimmed, empty -> NaN, a leading '+' allowed;
// false with `why` on anything but a finite number.
bool csv_parse_cell(std::string_view cell, double& v, std::string& why);
// Why a row with `cells` cells does not fit a header of `columns`.
std::string csv_cell_count_message(std::size_t cells, std::size_t columns);
// Why a whitespace row with `cells` cells does not fit a first row of `columns`.
std::string whitespace_cell_count_message(std::size_t cells, std::size_t columns);
// The message for a row of more than kMaxColumns cells.
std::string too_wide_message();
// Why a line longer than kMaxLineBytes is refused; `line` is what was read of it.
std::string line_too_long_message(std::string_view line, bool whitespace);

// Appends one row, shortest round-trip formatting, NaN as an empty cell, '\n' at the end.
void csv_format_row(std::span<const double> values, std::string& out);
void csv_format_header(std::span<const std::string> names, std::string& out);

// Reads a CSV file row by row. Errors read "PATH:LINE:COL: message".
class CsvReader {
 public:
  // Reads the header. On failure returns nullopt and sets *err.
  static std::optional<CsvReader> open(std::istream& in, std::string path, std::string* err);

  const std::vector<std::string>& header() const { return header_; }
  // Index of a column, or -1.
  int column(std::string_view name) const;

  enum class Status { Row, End, Error };
  // Next data row into `row` (header().size() values). Blank lines are skipped.
  Status next(std::vector<double>& row);
  const std::string& error() const { return error_; }
  std::size_t line_number() const { return line_; }

 private:
  CsvReader(std::istream& in, std::string path) : in_(&in), path_(std::move(path)) {}
  std::istream* in_;
  std::string path_;
  std::vector<std::string> header_;
  std::string buf_;
  std::string error_;
  std::size_t line_ = 0;
};

// Loads a whole numeric file for analysis: CSV with a header, or (when the
// first non-blank line is not a header) whitespace-separated columns named
// "col1", "col2", ... Returns false with a one-line error on bad input.
struct NumericTable {
  std::vector<std::string> names;
  std::vector<std::vector<double>> columns;  // columns[c][row]
  bool had_header = false;
};
// `wanted` selects columns by name (empty: every column). Empty cells stay NaN.
bool load_numeric_table(std::istream& in, const std::string& path,
                        std::span<const std::string> wanted, NumericTable& table,
                        std::string* err);
// The same checks on the first non-blank line only: fills `names` and
// `had_header`, no columns. To choose columns before loading them.
bool load_numeric_header(std::istream& in, const std::string& path, NumericTable& table,
                         std::string* err);

// How both of those read the first non-blank line, which decides the format:
// a header, or (numbers and no comma) whitespace-separated columns named
// col1, col2, ..., the line being the first data row, its values in
// `first_row`. Fills `names` and `had_header`, no columns. `too_long`: the
// line was cut at kMaxLineBytes, which is an error either way.
bool numeric_first_line(std::string_view line, bool too_long, NumericTable& table,
                        std::vector<double>& first_row, CsvError& err);
// Their error text: "PATH:LINE:COL (NAME): message" for a data row of a file
// with a header (`names` given), "PATH:LINE:COL: message" otherwise, and no
// ":COL" for column 0.
std::string numeric_error(const std::string& path, std::size_t line, const CsvError& e,
                          std::span<const std::string> names = {});

}  // namespace imufuse::codec
