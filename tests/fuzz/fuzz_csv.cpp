// A recording as `imufuse allan` and `fuse` read it: the header CSV reader and
// the headerless whitespace reader behind load_numeric_table, CsvReader row by
// row, and allan's parallel column reader, which must say exactly what
// load_numeric_table says (the same columns bit for bit, or the same error)
// however the text is cut into chunks. Bad input is an error message;
// nothing else may happen.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <sstream>
#include <string>
#include <vector>

#include "column_reader.hpp"
#include "csv.hpp"

namespace {

// Traps unless parse_columns agrees with load_numeric_table on `text`.
void check_column_reader(const std::string& text, bool ok, const std::string& err,
                         const imufuse::codec::NumericTable& table) {
  // Past the line limit the two cut a long line at different lengths.
  if (text.size() > imufuse::codec::kMaxLineBytes) return;
  const std::size_t chunk = text.empty() ? 1 : 1 + static_cast<unsigned char>(text[0]) % 17;
  imufuse::codec::ColumnData data;
  std::string got_err;
  const bool got = imufuse::codec::parse_columns(text, "fuzz.csv", {}, data, &got_err, {2, chunk});
  if (got != ok) __builtin_trap();
  if (!ok) {
    if (got_err != err) __builtin_trap();
    return;
  }
  if (data.columns.size() != table.columns.size()) __builtin_trap();
  for (std::size_t c = 0; c < table.columns.size(); ++c) {
    const auto& a = data.columns[c];
    const auto& b = table.columns[c];
    if (a.size() != b.size() || (!a.empty() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) != 0))
      __builtin_trap();
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  {
    std::istringstream in(text);
    imufuse::codec::NumericTable table;
    std::string err;
    const bool ok = imufuse::codec::load_numeric_table(in, "fuzz.csv", {}, table, &err);
    check_column_reader(text, ok, err, table);
  }
  {
    std::istringstream in(text);
    std::string err;
    auto reader = imufuse::codec::CsvReader::open(in, "fuzz.csv", &err);
    if (reader) {
      std::vector<double> row;
      while (reader->next(row) == imufuse::codec::CsvReader::Status::Row) {
      }
    }
  }
  return 0;
}
