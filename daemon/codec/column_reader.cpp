#include "column_reader.hpp"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <condition_variable>
#include <cstdint>
#include <cstring>
#include <exception>
#include <limits>
#include <mutex>
#include <system_error>
#include <thread>
#include <unordered_map>

#include "csv.hpp"

namespace imufuse::codec {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

bool is_blank(char c) { return c == ' ' || c == '\t' || c == '\r'; }

const char* find_byte(const char* p, const char* e, char c) {
  const void* hit = std::memchr(p, c, static_cast<std::size_t>(e - p));
  return hit ? static_cast<const char*>(hit) : e;
}

// How many bytes of [p, e) are `c`, eight at a time: the cells past the last
// chosen column are counted, not split.
std::size_t count_byte(const char* p, const char* e, char c) {
  constexpr std::uint64_t kOnes = 0x0101010101010101u, kLow7 = 0x7f7f7f7f7f7f7f7fu;
  const std::uint64_t pattern = kOnes * static_cast<unsigned char>(c);
  std::size_t n = 0;
  for (; e - p >= 8; p += 8) {
    std::uint64_t w;
    std::memcpy(&w, p, sizeof w);
    w ^= pattern;                                             // a zero byte where c was
    const std::uint64_t nonzero = ((w & kLow7) + kLow7) | w;  // top bit of each byte: byte != 0
    const std::uint64_t zero = ~nonzero & ~kLow7;             // top bit of each byte: byte == 0
    n += static_cast<std::size_t>(((zero >> 7) * kOnes) >> 56);
  }
  for (; p < e; ++p) n += *p == c;
  return n;
}

// What every chunk needs to know about the file.
struct Layout {
  std::size_t columns = 0;        // cells per row
  bool whitespace = false;        // headerless, whitespace-separated
  std::vector<int> slot;          // per file column: its place among the chosen ones, or -1
  std::size_t count_from = 0;     // from this column on, none is chosen: cells are only counted
  std::size_t chosen = 0;         // distinct chosen columns
};

// One chunk's rows, or its first error.
struct Chunk {
  std::vector<std::vector<double>> cols;
  std::vector<std::size_t> first_empty;
  std::size_t rows = 0, lines = 0;
  bool failed = false;
  std::size_t error_line = 0;  // 1-based, within the chunk
  CsvError error;

  void reset(std::size_t chosen) {
    cols.resize(chosen);
    for (auto& c : cols) c.clear();
    first_empty.assign(chosen, kNoRow);
    rows = lines = 0;
    failed = false;
  }
  bool fail(CsvError e) {
    failed = true;
    error_line = lines;
    error = std::move(e);
    return false;
  }
};

// The rules of csv_parse_row and whitespace_parse_row (csv.cpp), applied to
// chosen cells only. A cell that from_chars reads to its very end is taken
// as it is; anything else (blanks, '+', words, NaN) goes to csv_parse_cell,
// which decides and words the error exactly as load_numeric_table would.
class ChunkParser {
 public:
  explicit ChunkParser(const Layout& layout) : l_(layout) {}

  void parse(const char* p, const char* end, Chunk& c) const {
    while (p < end) {
      const char* le = find_byte(p, end, '\n');
      ++c.lines;
      if (static_cast<std::size_t>(le - p) > kMaxLineBytes) {
        c.fail({0, line_too_long_message({p, kMaxLineBytes + 1}, l_.whitespace)});
        return;
      }
      const char* e = le;
      while (e > p && is_blank(e[-1])) --e;
      if (e > p) {  // not a blank line
        if (!(l_.whitespace ? whitespace_row(p, e, c) : csv_row(p, e, c))) return;
        ++c.rows;
      }
      p = le == end ? end : le + 1;
    }
  }

 private:
  void put(Chunk& c, int slot, double v) const {
    const auto s = static_cast<std::size_t>(slot);
    c.cols[s].push_back(v);
    if (std::isnan(v) && c.first_empty[s] == kNoRow) c.first_empty[s] = c.rows;
  }

  // A finite number from the start of [p, e); `ended` is where from_chars stopped.
  static bool fast_number(const char* p, const char* e, double& v, const char*& ended) {
    const auto [q, ec] = std::from_chars(p, e, v);
    ended = q;
    return ec == std::errc() && std::isfinite(v);
  }

  // The cell at p of a CSV row [.., e); `cell_end` is its ',' or e.
  bool csv_cell(const char* p, const char* e, std::size_t col, double& v, const char*& cell_end,
                Chunk& c) const {
    if (p == e || *p == ',') {
      v = kNaN;
      cell_end = p;
      return true;
    }
    if (fast_number(p, e, v, cell_end) && (cell_end == e || *cell_end == ',')) return true;
    cell_end = find_byte(p, e, ',');
    std::string why;
    if (!csv_parse_cell({p, static_cast<std::size_t>(cell_end - p)}, v, why)) return c.fail({col + 1, why});
    return true;
  }

  // [p, e): a line without its trailing blanks, not empty.
  bool csv_row(const char* p, const char* e, Chunk& c) const {
    while (*p == ' ' || *p == '\t') ++p;  // stops before e: e[-1] is not blank
    const std::size_t n = l_.columns;
    for (std::size_t col = 0;; ++col) {
      if (col == n) return c.fail({0, csv_cell_count_message(n + 1, n)});
      const char* cell_end;
      if (const int s = l_.slot[col]; s >= 0) {
        double v;
        if (!csv_cell(p, e, col, v, cell_end, c)) return false;
        put(c, s, v);
      } else if (col >= l_.count_from) {
        const std::size_t cells = col + 1 + count_byte(p, e, ',');
        return cells == n || c.fail({0, csv_cell_count_message(cells, n)});
      } else {
        cell_end = find_byte(p, e, ',');
      }
      if (cell_end == e) return col + 1 == n || c.fail({0, csv_cell_count_message(col + 1, n)});
      p = cell_end + 1;
    }
  }

  // [p, e): a line without its trailing blanks, not empty. Cells past the
  // first row's width are checked too, as whitespace_parse_row does, so a
  // row too wide gets the same message.
  bool whitespace_row(const char* p, const char* e, Chunk& c) const {
    const std::size_t n = l_.columns;
    std::size_t col = 0;
    while (true) {
      while (p < e && is_blank(*p)) ++p;
      if (p == e) break;
      if (col == kMaxColumns) return c.fail({0, too_wide_message()});
      const char* q = p;
      while (q < e && !is_blank(*q)) ++q;
      const int s = col < n ? l_.slot[col] : -1;
      if (s >= 0 || col >= n) {
        double v;
        const char* ended;
        if (!fast_number(p, q, v, ended) || ended != q) {
          std::string why;
          if (!csv_parse_cell({p, static_cast<std::size_t>(q - p)}, v, why)) return c.fail({col + 1, why});
        }
        if (s >= 0) put(c, s, v);
      }
      ++col;
      p = q;
    }
    return col == n || c.fail({0, whitespace_cell_count_message(col, n)});
  }

  const Layout& l_;
};

// Chunks parsed by several threads, committed to `data` one at a time in
// file order: a chunk's line and row numbers are known once all before it
// are in, and the first error in the file is the one reported.
class ParallelParse {
 public:
  // `release`: the text is a private file mapping whose pages may be given
  // back once parsed.
  ParallelParse(const Layout& layout, const std::string& path, std::size_t lines_before, const char* begin,
                const char* end, std::size_t chunk_bytes, bool release, ColumnData& data)
      : layout_(layout), path_(path), data_(data), lines_(lines_before), total_bytes_(end - begin),
        release_(release) {
    bounds_.push_back(begin);
    chunk_bytes = std::max<std::size_t>(chunk_bytes, 1);
    for (const char* p = begin; p < end;) {
      const char* next = end;
      if (static_cast<std::size_t>(end - p) > chunk_bytes) {
        const char* nl = find_byte(p + chunk_bytes - 1, end, '\n');
        next = nl == end ? end : nl + 1;
      }
      bounds_.push_back(next);
      p = next;
    }
  }

  bool run(unsigned threads, std::string* err) {
    const std::size_t chunks = bounds_.size() - 1;
    threads = static_cast<unsigned>(std::clamp<std::size_t>(chunks, 1, std::max(threads, 1u)));
    std::vector<std::thread> pool;
    for (unsigned t = 1; t < threads; ++t) {
      try {
        pool.emplace_back([this] { work(); });
      } catch (const std::system_error&) {
        break;  // no more threads to be had: fewer do the same work
      }
    }
    work();
    for (auto& t : pool) t.join();
    if (exception_) std::rethrow_exception(exception_);
    if (failed_) {
      *err = error_;
      return false;
    }
    return true;
  }

 private:
  void work() {
    const ChunkParser parser(layout_);
    Chunk c;
    try {
      for (;;) {
        const std::size_t i = next_.fetch_add(1);
        if (i + 1 >= bounds_.size()) return;
        // Past a chunk known to fail, only take the turn.
        const bool skip = i > first_bad_.load();
        if (!skip) {
          c.reset(layout_.chosen);
          parser.parse(bounds_[i], bounds_[i + 1], c);
          if (release_) release_pages(bounds_[i], bounds_[i + 1]);
          std::size_t bad = first_bad_.load();
          while (c.failed && i < bad && !first_bad_.compare_exchange_weak(bad, i)) {
          }
        }
        std::unique_lock lock(m_);
        turn_cv_.wait(lock, [&] { return turn_ == i || abort_; });
        if (abort_) return;
        if (!skip) commit(i, c);
        ++turn_;
        turn_cv_.notify_all();
      }
    } catch (...) {
      const std::lock_guard lock(m_);
      if (!exception_) exception_ = std::current_exception();
      abort_ = true;
      turn_cv_.notify_all();
    }
  }

  // The mapping's pages wholly inside [begin, end) are not read again: out
  // of this process's RSS with them (the page cache keeps them), rather than
  // 2.8 GB of a day's file counted until the end.
  static void release_pages(const char* begin, const char* end) {
    const auto page = static_cast<std::uintptr_t>(::sysconf(_SC_PAGESIZE));
    const auto b = (reinterpret_cast<std::uintptr_t>(begin) + page - 1) & ~(page - 1);
    const auto e = reinterpret_cast<std::uintptr_t>(end) & ~(page - 1);
    if (b < e) (void)::madvise(reinterpret_cast<void*>(b), e - b, MADV_DONTNEED);
  }

  // Under m_, in file order.
  void commit(std::size_t i, Chunk& c) {
    if (failed_) return;
    if (c.failed) {
      failed_ = true;
      error_ = numeric_error(path_, lines_ + c.error_line, c.error,
                             layout_.whitespace ? std::span<const std::string>() : std::span(data_.names));
      return;
    }
    const std::size_t need = data_.rows + c.rows;
    if (!data_.columns.empty() && need > data_.columns[0].capacity()) {
      // Room for the whole file at the rows per byte seen so far, and a tenth more.
      const auto done = static_cast<double>(bounds_[i + 1] - bounds_[0]);
      const auto guess =
          static_cast<std::size_t>(static_cast<double>(need) * 1.1 * static_cast<double>(total_bytes_) / done);
      for (auto& col : data_.columns) col.reserve(std::max(need, guess));
    }
    for (std::size_t s = 0; s < c.cols.size(); ++s) {
      data_.columns[s].insert(data_.columns[s].end(), c.cols[s].begin(), c.cols[s].end());
      if (data_.first_empty[s] == kNoRow && c.first_empty[s] != kNoRow)
        data_.first_empty[s] = data_.rows + c.first_empty[s];
    }
    data_.rows = need;
    lines_ += c.lines;
  }

  const Layout& layout_;
  const std::string& path_;
  ColumnData& data_;
  std::vector<const char*> bounds_;  // chunk i is [bounds_[i], bounds_[i+1])
  std::atomic<std::size_t> next_{0};
  std::atomic<std::size_t> first_bad_{std::numeric_limits<std::size_t>::max()};
  std::mutex m_;
  std::condition_variable turn_cv_;
  std::size_t turn_ = 0;   // the next chunk to commit
  std::size_t lines_;      // lines of the file before it
  const std::ptrdiff_t total_bytes_;
  const bool release_;
  bool failed_ = false, abort_ = false;
  std::string error_;
  std::exception_ptr exception_;
};

unsigned thread_count(const ColumnReadOptions& o) {
  unsigned t = o.threads ? o.threads : std::thread::hardware_concurrency();
  return std::clamp(t, 1u, kMaxReadThreads);
}

// Closes a descriptor / unmaps a mapping on every way out.
struct Fd {
  int fd;
  ~Fd() { ::close(fd); }
};
struct Mapping {
  void* p;
  std::size_t n;
  ~Mapping() { ::munmap(p, n); }
};

// parse_columns; `mapped`: the text is read_columns' private file mapping,
// whose pages may be given back as they are parsed.
bool parse_text(std::string_view text, bool mapped, const std::string& path, std::span<const std::string> wanted,
                ColumnData& data, std::string* err, const ColumnReadOptions& options) {
  data = ColumnData{};
  const char* p = text.data();
  const char* const end = p + text.size();
  // The first non-blank line decides the format, as in load_numeric_table.
  std::size_t lineno = 0;
  const char* first = nullptr;
  const char* first_end = nullptr;
  while (p < end) {
    const char* le = find_byte(p, end, '\n');
    ++lineno;
    if (static_cast<std::size_t>(le - p) > kMaxLineBytes || !std::all_of(p, le, is_blank)) {
      first = p, first_end = le;
      break;
    }
    p = le == end ? end : le + 1;
  }
  if (!first) {
    *err = path + ": empty file";
    return false;
  }
  const bool too_long = static_cast<std::size_t>(first_end - first) > kMaxLineBytes;
  const std::string_view line(first, too_long ? kMaxLineBytes + 1 : static_cast<std::size_t>(first_end - first));
  NumericTable head;
  std::vector<double> first_row;
  CsvError e;
  if (!numeric_first_line(line, too_long, head, first_row, e)) {
    *err = numeric_error(path, lineno, e);
    return false;
  }
  data.names = std::move(head.names);
  data.had_header = head.had_header;

  Layout layout;
  layout.columns = data.names.size();
  layout.whitespace = !data.had_header;
  layout.slot.assign(layout.columns, -1);
  // Each output column's place among the distinct chosen ones (a name may be
  // asked for twice), and how many outputs share each.
  std::vector<std::size_t> place;
  if (wanted.empty()) {
    for (std::size_t i = 0; i < layout.columns; ++i) {
      layout.slot[i] = static_cast<int>(i);
      place.push_back(i);
    }
    layout.chosen = layout.columns;
  } else {
    std::unordered_map<std::string_view, std::size_t> index;
    index.reserve(layout.columns);
    for (std::size_t i = 0; i < layout.columns; ++i) index.emplace(data.names[i], i);
    for (const auto& w : wanted) {
      const auto it = index.find(w);
      if (it == index.end()) {
        *err = csv_missing_column(path, w, data.names);
        return false;
      }
      if (int& s = layout.slot[it->second]; s < 0) s = static_cast<int>(layout.chosen++);
      place.push_back(static_cast<std::size_t>(layout.slot[it->second]));
    }
  }
  for (std::size_t i = 0; i < layout.columns; ++i)
    if (layout.slot[i] >= 0) layout.count_from = i + 1;

  data.columns.assign(layout.chosen, {});
  data.first_empty.assign(layout.chosen, kNoRow);
  const char* const data_begin = data.had_header ? (first_end == end ? end : first_end + 1) : first;
  ParallelParse job(layout, path, data.had_header ? lineno : lineno - 1, data_begin, end, options.chunk_bytes,
                    mapped, data);
  if (!job.run(thread_count(options), err)) return false;

  // In the order asked: a column asked for twice is copied, else moved.
  std::vector<std::size_t> uses(layout.chosen, 0);
  for (std::size_t k : place) ++uses[k];
  std::vector<std::vector<double>> columns(place.size());
  std::vector<std::size_t> first_empty(place.size());
  for (std::size_t out = 0; out < place.size(); ++out) {
    const std::size_t k = place[out];
    if (--uses[k]) {
      columns[out] = data.columns[k];
    } else {
      columns[out] = std::move(data.columns[k]);
    }
    first_empty[out] = data.first_empty[k];
  }
  data.columns = std::move(columns);
  data.first_empty = std::move(first_empty);
  return true;
}

}  // namespace

bool parse_columns(std::string_view text, const std::string& path, std::span<const std::string> wanted,
                   ColumnData& data, std::string* err, const ColumnReadOptions& options) {
  return parse_text(text, false, path, wanted, data, err, options);
}

ReadStatus read_columns(const std::string& path, std::span<const std::string> wanted, ColumnData& data,
                        std::string* err, const ColumnReadOptions& options) {
  const Fd file{::open(path.c_str(), O_RDONLY | O_CLOEXEC)};
  if (file.fd < 0) {
    *err = "cannot open ";
    *err += path;
    *err += ": ";
    *err += std::strerror(errno);
    return ReadStatus::CannotOpen;
  }
  struct stat st {};
  if (::fstat(file.fd, &st) == 0 && S_ISREG(st.st_mode) && st.st_size > 0) {
    const auto size = static_cast<std::size_t>(st.st_size);
    if (void* p = ::mmap(nullptr, size, PROT_READ, MAP_PRIVATE, file.fd, 0); p != MAP_FAILED) {
      const Mapping map{p, size};
      ::madvise(p, size, MADV_WILLNEED);
      return parse_text({static_cast<const char*>(p), size}, true, path, wanted, data, err, options)
                 ? ReadStatus::Ok
                 : ReadStatus::BadData;
    }
  }
  // Not mappable (a pipe, an empty file): read it whole.
  std::string text;
  char buf[1 << 16];
  for (;;) {
    const ssize_t got = ::read(file.fd, buf, sizeof buf);
    if (got == 0) break;
    if (got < 0) {
      if (errno == EINTR) continue;
      *err = path;
      *err += ": read error";
      return ReadStatus::BadData;
    }
    text.append(buf, static_cast<std::size_t>(got));
  }
  return parse_columns(text, path, wanted, data, err, options) ? ReadStatus::Ok : ReadStatus::BadData;
}

}  // namespace imufuse::codec
