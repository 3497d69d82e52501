// imufuse stream: imufused's fused stream on stdout, as the daemon's JSON
// lines, as SPEC §5 CSV, or as the binary frames of imufuse/protocol.h.
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "cli_options.hpp"
#include "commands.hpp"
#include "daemon_client.hpp"
#include "quote.hpp"
#include "stream_output.hpp"

namespace imufuse::tools {
namespace {

constexpr const char* kCmd = "stream";

constexpr const char* kSynopsis =
    "imufuse stream [--format json|csv|binary] [--decimate N] [--raw] [--count N] [--socket PATH]\n\n"
    "Prints the daemon's fused samples as they come, until Ctrl-C, --count samples, or\n"
    "the reader of stdout goes away.\n"
    "  json    the daemon's IMU lines as they are (docs/protocol.md)\n"
    "  csv     the SPEC CSV: t (s, CLOCK_MONOTONIC), gyro_{x,y,z} (rad/s), accel_{x,y,z}\n"
    "          (m/s^2), used; --raw adds each sensor's calibrated gyro{i}_*, accel{i}_*, temp{i}\n"
    "  binary  the frames of imufuse/protocol.h (IMU, and RAW with --raw), for piping\n"
    "Samples the daemon drops because this client reads too slowly are reported on stderr.";

// Gathered output is written at the latest at this size.
constexpr std::size_t kFlushAt = 1 << 16;

class Stdout {
 public:
  std::string& buf() { return buf_; }
  // False when stdout is closed or broken; `broken_pipe` tells the two apart.
  bool flush() {
    const bool ok = write_all(STDOUT_FILENO, buf_);
    if (!ok) error_ = errno;
    buf_.clear();
    return ok;
  }
  bool broken_pipe() const { return error_ == EPIPE; }
  int error() const { return error_; }

 private:
  std::string buf_;
  int error_ = 0;
};

enum class Format { Json, Csv, Binary };

struct Options {
  Format format = Format::Json;
  std::uint32_t decimate = 1;
  bool raw = false;
  std::uint64_t count = 0;  // 0: no limit
};

// What the loop does after an event: go on, or end with a status.
struct Step {
  bool done = false;
  int status = kExitOk;
};

Step flush_or_end(Stdout& out) {
  if (out.flush()) return {};
  // A reader that has gone (`| head`) is the normal way for a stream to end.
  if (out.broken_pipe()) return {true, kExitOk};
  return {true, fail(kCmd, std::string("stdout: ") + std::strerror(out.error()), kExitCantCreate)};
}

Step end_of_stream(DaemonClient& client, Stdout& out, bool closed) {
  if (Step s = flush_or_end(out); s.done) return s;
  if (closed) return {true, fail(kCmd, "imufused (" + client.socket_path() + ") closed the connection", kExitUnavailable)};
  return {true, kExitOk};
}

// The loop every format shares: `take` turns each line or frame into output
// and returns true once the last sample asked for (--count) is in.
template <class Take>
int pump(DaemonClient& client, Stdout& out, Take&& take) {
  std::string_view msg;
  for (;;) {
    // Output is gathered while messages are waiting and written when the
    // socket runs dry, so a fast stream costs few writes and a slow one is
    // not held back.
    const auto ev = client.next(msg, out.buf().empty() ? -1 : 0);
    Step step;
    switch (ev) {
      case DaemonClient::Event::Line:
      case DaemonClient::Event::Frame:
        if (take(ev == DaemonClient::Event::Frame, msg)) return end_of_stream(client, out, false).status;
        if (out.buf().size() >= kFlushAt) step = flush_or_end(out);
        break;
      case DaemonClient::Event::Input:
        break;
      case DaemonClient::Event::Timeout:
        step = flush_or_end(out);
        break;
      case DaemonClient::Event::Stopped:
      case DaemonClient::Event::Closed:
        step = end_of_stream(client, out, ev == DaemonClient::Event::Closed);
        break;
    }
    if (step.done) return step.status;
  }
}

int run_text(DaemonClient& client, const Options& o, Stdout& out) {
  SampleCsv csv(o.raw ? client.version().sensors : 0, client.version().magnetometers);
  if (o.format == Format::Csv) csv.header(out.buf());
  codec::DecodedSample s;
  std::uint64_t n = 0;
  return pump(client, out, [&](bool frame, std::string_view msg) {
    if (frame) throw ClientError("a binary frame in a JSON stream", kExitProtocol);
    if (!client.sample_from_line(msg, s)) return false;
    if (o.format == Format::Json) {
      out.buf() += msg;
      out.buf() += '\n';
    } else {
      csv.row(s, out.buf());
    }
    return o.count && ++n >= o.count;
  });
}

int run_binary(DaemonClient& client, const Options& o, Stdout& out) {
  // With --raw every sample is an IMU frame then its RAW frame: the count
  // ends after the RAW one, so the last sample is whole.
  const std::uint8_t last_of_sample = o.raw ? IMUFUSE_FRAME_RAW : IMUFUSE_FRAME_IMU;
  std::uint64_t n = 0;
  return pump(client, out, [&](bool frame, std::string_view msg) {
    if (!frame) {
      client.consume_notice(msg);
      return false;
    }
    const int rc = imufuse_frame_check(msg.data(), msg.size());
    if (rc != IMUFUSE_FRAME_OK)
      throw ClientError(std::string("bad frame from imufused: ") + imufuse_frame_strerror(rc), kExitProtocol);
    const auto type = static_cast<std::uint8_t>(msg[5]);
    if (type == IMUFUSE_FRAME_IMU || type == IMUFUSE_FRAME_RAW || type == IMUFUSE_FRAME_MAG) {
      out.buf() += msg;
      return o.count && type == last_of_sample && ++n >= o.count;
    }
    if (type == IMUFUSE_FRAME_JSON) {
      const codec::Frame f = codec::decode_frame(msg);
      if (const auto* j = std::get_if<codec::JsonFrame>(&f)) client.consume_notice(j->message);
    }
    return false;  // a frame type from a later minor version: not ours to pass on
  });
}

}  // namespace

int cmd_stream(int argc, char** argv) {
  po::options_description desc("options");
  std::string socket, format;
  long long decimate = 1, count = 0;
  Options o;
  desc.add_options()
      ("format", po::value(&format)->default_value("json"), "json | csv | binary")
      ("decimate", po::value(&decimate)->default_value(1), "send every Nth sample (1 to 100000)")
      ("raw", po::bool_switch(&o.raw), "add each sensor's calibrated sample")
      ("count", po::value(&count)->default_value(0), "stop after N samples (0: until interrupted)");
  add_socket_option(desc, socket);
  po::variables_map vm;
  if (auto status = parse_options(argc, argv, kSynopsis, desc, vm)) return *status;

  if (format == "json") o.format = Format::Json;
  else if (format == "csv") o.format = Format::Csv;
  else if (format == "binary") o.format = Format::Binary;
  else return fail(kCmd, "--format: " + codec::quote(format) + " is not json, csv or binary", kExitUsage);
  if (decimate < 1 || decimate > codec::kMaxDecimate)
    return fail(kCmd, "--decimate must be an integer from 1 to " + std::to_string(codec::kMaxDecimate), kExitUsage);
  if (count < 0) return fail(kCmd, "--count must be 0 or more", kExitUsage);
  o.decimate = static_cast<std::uint32_t>(decimate);
  o.count = static_cast<std::uint64_t>(count);
  if (o.format == Format::Binary && isatty(STDOUT_FILENO))
    return fail(kCmd, "not writing binary frames to a terminal: pipe or redirect stdout", kExitUsage);

  catch_stop_signals();
  Stdout out;
  try {
    DaemonClient client(kCmd, socket);
    client.watch({o.format == Format::Binary ? codec::StreamFormat::Binary : codec::StreamFormat::Json,
                  o.decimate, o.raw});
    return o.format == Format::Binary ? run_binary(client, o, out) : run_text(client, o, out);
  } catch (const ClientError& e) {
    out.flush();  // what was received before the failure still goes out
    return fail(kCmd, e.what(), e.status());
  }
}

}  // namespace imufuse::tools
