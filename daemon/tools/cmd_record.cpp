// imufuse record: a stretch of the daemon's stream as a SPEC §5 CSV file that
// `imufuse allan` and (with --raw) `imufuse fuse` read back.
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>

#include "atomic_output.hpp"
#include "cli_options.hpp"
#include "commands.hpp"
#include "daemon_client.hpp"
#include "stream_output.hpp"

namespace imufuse::tools {
namespace {

constexpr const char* kCmd = "record";

constexpr const char* kSynopsis =
    "imufuse record --seconds S -o FILE.csv [--raw] [--socket PATH]\n\n"
    "Records S seconds of the fused stream (by the samples' own time stamps) into a\n"
    "CSV file: t (s, CLOCK_MONOTONIC), gyro_{x,y,z} (rad/s), accel_{x,y,z} (m/s^2),\n"
    "used; --raw adds each sensor's calibrated gyro{i}_*, accel{i}_*, temp{i}, which\n"
    "`imufuse fuse` reads as a raw recording. Ctrl-C or SIGTERM ends the recording\n"
    "early, and so does the daemon going away; either way the file is complete\n"
    "(whole rows only) and fsynced. It is written under a temporary name and takes\n"
    "its own name only then, so FILE.csv is never a partial file; if writing fails\n"
    "there is no FILE.csv at all.";

// Rows go out at least this often, so memory stays small and a kill -9
// leaves most of them in the temporary file.
constexpr auto kWriteEvery = std::chrono::seconds(1);
constexpr std::size_t kWriteAt = 1 << 16;
// No sample for this long and the daemon is taken to have stalled.
constexpr int kSampleTimeoutMs = 5000;

// The output file: rows gathered in a buffer and written out in batches to
// the temporary file, which finish() renames onto the target. After a
// failed write nothing more is written, and nothing is committed.
class CsvFile {
 public:
  explicit CsvFile(std::string path) : path_(std::move(path)) {}
  bool open() { return out_.open(path_); }
  std::string& buf() { return buf_; }
  // Writes the rows gathered so far.
  bool flush() {
    if (!failed_ && !buf_.empty()) failed_ = !out_.write(buf_);
    buf_.clear();
    return !failed_;
  }
  bool finish() { return flush() && out_.commit(); }
  bool failed() const { return failed_; }
  const std::string& error() const { return out_.error(); }

 private:
  std::string path_;
  AtomicOutput out_;
  std::string buf_;
  bool failed_ = false;
};

struct Outcome {
  std::uint64_t rows = 0;
  double seconds = 0;     // time covered by the rows
  std::string why_ended;  // empty: done or stopped; else the failure
  int status = kExitOk;
};

class Progress {
 public:
  explicit Progress(double total) : on_(isatty(STDERR_FILENO)), total_(total) {}
  void update(double seconds) {
    if (!on_ || seconds < next_) return;
    std::fprintf(stderr, "\rimufuse record: %.0f s of %g s", seconds, total_);
    next_ = std::floor(seconds) + 1;
  }
  void end() {
    if (on_ && next_ > 1) std::fprintf(stderr, "\n");
  }

 private:
  bool on_;
  double total_;
  double next_ = 1;
};

Outcome record(DaemonClient& client, bool raw, double seconds, CsvFile& file) {
  SampleCsv csv(raw ? client.version().sensors : 0, client.version().magnetometers);
  csv.header(file.buf());
  Outcome o;
  // The header goes out at once: a full disk shows before the first sample.
  if (!file.flush()) return o;
  const auto span_ns = static_cast<std::int64_t>(std::llround(seconds * 1e9));
  std::int64_t t0 = 0;
  auto last_write = std::chrono::steady_clock::now();
  Progress progress(seconds);
  codec::DecodedSample s;
  std::string_view line;
  try {
    for (bool going = true; going;) {
      switch (client.next_sample(s, line, kSampleTimeoutMs)) {
        case DaemonClient::SampleEvent::Sample: {
          if (o.rows == 0) t0 = s.fused.t_ns;
          const std::int64_t dt = s.fused.t_ns - t0;
          if (dt >= span_ns) {
            going = false;
            break;
          }
          csv.row(s, file.buf());
          ++o.rows;
          o.seconds = static_cast<double>(dt) * 1e-9;
          progress.update(o.seconds);
          const auto now = std::chrono::steady_clock::now();
          if (file.buf().size() >= kWriteAt || now - last_write >= kWriteEvery) {
            if (!file.flush()) going = false;
            last_write = now;
          }
          break;
        }
        case DaemonClient::SampleEvent::Message:
        case DaemonClient::SampleEvent::Input:
          break;
        case DaemonClient::SampleEvent::Stopped:
          going = false;
          break;
        case DaemonClient::SampleEvent::Timeout:
          o.why_ended = "no sample from imufused for " + std::to_string(kSampleTimeoutMs / 1000) + " s";
          o.status = kExitUnavailable;
          going = false;
          break;
        case DaemonClient::SampleEvent::Closed:
          o.why_ended = "imufused closed the connection";
          o.status = kExitUnavailable;
          going = false;
          break;
      }
    }
  } catch (const ClientError& e) {
    o.why_ended = e.what();
    o.status = e.status();
  }
  progress.end();
  return o;
}

}  // namespace

int cmd_record(int argc, char** argv) {
  po::options_description desc("options");
  std::string socket, out_path;
  double seconds = 0;
  bool raw = false;
  desc.add_options()
      ("seconds", po::value(&seconds)->required(), "how long to record, s")
      ("output,o", po::value(&out_path)->required(), "CSV file to write")
      ("raw", po::bool_switch(&raw), "add each sensor's calibrated sample");
  add_socket_option(desc, socket);
  po::variables_map vm;
  if (auto status = parse_options(argc, argv, kSynopsis, desc, vm)) return *status;
  if (!std::isfinite(seconds) || !(seconds > 0)) return fail(kCmd, "--seconds must be positive", kExitUsage);

  catch_stop_signals();
  try {
    // Connect first: with no daemon there is nothing to record, and no file.
    DaemonClient client(kCmd, socket);
    client.watch({codec::StreamFormat::Json, 1, raw});
    CsvFile file(out_path);
    if (!file.open()) return fail(kCmd, file.error(), kExitCantCreate);
    const Outcome o = record(client, raw, seconds, file);
    // A recording cut short by the daemon is still a whole one, of fewer
    // seconds, as after Ctrl-C: it is kept, and the status says why it ended.
    const bool written = !file.failed() && file.finish();
    if (!written) return fail(kCmd, file.error(), kExitCantCreate);
    if (client.dropped() > 0)
      std::fprintf(stderr, "imufuse record: %s has gaps: imufused dropped %llu samples for this client\n",
                   out_path.c_str(), static_cast<unsigned long long>(client.dropped()));
    if (!o.why_ended.empty())
      return fail(kCmd,
                  o.why_ended + "; " + out_path + " holds the " + std::to_string(o.rows) + " samples before it",
                  o.status);
    if (isatty(STDERR_FILENO))
      std::fprintf(stderr, "imufuse record: %llu samples, %.2f s, in %s\n",
                   static_cast<unsigned long long>(o.rows), o.rows ? o.seconds : 0.0, out_path.c_str());
    return kExitOk;
  } catch (const ClientError& e) {
    return fail(kCmd, e.what(), e.status());
  }
}

}  // namespace imufuse::tools
