#include "csv.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>
#include <unordered_map>

#include "quote.hpp"

namespace imufuse::codec {
namespace {

const std::string kTooWide = "more than " + std::to_string(kMaxColumns) + " columns (the most a row may have)";

bool is_blank(char c) { return c == ' ' || c == '\t' || c == '\r'; }

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

// One line, without its '\n', read at most kMaxLineBytes + 1 bytes far: a
// longer line is cut there and the rest of it is left unread.
enum class Line { Read, End, TooLong };
Line read_line(std::istream& in, std::string& line) {
  line.clear();
  char chunk[1 << 16];
  while (true) {
    in.getline(chunk, sizeof chunk);
    const auto n = static_cast<std::size_t>(in.gcount());  // with the '\n', if one was taken
    if (in.bad()) return Line::End;
    if (!in.fail()) {  // the line's end: a '\n', or the end of the input
      line.append(chunk, in.eof() ? n : n - 1);
      return line.size() > kMaxLineBytes ? Line::TooLong : Line::Read;
    }
    if (in.eof()) return Line::End;  // nothing left at all
    // The chunk filled up and the line goes on.
    in.clear();
    line.append(chunk, n);
    if (line.size() > kMaxLineBytes) return Line::TooLong;
  }
}

}  // namespace

// One cell. Empty -> NaN; anything but a finite number -> error.
bool csv_parse_cell(std::string_view cell, double& v, std::string& why) {
  cell = trim(cell);
  if (cell.empty()) {
    v = std::numeric_limits<double>::quiet_NaN();
    return true;
  }
  if (cell.front() == '+') cell.remove_prefix(1);
  auto [p, ec] = std::from_chars(cell.data(), cell.data() + cell.size(), v);
  if (ec != std::errc() || p != cell.data() + cell.size()) {
    why = "not a number: " + quote(cell);
    return false;
  }
  if (!std::isfinite(v)) {
    why = "not a finite number: " + quote(cell);
    return false;
  }
  return true;
}

// (Built by appending, as location() is.)
std::string csv_cell_count_message(std::size_t cells, std::size_t columns) {
  std::string s;
  if (cells > columns) {
    s = "more cells than the header's ";
    s += std::to_string(columns);
    s += " columns";
  } else {
    s = std::to_string(cells);
    s += " cells where the header has ";
    s += std::to_string(columns);
  }
  return s;
}

std::string whitespace_cell_count_message(std::size_t cells, std::size_t columns) {
  std::string s = std::to_string(cells);
  s += " columns where the first row has ";
  s += std::to_string(columns);
  return s;
}

std::string too_wide_message() { return kTooWide; }

// Why a line was too long: too many columns in what was read, or too long a cell.
std::string line_too_long_message(std::string_view line, bool whitespace) {
  std::size_t cells = 0;
  if (whitespace) {
    for (std::size_t i = 0; i < line.size(); ++i)
      cells += !is_blank(line[i]) && (i == 0 || is_blank(line[i - 1]));
  } else {
    cells = 1 + static_cast<std::size_t>(std::count(line.begin(), line.end(), ','));
  }
  if (cells > kMaxColumns) return kTooWide;
  return "line longer than " + std::to_string(kMaxLineBytes) + " bytes (at most " +
         std::to_string(kMaxColumns) + " columns of up to " + std::to_string(kMaxLineBytes / kMaxColumns) +
         " bytes each)";
}

namespace {

// The rules for a header's names: at most kMaxColumns, none empty, none
// twice. False with `err` naming the first offending column.
bool check_header(std::span<const std::string> names, CsvError& err) {
  if (names.size() > kMaxColumns) {
    err = {0, kTooWide};
    return false;
  }
  // A hash map, not a pairwise search: linear in the width.
  std::unordered_map<std::string_view, std::size_t> seen;
  seen.reserve(names.size());
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (names[i].empty()) {
      err = {i + 1, "empty column name in the header"};
      return false;
    }
    if (auto [it, fresh] = seen.emplace(names[i], i); !fresh) {
      err = {i + 1, "duplicate column " + quote(names[i]) + " (also column " + std::to_string(it->second + 1) + ")"};
      return false;
    }
  }
  return true;
}

// "path:line[:column]: ". Built by appending: GCC 12 at -O3 raises a false
// -Wrestrict on `"literal" + std::string&&` (GCC bug 105329).
std::string location(const std::string& path, std::size_t line, std::size_t col) {
  std::string s = path;
  s += ':';
  s += std::to_string(line);
  if (col) {
    s += ':';
    s += std::to_string(col);
  }
  s += ": ";
  return s;
}

bool looks_numeric_row(std::string_view line) {
  line = trim(line);
  if (line.empty()) return false;
  char c = line.front();
  return (c >= '0' && c <= '9') || c == '-' || c == '+' || c == '.';
}

}  // namespace

std::string csv_missing_column(const std::string& path, std::string_view name,
                               std::span<const std::string> names) {
  std::string s = path + ": no column " + quote(name) + " (columns: ";
  for (std::size_t i = 0; i < names.size() && i < 12; ++i) {
    if (i) s += ',';
    s += escaped(names[i]);
  }
  s += names.size() > 12 ? ",...)" : ")";
  return s;
}

std::vector<std::string> csv_parse_header(std::string_view line) {
  std::vector<std::string> names;
  line = trim(line);
  std::size_t start = 0;
  while (true) {
    std::size_t comma = line.find(',', start);
    names.emplace_back(trim(line.substr(start, comma - start)));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return names;
}

namespace {

// A header line's names, checked. The width is counted first: a line that
// is refused anyway is not split into a million strings.
bool read_header(std::string_view line, std::vector<std::string>& names, CsvError& err) {
  if (std::count(line.begin(), line.end(), ',') >= static_cast<std::ptrdiff_t>(kMaxColumns)) {
    err = {0, kTooWide};
    return false;
  }
  names = csv_parse_header(line);
  return check_header(names, err);
}

}  // namespace

bool csv_parse_row(std::string_view line, std::span<double> out, CsvError& err) {
  line = trim(line);
  std::size_t start = 0;
  std::size_t col = 0;
  while (true) {
    std::size_t comma = line.find(',', start);
    if (col >= out.size()) {
      err = {0, csv_cell_count_message(out.size() + 1, out.size())};
      return false;
    }
    std::string why;
    if (!csv_parse_cell(line.substr(start, comma - start), out[col], why)) {
      err = {col + 1, why};
      return false;
    }
    ++col;
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  if (col != out.size()) {
    err = {0, csv_cell_count_message(col, out.size())};
    return false;
  }
  return true;
}

bool whitespace_parse_row(std::string_view line, std::vector<double>& out, CsvError& err) {
  out.clear();
  std::size_t i = 0;
  while (true) {
    while (i < line.size() && is_blank(line[i])) ++i;
    if (i >= line.size()) break;
    if (out.size() == kMaxColumns) {
      err = {0, kTooWide};
      return false;
    }
    std::size_t j = i;
    while (j < line.size() && !is_blank(line[j])) ++j;
    double v = 0;
    std::string why;
    if (!csv_parse_cell(line.substr(i, j - i), v, why)) {
      err = {out.size() + 1, why};
      return false;
    }
    out.push_back(v);
    i = j;
  }
  return true;
}

void csv_format_row(std::span<const double> values, std::string& out) {
  char buf[32];
  for (std::size_t i = 0; i < values.size(); ++i) {
    if (i) out.push_back(',');
    double v = values[i];
    if (std::isnan(v)) continue;
    auto [p, ec] = std::to_chars(buf, buf + sizeof buf, v);
    out.append(buf, p);
  }
  out.push_back('\n');
}

void csv_format_header(std::span<const std::string> names, std::string& out) {
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (i) out.push_back(',');
    out += names[i];
  }
  out.push_back('\n');
}

std::optional<CsvReader> CsvReader::open(std::istream& in, std::string path, std::string* err) {
  CsvReader r(in, std::move(path));
  auto where = [&](std::size_t col) { return location(r.path_, r.line_, col); };
  for (Line got; (got = read_line(in, r.buf_)) != Line::End;) {
    ++r.line_;
    if (got == Line::TooLong) {
      *err = where(0) + line_too_long_message(r.buf_, false);
      return std::nullopt;
    }
    if (trim(r.buf_).empty()) continue;
    if (looks_numeric_row(r.buf_)) {
      *err = where(0) + "expected a header row, found numbers";
      return std::nullopt;
    }
    if (CsvError e; !read_header(r.buf_, r.header_, e)) {
      *err = where(e.column) + e.message;
      return std::nullopt;
    }
    return r;
  }
  *err = r.path_ + (in.bad() ? ": read error" : ": empty file (no header row)");
  return std::nullopt;
}

int CsvReader::column(std::string_view name) const {
  auto it = std::find(header_.begin(), header_.end(), name);
  return it == header_.end() ? -1 : static_cast<int>(it - header_.begin());
}

CsvReader::Status CsvReader::next(std::vector<double>& row) {
  for (Line got; (got = read_line(*in_, buf_)) != Line::End;) {
    ++line_;
    if (got == Line::TooLong) {
      error_ = path_ + ":" + std::to_string(line_) + ": " + line_too_long_message(buf_, false);
      return Status::Error;
    }
    if (trim(buf_).empty()) continue;
    row.resize(header_.size());
    CsvError e;
    if (!csv_parse_row(buf_, row, e)) {
      error_ = path_ + ":" + std::to_string(line_) + ":";
      if (e.column) error_ += std::to_string(e.column) + " (" + escaped(header_[e.column - 1]) + "):";
      error_ += " " + e.message;
      return Status::Error;
    }
    return Status::Row;
  }
  if (in_->bad()) {
    error_ = path_ + ": read error";
    return Status::Error;
  }
  return Status::End;
}

namespace {

// load_numeric_table and load_numeric_header: `header_only` stops after the
// first non-blank line.
bool load_table(std::istream& in, const std::string& path, std::span<const std::string> wanted,
                bool header_only, NumericTable& table, std::string* err) {
  table = NumericTable{};
  std::string line;
  std::size_t lineno = 0;
  // The first non-blank line decides the format.
  Line got = Line::End;
  while ((got = read_line(in, line)) != Line::End) {
    ++lineno;
    if (got == Line::TooLong || !trim(line).empty()) break;
  }
  if (got == Line::End) {
    *err = path + (in.bad() ? ": read error" : ": empty file");
    return false;
  }
  std::vector<double> cells;
  CsvError e;
  if (!numeric_first_line(line, got == Line::TooLong, table, cells, e)) {
    *err = numeric_error(path, lineno, e);
    return false;
  }
  if (header_only) return true;
  const std::vector<std::string> names = std::move(table.names);
  table.names.clear();
  // Map wanted names to source columns, through an index: linear in the width.
  std::vector<std::size_t> pick;
  if (wanted.empty()) {
    for (std::size_t i = 0; i < names.size(); ++i) pick.push_back(i);
  } else {
    std::unordered_map<std::string_view, std::size_t> index;
    index.reserve(names.size());
    for (std::size_t i = 0; i < names.size(); ++i) index.emplace(names[i], i);
    for (const auto& w : wanted) {
      const auto it = index.find(w);
      if (it == index.end()) {
        *err = csv_missing_column(path, w, names);
        return false;
      }
      pick.push_back(it->second);
    }
  }
  for (auto i : pick) table.names.push_back(names[i]);
  table.columns.assign(pick.size(), {});
  auto take = [&](const std::vector<double>& row) {
    for (std::size_t k = 0; k < pick.size(); ++k) table.columns[k].push_back(row[pick[k]]);
  };
  if (!table.had_header) take(cells);
  cells.resize(names.size());
  while ((got = read_line(in, line)) != Line::End) {
    ++lineno;
    if (got == Line::TooLong) {
      *err = numeric_error(path, lineno, {0, line_too_long_message(line, !table.had_header)});
      return false;
    }
    if (trim(line).empty()) continue;
    bool ok = table.had_header ? csv_parse_row(line, cells, e) : whitespace_parse_row(line, cells, e);
    if (ok && cells.size() != names.size()) {
      e = {0, whitespace_cell_count_message(cells.size(), names.size())};
      ok = false;
    }
    if (!ok) {
      *err = numeric_error(path, lineno, e, table.had_header ? std::span<const std::string>(names)
                                                             : std::span<const std::string>());
      return false;
    }
    take(cells);
  }
  if (in.bad()) {
    *err = path + ": read error";
    return false;
  }
  return true;
}

}  // namespace

bool numeric_first_line(std::string_view line, bool too_long, NumericTable& table,
                        std::vector<double>& first_row, CsvError& err) {
  table = NumericTable{};
  first_row.clear();
  const bool whitespace = looks_numeric_row(line) && line.find(',') == std::string_view::npos;
  if (too_long) {
    err = {0, line_too_long_message(line, whitespace)};
    return false;
  }
  if (whitespace) {
    if (!whitespace_parse_row(line, first_row, err)) return false;
    for (std::size_t i = 0; i < first_row.size(); ++i) table.names.push_back("col" + std::to_string(i + 1));
    return true;
  }
  if (looks_numeric_row(line)) {
    err = {0, "a comma-separated file needs a header row"};
    return false;
  }
  if (!read_header(line, table.names, err)) return false;
  table.had_header = true;
  return true;
}

std::string numeric_error(const std::string& path, std::size_t line, const CsvError& e,
                          std::span<const std::string> names) {
  std::string s = location(path, line, e.column);
  if (e.column && e.column <= names.size()) {
    s.resize(s.size() - 2);  // before the ": "
    s += " (";
    s += escaped(names[e.column - 1]);
    s += "): ";
  }
  s += e.message;
  return s;
}

bool load_numeric_table(std::istream& in, const std::string& path,
                        std::span<const std::string> wanted, NumericTable& table,
                        std::string* err) {
  return load_table(in, path, wanted, false, table, err);
}

bool load_numeric_header(std::istream& in, const std::string& path, NumericTable& table,
                         std::string* err) {
  return load_table(in, path, {}, true, table, err);
}

}  // namespace imufuse::codec
