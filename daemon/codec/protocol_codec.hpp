// Socket protocol v1 (docs/protocol.md) as pure functions over bytes: the
// server's session code and the clients both go through here, so the two sides
// cannot drift apart. Nothing in this file touches a socket.
#pragma once

#include <imufuse/fusion/types.hpp>
#include <imufuse/protocol.h>

#include <cstddef>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

namespace imufuse::codec {

inline constexpr std::size_t kMaxCommandLine = IMUFUSE_MAX_LINE;
// Server messages (a STATUS with many counters) may be longer than a command;
// this bounds what a client buffers while waiting for a newline.
inline constexpr std::size_t kMaxServerLine = 65536;
inline constexpr std::uint32_t kMaxDecimate = 100000;

// Splits the client -> server byte stream into lines. Incremental: bytes may
// arrive in any chunking. A line longer than kMaxCommandLine (without its "\n"
// or "\r\n") is reported once as Overflow; the splitter is then dead (the
// session disconnects), so it never buffers more than one overlong line.
class LineSplitter {
 public:
  enum class Status { Line, Incomplete, Overflow };

  void feed(std::string_view bytes);
  // The next complete line, without its terminator. Empty lines are skipped.
  // `line` stays valid until the next feed() or next().
  Status next(std::string_view& line);
  bool failed() const { return failed_; }

 private:
  std::string buf_;
  std::size_t head_ = 0;  // first byte not yet returned
  std::size_t scan_ = 0;  // bytes after head_ known to hold no '\n'
  bool failed_ = false;
  bool reported_ = false;
};

// ---- commands (client -> server) ----

enum class StreamFormat : std::uint8_t { Json, Binary };

struct WatchCommand {
  StreamFormat format = StreamFormat::Json;
  std::uint32_t decimate = 1;  // send every Nth published sample
  bool raw = false;            // add each sensor's calibrated sample
};
struct UnwatchCommand {};
struct StatusCommand {};
struct GetCommand {};
struct VersionCommand {};
// Absent fields are left as they are.
struct SetCommand {
  std::optional<double> gyro_bandwidth_hz;
  std::optional<double> accel_bandwidth_hz;
  std::optional<std::uint32_t> decimate;
};

enum class CommandErrorKind { Malformed, NotObject, MissingCmd, UnknownCmd, BadField, UnknownField };
struct CommandError {
  CommandErrorKind kind = CommandErrorKind::Malformed;
  std::string message;  // one line, for an ERROR reply
};

using Command = std::variant<CommandError, WatchCommand, UnwatchCommand, StatusCommand,
                             GetCommand, SetCommand, VersionCommand>;

// Parses one line (no terminator). Never throws: every failure is a CommandError.
Command parse_command(std::string_view line);

// ---- server -> client JSON messages; each appends one line ending in '\n' ----

struct VersionInfo {
  std::string release;  // the daemon's package version
  double rate_hz = 0;   // nominal published rate: sample rate / daemon-wide decimate
  int sensors = 0;      // sensors configured
  std::uint32_t magnetometers = 0;  // bit i: sensor i's field is read (protocol 1.4)
};

// The settings `set` changes and the SET reply reports.
struct FilterSettings {
  double gyro_bandwidth_hz = 0;
  double accel_bandwidth_hz = 0;
  std::uint32_t decimate = 1;
};

struct SensorStatus {
  int index = 0;
  std::string model;  // "mpu9150", ...
  bool in_use = false;
  std::map<std::string, std::uint64_t> counters;  // driver counters by name
  // The health model's view (protocol 1.3; health_known is false in a report
  // from an older daemon): "ok", "suspect", "excluded" or "recovering", why,
  // and its counters by name.
  bool health_known = true;
  std::string health = "ok";
  std::string reason = "none";
  std::map<std::string, std::uint64_t> health_counters;
};

// p50/p99/max of a duration over a stretch of time, how many went in, and
// how long that stretch was.
struct Percentiles {
  std::uint64_t count = 0;
  std::int64_t p50_ns = 0, p99_ns = 0, max_ns = 0;
  double seconds = 0;
};

struct StatusReport {
  double rate_hz = 0;  // measured fused sample rate, before the daemon-wide decimation
  std::uint64_t samples = 0;
  std::uint64_t overruns = 0;
  std::int64_t jitter_p50_ns = 0;
  std::int64_t jitter_p99_ns = 0;
  std::int64_t jitter_max_ns = 0;
  // From a sample's t_ns to the moment the I/O thread has handed it to every
  // client's socket: the daemon's own share of the sample -> client latency.
  std::int64_t latency_p50_ns = 0;
  std::int64_t latency_p99_ns = 0;
  std::int64_t latency_max_ns = 0;
  // False only in a report parsed from a protocol-1.0 daemon, which does not
  // measure the latency: its zeros would be read as "no latency at all".
  bool latency_known = true;
  // The jitter and the latency again, over the last 8-10 s only (protocol
  // 1.2): lifetime figures keep an old bad minute for ever. recent_known is
  // false in a report from an older daemon.
  bool recent_known = true;
  Percentiles recent_jitter, recent_latency;
  std::uint32_t clients = 0;
  std::uint64_t dropped = 0;  // samples dropped for slow clients, all clients
  // The serial link's counters by name (protocol 1.4, backend serial only).
  std::map<std::string, std::uint64_t> link;
  // The DDS publisher's counters by name (protocol 1.5, when [dds] is enabled).
  std::map<std::string, std::uint64_t> dds;
  double uptime_s = 0;
  FilterSettings settings;
  std::string backend;  // "gpio", "i2cdev", "sim", "sim-wire"
  std::vector<SensorStatus> sensors;
};

void encode_version(const VersionInfo& v, std::string& out);
// `raw` (may be null) adds the per-sensor calibrated samples. Channels without
// a value and a missing temperature are written as null.
void encode_sample_json(const fusion::FusedSample& s, const fusion::ArraySample* raw,
                        std::string& out);
void encode_error(std::string_view message, std::string& out);
void encode_dropped(std::uint64_t count, std::string& out);
void encode_watch_ack(const WatchCommand& w, std::string& out);
void encode_unwatch_ack(std::string& out);
void encode_set_ack(const FilterSettings& now_in_effect, std::string& out);
void encode_status(const StatusReport& r, std::string& out);

// ---- binary frames (protocol.h); each appends one whole frame ----

void encode_frame_imu(const fusion::FusedSample& s, std::string& out);
// `seq` is that of the fused sample the raw samples went into.
void encode_frame_raw(std::uint64_t seq, const fusion::ArraySample& raw, std::string& out);
// The sensors of `raw` with a magnetometer measurement (mag_valid), as a
// type 4 frame; nothing appended, and false, when none has one.
bool encode_frame_mag(std::uint64_t seq, const fusion::ArraySample& raw, std::string& out);
// Carries a JSON message (a trailing '\n' is dropped). False, and nothing
// appended, when it does not fit a frame.
bool encode_frame_json(std::string_view message, std::string& out);

// ---- decoding, for clients and tests ----

struct ImuFrame {
  fusion::FusedSample sample;  // valid = channels that are not NaN; no used_per_channel
};
struct RawFrame {
  std::uint64_t seq = 0;
  fusion::ArraySample sample;
};
// Type 4: only the mag and mag_valid of each sensor in `sample` are set.
struct MagFrame {
  std::uint64_t seq = 0;
  fusion::ArraySample sample;
};
struct JsonFrame {
  std::string message;  // without a newline
};
// A type from a later minor version: skip it.
struct UnknownFrame {
  std::uint8_t type = 0;
};
struct FrameError {
  int code = 0;  // IMUFUSE_ERR_*
  std::string message;
};
using Frame = std::variant<FrameError, ImuFrame, RawFrame, MagFrame, JsonFrame, UnknownFrame>;

// Decodes the frame at the start of `bytes` (validated by imufuse_frame_check).
Frame decode_frame(std::string_view bytes);

struct DecodedSample {
  fusion::FusedSample fused;
  std::optional<fusion::ArraySample> raw;
};
// Parses an IMU message. False, with a one-line `err`, for anything else.
bool parse_sample_json(std::string_view line, DecodedSample& out, std::string& err);
// The "class" of a server message, or empty when the line is not one.
std::string message_class(std::string_view line);

// Splits the server -> client stream, in which frames (first byte 'I') and
// JSON lines (first byte '{') may follow each other, e.g. the VERSION line
// before a binary stream. A frame is returned whole (CRC not yet checked:
// decode_frame does that); a line without its terminator. A bad magic or
// length, or an overlong line, loses sync for good: Error, and the splitter
// is dead.
class FrameSplitter {
 public:
  enum class Status { Frame, Line, Incomplete, Error };

  void feed(std::string_view bytes);
  // `msg` stays valid until the next feed() or next().
  Status next(std::string_view& msg);
  const std::string& error() const { return error_; }

 private:
  Status fail(std::string why);
  std::string buf_;
  std::size_t head_ = 0;
  std::string error_;
};

}  // namespace imufuse::codec
