#include "soak_clients.hpp"

#include <poll.h>
#include <sys/socket.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <exception>
#include <nlohmann/json.hpp>
#include <random>
#include <string_view>
#include <thread>
#include <variant>

#include "daemon_process.hpp"
#include "protocol_codec.hpp"
#include "report_util.hpp"

namespace imufuse::soak {

namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;
using imufuse::report::fmt;
using json = nlohmann::json;

constexpr auto kReplyTimeout = 10s;      // a reply later than this is a failure
constexpr auto kStallTimeout = 10s;      // a fast client without a sample this long fails
constexpr double kSlowReadAt1kHz = 8192;  // bytes a slow client takes every kSlowPeriod
constexpr auto kSlowPeriod = 250ms;

unsigned long long ull(std::uint64_t v) { return static_cast<unsigned long long>(v); }

// One connection. TestClient connects and sends; reading goes through a
// FrameSplitter here, because a binary watch mixes JSON lines and frames.
class Stream {
 public:
  enum class Got { Message, Nothing, Closed, Error };

  explicit Stream(const std::string& socket) : client_(socket) {}
  void send(const std::string& text) { client_.send(text); }

  // A line or a whole frame (`frame` says which) already received, or Nothing.
  Got pending(std::string_view& msg, bool& frame) {
    switch (split_.next(msg)) {
      case codec::FrameSplitter::Status::Frame: frame = true; return Got::Message;
      case codec::FrameSplitter::Status::Line: frame = false; return Got::Message;
      case codec::FrameSplitter::Status::Error:
        error_ = "lost sync with the stream: " + split_.error();
        return Got::Error;
      case codec::FrameSplitter::Status::Incomplete: break;
    }
    return Got::Nothing;
  }

  // The next message, reading as needed until `deadline` (Nothing then).
  Got next(Clock::time_point deadline, std::string_view& msg, bool& frame) {
    for (;;) {
      if (Got g = pending(msg, frame); g != Got::Nothing) return g;
      if (!read_some(deadline, buf_.size())) return eof_ ? Got::Closed : !error_.empty() ? Got::Error : Got::Nothing;
    }
  }

  // One recv of at most `max_read` bytes, if any arrive before `deadline`.
  bool read_some(Clock::time_point deadline, std::size_t max_read) {
    if (eof_) return false;
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
    pollfd p{client_.fd(), POLLIN, 0};
    if (::poll(&p, 1, static_cast<int>(std::max<long long>(left, 0))) <= 0) return false;
    const ssize_t n = ::recv(client_.fd(), buf_.data(), std::min(max_read, buf_.size()), 0);
    if (n == 0) {
      eof_ = true;
      return false;
    }
    if (n < 0) {
      if (errno == EINTR || errno == EAGAIN) return false;
      error_ = std::string("recv: ") + std::strerror(errno);
      eof_ = true;
      return false;
    }
    split_.feed(std::string_view(buf_.data(), static_cast<std::size_t>(n)));
    return true;
  }

  bool closed() const { return eof_; }
  const std::string& error() const { return error_; }

 private:
  imufuse::test::TestClient client_;
  codec::FrameSplitter split_;
  std::vector<char> buf_ = std::vector<char>(65536);
  std::string error_;
  bool eof_ = false;
};

std::string watch_line(bool binary, bool raw) {
  return fmt("{\"cmd\":\"watch\",\"format\":\"%s\"%s}\n", binary ? "binary" : "json", raw ? ",\"raw\":true" : "");
}

}  // namespace

// The accounting of one watch: seq, DROPPED, the used mask, t_ns steps.
class SoakClient::Tally {
 public:
  // A stream's seq must increase; `get` replies may repeat one (stream = false).
  explicit Tally(ClientCounts& counts, bool stream = true) : counts_(counts), stream_(stream) {}

  // Takes one server message; false, with `why`, when it is malformed.
  bool take(std::string_view msg, bool frame, std::string& why) {
    if (frame) {
      const codec::Frame f = codec::decode_frame(msg);
      if (const auto* e = std::get_if<codec::FrameError>(&f)) {
        why = "bad frame: " + e->message;
        return false;
      }
      if (const auto* s = std::get_if<codec::ImuFrame>(&f)) return sample(s->sample, why);
      if (const auto* j = std::get_if<codec::JsonFrame>(&f)) return message(j->message, why);
      return true;  // raw samples, or a type from a later minor version
    }
    static constexpr std::string_view kImu = "{\"class\":\"IMU\"";
    if (msg.starts_with(kImu)) {
      codec::DecodedSample d;
      std::string err;
      if (!codec::parse_sample_json(msg, d, err)) {
        why = "bad IMU line (" + err + "): " + std::string(msg.substr(0, 200));
        return false;
      }
      return sample(d.fused, why);
    }
    return message(msg, why);
  }

  // The class of the last message ("IMU" for a sample), and its text unless a sample.
  const std::string& last_class() const { return last_class_; }
  const std::string& last_text() const { return last_text_; }
  bool has_sample() const { return has_sample_; }
  std::uint64_t samples() const { return samples_; }
  std::uint64_t missing() const { return missing_; }
  std::uint64_t dropped_msgs() const { return dropped_msgs_; }
  std::uint64_t dropped() const { return dropped_; }
  std::uint64_t last_seq() const { return last_seq_; }
  // The first time the gaps in seq did not add up to the DROPPED counts.
  const std::string& mismatch() const { return mismatch_; }
  std::int64_t first_t() const { return first_t_; }
  std::int64_t last_t() const { return last_t_; }
  std::int64_t max_step() const { return max_step_; }
  const std::vector<std::pair<std::int64_t, std::uint32_t>>& used_changes() const { return used_changes_; }

 private:
  bool sample(const fusion::FusedSample& s, std::string& why) {
    last_class_ = "IMU";
    ++samples_;
    counts_.samples.fetch_add(1, std::memory_order_relaxed);
    if (!stream_) return true;
    if (has_sample_) {
      if (s.seq <= last_seq_ || s.t_ns < last_t_) {
        why = fmt("seq %llu (t_ns %lld) after seq %llu (t_ns %lld): not increasing", ull(s.seq),
                  static_cast<long long>(s.t_ns), ull(last_seq_), static_cast<long long>(last_t_));
        return false;
      }
      const std::uint64_t gap = s.seq - last_seq_ - 1;
      missing_ += gap;
      counts_.seq_missing.fetch_add(gap, std::memory_order_relaxed);
      max_step_ = std::max(max_step_, s.t_ns - last_t_);
    } else {
      has_sample_ = true;
      first_t_ = s.t_ns;
      dropped_before_first_ = dropped_;
    }
    if (missing_ != dropped_ - dropped_before_first_ && mismatch_.empty())
      mismatch_ = fmt("at seq %llu: %llu missing from seq, DROPPED counts %llu", ull(s.seq), ull(missing_),
                      ull(dropped_ - dropped_before_first_));
    if ((used_changes_.empty() || s.used != used_changes_.back().second) && used_changes_.size() < 64)
      used_changes_.emplace_back(s.t_ns, s.used);
    last_seq_ = s.seq;
    last_t_ = s.t_ns;
    return true;
  }

  bool message(std::string_view msg, std::string& why) {
    const json j = json::parse(msg.begin(), msg.end(), nullptr, false);
    if (j.is_discarded() || !j.is_object() || !j.contains("class") || !j["class"].is_string()) {
      why = "not a server message: " + std::string(msg.substr(0, 200));
      return false;
    }
    last_class_ = j["class"].get<std::string>();
    last_text_ = std::string(msg.substr(0, 300));
    if (last_class_ == "DROPPED") {
      const auto c = j.find("count");
      if (c == j.end() || !c->is_number_unsigned() || c->get<std::uint64_t>() == 0) {
        why = "DROPPED without a positive count: " + last_text_;
        return false;
      }
      ++dropped_msgs_;
      dropped_ += c->get<std::uint64_t>();
      counts_.dropped_msgs.fetch_add(1, std::memory_order_relaxed);
      counts_.dropped.fetch_add(c->get<std::uint64_t>(), std::memory_order_relaxed);
    }
    return true;
  }

  ClientCounts& counts_;
  const bool stream_;
  std::string last_class_, last_text_, mismatch_;
  bool has_sample_ = false;
  std::uint64_t samples_ = 0, missing_ = 0, dropped_msgs_ = 0, dropped_ = 0, dropped_before_first_ = 0;
  std::uint64_t last_seq_ = 0;
  std::int64_t first_t_ = 0, last_t_ = 0, max_step_ = 0;
  std::vector<std::pair<std::int64_t, std::uint32_t>> used_changes_;
};

const char* kind_name(ClientKind k) {
  switch (k) {
    case ClientKind::FastJson: return "fast JSON";
    case ClientKind::FastBinary: return "fast binary";
    case ClientKind::SlowJson: return "slow JSON";
    case ClientKind::SlowBinary: return "slow binary";
    case ClientKind::ReconnectWatch: return "reconnect+watch";
    case ClientKind::ReconnectCommands: return "reconnect+commands";
    case ClientKind::ReconnectMidline: return "reconnect+mid-line";
  }
  return "?";
}

bool is_fast(ClientKind k) { return k == ClientKind::FastJson || k == ClientKind::FastBinary; }
bool is_slow(ClientKind k) { return k == ClientKind::SlowJson || k == ClientKind::SlowBinary; }
bool is_reconnecting(ClientKind k) { return !is_fast(k) && !is_slow(k); }

std::vector<ClientKind> client_mix(int n) {
  using K = ClientKind;
  static constexpr K kPattern[] = {K::FastJson,          K::FastBinary,       K::SlowJson,   K::ReconnectWatch,
                                   K::ReconnectCommands, K::ReconnectMidline, K::SlowBinary, K::FastJson,
                                   K::FastBinary,        K::ReconnectWatch,   K::FastJson,   K::FastBinary,
                                   K::SlowJson,          K::ReconnectCommands, K::ReconnectWatch, K::ReconnectMidline};
  std::vector<K> v;
  for (int i = 0; i < n; ++i) v.push_back(kPattern[static_cast<std::size_t>(i) % std::size(kPattern)]);
  return v;
}

SoakClient::SoakClient(ClientKind kind, int index, const SoakControl& control)
    : kind_(kind), index_(index), control_(control) {}

void SoakClient::fail(std::string why) {
  if (!error_.empty()) return;
  error_ = std::move(why);
  counts_.failed.store(true);
}

bool SoakClient::stopping() const {
  return control_.stop.load() || (is_reconnecting(kind_) && control_.stop_reconnecting.load());
}

void SoakClient::keep(const Tally& t) {
  first_t_ns_ = t.first_t();
  last_t_ns_ = t.last_t();
  max_step_ns_ = t.max_step();
  used_changes_ = t.used_changes();
}

void SoakClient::run() {
  try {
    switch (kind_) {
      case ClientKind::FastJson:
      case ClientKind::FastBinary: run_streaming(); break;
      case ClientKind::SlowJson:
      case ClientKind::SlowBinary: run_slow(); break;
      case ClientKind::ReconnectWatch: run_reconnect_watch(); break;
      case ClientKind::ReconnectCommands: run_reconnect_commands(); break;
      case ClientKind::ReconnectMidline: run_reconnect_midline(); break;
    }
  } catch (const std::exception& e) {
    // Only TestClient's connect throws: refused once the daemon is going is expected.
    if (!control_.ending.load()) fail(e.what());
  }
}

// Fast: read everything as it comes; any gap in seq or any DROPPED fails.
void SoakClient::run_streaming() {
  Stream s(control_.socket);
  counts_.connections.fetch_add(1);
  s.send(watch_line(kind_ == ClientKind::FastBinary, false));
  Tally t(counts_);
  auto last_sample = Clock::now();
  std::string why;
  while (!stopping() && error_.empty()) {
    std::string_view m;
    bool frame = false;
    const Stream::Got g = s.next(Clock::now() + 200ms, m, frame);
    if (g == Stream::Got::Nothing) {
      if (Clock::now() - last_sample > kStallTimeout && !control_.ending.load())
        fail(fmt("no sample for %lld s (last seq %llu)", static_cast<long long>(kStallTimeout.count()),
                 ull(t.last_seq())));
      continue;
    }
    if (g != Stream::Got::Message) {
      if (!control_.ending.load())
        fail("the daemon closed the connection" + (s.error().empty() ? "" : ": " + s.error()));
      break;
    }
    const std::uint64_t before = t.missing(), last = t.last_seq();
    if (!t.take(m, frame, why)) {
      fail(why);
      break;
    }
    if (t.last_class() == "IMU") last_sample = Clock::now();
    if (t.missing() != before)
      fail(fmt("lost %llu samples: seq %llu came after %llu", ull(t.missing() - before), ull(t.last_seq()), ull(last)));
    else if (t.last_class() == "DROPPED" || t.last_class() == "ERROR")
      fail("a fast client got " + t.last_text());
  }
  keep(t);
}

// Slow: take 8 KiB every 250 ms (at 1 kHz the stream is 88-200 kB/s), so the
// daemon's queue overflows; the client must stay connected and be told.
void SoakClient::run_slow() {
  const auto chunk = static_cast<std::size_t>(std::max(256.0, kSlowReadAt1kHz * control_.rate_hz / 1000));
  Stream s(control_.socket);
  counts_.connections.fetch_add(1);
  s.send(watch_line(kind_ == ClientKind::SlowBinary, false));
  Tally t(counts_);
  std::string why;
  while (!stopping() && error_.empty()) {
    for (auto until = Clock::now() + kSlowPeriod; Clock::now() < until && !stopping();)
      std::this_thread::sleep_for(20ms);
    s.read_some(Clock::now() + 100ms, chunk);
    std::string_view m;
    bool frame = false;
    Stream::Got g;
    while ((g = s.pending(m, frame)) == Stream::Got::Message) {
      if (!t.take(m, frame, why)) {
        fail(why);
        break;
      }
      if (t.last_class() == "ERROR") fail("a slow client got " + t.last_text());
      if (!t.mismatch().empty()) fail("seq gaps and DROPPED disagree " + t.mismatch());
    }
    if (g == Stream::Got::Error) fail(s.error());
    if (s.closed() && !control_.ending.load())
      fail("the daemon closed a slow client's connection" + (s.error().empty() ? "" : ": " + s.error()));
    if (s.closed()) break;
  }
}

// Reconnecting, watching: watch (JSON or binary, sometimes with raw) for
// 0.2-1.5 s, sometimes unwatch and wait for its reply, close, again.
void SoakClient::run_reconnect_watch() {
  std::mt19937 rng(static_cast<unsigned>(index_) * 7919u + 1u);
  std::uniform_int_distribution<int> read_ms(200, 1500), pause_ms(20, 200);
  std::string why;
  for (int cycle = 0; !stopping() && error_.empty(); ++cycle) {
    {
      Stream s(control_.socket);
      counts_.connections.fetch_add(1);
      s.send(watch_line(cycle % 2 == 1, cycle % 5 == 0));
      Tally t(counts_);
      std::string_view m;
      bool frame = false;
      const auto until = Clock::now() + std::chrono::milliseconds(read_ms(rng));
      while (Clock::now() < until && !stopping() && error_.empty()) {
        const Stream::Got g = s.next(until, m, frame);
        if (g == Stream::Got::Nothing) break;
        if (g != Stream::Got::Message) {
          if (!control_.ending.load())
            fail("the daemon closed the connection while watching" + (s.error().empty() ? "" : ": " + s.error()));
          return;
        }
        if (!t.take(m, frame, why)) fail(why);
        else if (t.last_class() == "ERROR") fail("got " + t.last_text());
      }
      if (cycle % 3 == 0 && error_.empty() && !stopping()) {
        s.send("{\"cmd\":\"unwatch\"}\n");
        const auto deadline = Clock::now() + kReplyTimeout;
        bool replied = false;
        while (!replied && error_.empty()) {
          const Stream::Got g = s.next(deadline, m, frame);
          if (g != Stream::Got::Message) {
            if (!control_.ending.load())
              fail("no reply to unwatch within 10 s" + (s.error().empty() ? "" : ": " + s.error()));
            return;
          }
          if (!t.take(m, frame, why)) fail(why);
          replied = t.last_class() == "WATCH" && t.last_text().find("\"enable\":false") != std::string::npos;
        }
        if (replied) counts_.replies.fetch_add(1);
      }
    }
    for (auto until = Clock::now() + std::chrono::milliseconds(pause_ms(rng)); Clock::now() < until && !stopping();)
      std::this_thread::sleep_for(10ms);
  }
}

// Reconnecting, commands: 1-6 commands one at a time or pipelined, each
// reply checked in order; a bad command must get an ERROR and keep the
// connection.
void SoakClient::run_reconnect_commands() {
  struct Command {
    const char* line;
    const char* reply;
  };
  static constexpr Command kCommands[] = {
      {"{\"cmd\":\"status\"}\n", "STATUS"},  {"{\"cmd\":\"get\"}\n", "IMU"},
      {"{\"cmd\":\"version\"}\n", "VERSION"}, {"{\"cmd\":\"status\"}\n", "STATUS"},
      {"{\"cmd\":\"no-such-command\"}\n", "ERROR"}, {"{\"cmd\":\"get\",\"x\":1}\n", "ERROR"},
      {"[1,2\n", "ERROR"}};
  std::mt19937 rng(static_cast<unsigned>(index_) * 7919u + 2u);
  std::uniform_int_distribution<int> how_many(1, 6), pause_ms(50, 300);
  std::uniform_int_distribution<std::size_t> pick(0, std::size(kCommands) - 1);
  std::string why;
  bool got_sample = false;  // a get has had an IMU reply
  for (int cycle = 0; !stopping() && error_.empty(); ++cycle) {
    {
      Stream s(control_.socket);
      counts_.connections.fetch_add(1);
      Tally t(counts_, false);
      // Waits for a message of class `cls`; any other reply class fails,
      // except "no sample yet" for a get before the daemon's first sample.
      auto await = [&](const char* cls, std::string_view after) {
        after.remove_suffix(after.ends_with('\n') ? 1 : 0);
        const auto deadline = Clock::now() + kReplyTimeout;
        for (;;) {
          std::string_view m;
          bool frame = false;
          const Stream::Got g = s.next(deadline, m, frame);
          if (g != Stream::Got::Message) {
            if (!control_.ending.load())
              fail(fmt("no %s after %.*s within 10 s%s", cls, static_cast<int>(after.size()), after.data(),
                       s.error().empty() ? "" : (": " + s.error()).c_str()));
            return false;
          }
          if (!t.take(m, frame, why)) {
            fail(why);
            return false;
          }
          if (t.last_class() == cls) return true;
          if (std::string_view(cls) == "IMU" && !got_sample && t.last_class() == "ERROR" &&
              t.last_text().find("no sample yet") != std::string::npos)
            return true;
          fail(fmt("expected %s after %.*s, got %s", cls, static_cast<int>(after.size()), after.data(),
                   t.last_class() == "IMU" ? "an IMU sample" : t.last_text().c_str()));
          return false;
        }
      };
      if (!await("VERSION", "connecting")) return;
      const int n = how_many(rng);
      std::vector<const Command*> sent;
      for (int i = 0; i < n; ++i) sent.push_back(&kCommands[pick(rng)]);
      if (cycle % 2) {  // pipelined: all at once, the replies in order
        std::string all;
        for (const Command* c : sent) all += c->line;
        s.send(all);
        for (const Command* c : sent) {
          if (!await(c->reply, c->line)) return;
          counts_.replies.fetch_add(1);
          got_sample = got_sample || t.last_class() == "IMU";
        }
      } else {
        for (const Command* c : sent) {
          s.send(c->line);
          if (!await(c->reply, c->line)) return;
          counts_.replies.fetch_add(1);
          got_sample = got_sample || t.last_class() == "IMU";
        }
      }
    }
    for (auto until = Clock::now() + std::chrono::milliseconds(pause_ms(rng)); Clock::now() < until && !stopping();)
      std::this_thread::sleep_for(10ms);
  }
}

// Reconnecting, half a line: close with a command half sent, while watching,
// or with a reply still to come.
void SoakClient::run_reconnect_midline() {
  std::mt19937 rng(static_cast<unsigned>(index_) * 7919u + 3u);
  std::uniform_int_distribution<int> read_ms(50, 300), pause_ms(20, 200);
  std::string why;
  for (int cycle = 0; !stopping() && error_.empty(); ++cycle) {
    {
      Stream s(control_.socket);
      counts_.connections.fetch_add(1);
      switch (cycle % 3) {
        case 0: s.send("{\"cmd\":\"sta"); break;
        case 1: {
          s.send(watch_line(cycle % 2 == 1, false));
          Tally t(counts_);
          const auto until = Clock::now() + std::chrono::milliseconds(read_ms(rng));
          std::string_view m;
          bool frame = false;
          while (Clock::now() < until && error_.empty()) {
            const Stream::Got g = s.next(until, m, frame);
            if (g == Stream::Got::Nothing) break;
            if (g != Stream::Got::Message) {
              if (!control_.ending.load())
                fail("the daemon closed the connection while watching" + (s.error().empty() ? "" : ": " + s.error()));
              return;
            }
            if (!t.take(m, frame, why)) fail(why);
          }
          s.send("{\"cmd\":\"get\",\"fo");
          break;
        }
        default: s.send("{\"cmd\":\"status\"}\n{\"cmd\":\"ver"); break;
      }
      counts_.midline_closes.fetch_add(1);
    }
    for (auto until = Clock::now() + std::chrono::milliseconds(pause_ms(rng)); Clock::now() < until && !stopping();)
      std::this_thread::sleep_for(10ms);
  }
}

}  // namespace imufuse::soak
