// Reads chosen columns of a numeric file, the format load_numeric_table
// reads (csv.hpp), at the speed of the disk cache rather than of an istream:
// a day at 200 Hz is 2.8 GB. The file is mapped, cut into chunks at line
// ends, the chunks parsed on several threads and committed in file order,
// and only the chosen columns' cells are converted (std::from_chars); the
// others are only counted.
//
// Same rules, same values and the same messages as load_numeric_table
// (csv.hpp provides both), with one difference: a cell of a column that is
// not chosen is never converted, so a bad one there is not an error. Its row
// must still have the header's number of cells. Empty cells are NaN, and
// each column's first one is reported, so that a caller that needs every
// sample does not have to scan for them.
#pragma once

#include <cstddef>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace imufuse::codec {

// At most this many parsing threads, whatever the machine has.
inline constexpr unsigned kMaxReadThreads = 8;

struct ColumnReadOptions {
  unsigned threads = 0;                     // 0: one per core, up to kMaxReadThreads
  std::size_t chunk_bytes = std::size_t{4} << 20;  // text per chunk (about; cut at a line end)
};

// "No such row", in ColumnData::first_empty.
inline constexpr std::size_t kNoRow = static_cast<std::size_t>(-1);

struct ColumnData {
  std::vector<std::string> names;  // every column of the file: its header, or col1, col2, ...
  bool had_header = false;
  std::vector<std::vector<double>> columns;  // the chosen ones, in the order asked
  // Per chosen column, the 0-based data row of its first empty cell, or kNoRow.
  std::vector<std::size_t> first_empty;
  std::size_t rows = 0;  // data rows (blank lines are not rows)
};

enum class ReadStatus { Ok, CannotOpen, BadData };

// Parses `text`, the whole file, into `data`. `wanted` names the columns
// (empty: all of them). False with a one-line error naming `path`, the line
// and the column, as load_numeric_table would.
bool parse_columns(std::string_view text, const std::string& path, std::span<const std::string> wanted,
                   ColumnData& data, std::string* err, const ColumnReadOptions& options = {});

// The same on the file at `path`: mapped when it is a regular file, else read
// whole. CannotOpen: "cannot open PATH: reason"; BadData: what parse_columns says,
// or a read error.
ReadStatus read_columns(const std::string& path, std::span<const std::string> wanted, ColumnData& data,
                        std::string* err, const ColumnReadOptions& options = {});

}  // namespace imufuse::codec
