// A recording as `imufuse allan` and `fuse` read it: the header CSV reader and
// the headerless whitespace reader behind load_numeric_table, and CsvReader
// row by row. Bad input is an error message; nothing else may happen.
#include <cstddef>
#include <cstdint>
#include <sstream>
#include <string>
#include <vector>

#include "csv.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  {
    std::istringstream in(text);
    imufuse::codec::NumericTable table;
    std::string err;
    (void)imufuse::codec::load_numeric_table(in, "fuzz.csv", {}, table, &err);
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
