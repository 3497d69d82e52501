// One client connection: reads newline-delimited JSON commands, streams
// samples, and never lets a slow reader hold anyone up (a bounded queue that
// drops its oldest samples, and tells the client how many). A connection that
// neither watches nor sends a command for the idle timeout is closed with an
// ERROR saying so (docs/protocol.md, "Connections"), and so is one that does
// not take its last message within that time.
#pragma once

#include <sys/types.h>

#include <utility>  // before Asio: Boost 1.74 uses std::exchange without it under C++20
#include <boost/asio.hpp>
#include <chrono>
#include <deque>
#include <memory>
#include <string>

#include "protocol_codec.hpp"
#include "sample_encodings.hpp"
#include "session_host.hpp"
#include "token_bucket.hpp"

namespace imufuse::daemon {

struct PeerCredentials {
  pid_t pid = 0;
  uid_t uid = static_cast<uid_t>(-1);
  gid_t gid = static_cast<gid_t>(-1);
  bool admin = false;  // uid 0 or a member of the admin group
};

class Session : public std::enable_shared_from_this<Session> {
 public:
  using Socket = boost::asio::local::stream_protocol::socket;

  // `idle_timeout` 0: never.
  Session(Socket socket, SessionHost& host, PeerCredentials peer, std::size_t queue_depth,
          std::chrono::nanoseconds idle_timeout = {});

  void start();
  void close();
  // Closes once everything queued has been written (a refusal, an error).
  void close_after_flush();
  // While corked, what is queued is not written: the samples of one drain and
  // the replies to one burst of commands then go out in one write each.
  // Corks nest; the last uncork() writes.
  void cork() { ++corked_; }
  void uncork();
  bool open() const { return open_; }

  // A new fused sample, encoded once for all sessions; `global_decimate` is
  // the daemon-wide setting.
  void deliver(SampleEncodings& sample, std::uint32_t global_decimate);
  // Sends a message (already encoded as one JSON line) now.
  void send_message(std::string line);

  std::uint64_t dropped_total() const { return dropped_total_; }
  const PeerCredentials& peer() const { return peer_; }

 private:
  static constexpr std::size_t kMaxWriteBytes = 64 * 1024;
  // Commands are read no faster than this (docs/protocol.md, "Flow control"):
  // a flood cannot keep the real-time I/O thread busy, and a client that never
  // reads its replies cannot make them pile up. Either way the session only
  // stops reading; the client's writes block and nothing is lost.
  static constexpr std::int64_t kCommandsPerSecond = 1000;
  static constexpr std::int64_t kCommandBurst = 32;
  static constexpr std::size_t kMaxUnreadReplies = 64;

  void read();
  // Handles the complete commands already read, as far as the budget and the
  // unread replies allow; then reads on, or waits for the timer or a write.
  void pump();
  void pump_lines();
  void resume_if_drained();
  std::size_t unwritten_replies() const { return queued_replies_ + in_flight_replies_; }
  void handle_line(std::string_view line);
  void enqueue(std::string msg, bool is_sample);
  void write_next();
  void send_json(std::string line);  // as a line, or as a JSON frame in binary mode
  void arm_idle_timer(std::int64_t deadline_ns);
  void on_idle_timer();

  Socket socket_;
  SessionHost& host_;
  PeerCredentials peer_;
  std::size_t queue_depth_;
  codec::LineSplitter splitter_;
  std::array<char, 4096> read_buf_{};
  TokenBucket budget_{kCommandsPerSecond, kCommandBurst};
  boost::asio::steady_timer budget_timer_;
  bool waiting_for_replies_ = false;  // stopped reading until the client reads
  bool reading_ = false;  // a read is outstanding: no command of the client's waits in the server

  std::chrono::nanoseconds idle_timeout_;
  boost::asio::steady_timer idle_timer_;
  bool idle_timer_armed_ = false;
  std::int64_t last_command_ns_ = 0;  // or the connection's start
  std::int64_t closing_since_ns_ = 0;

  bool watching_ = false;
  codec::WatchCommand watch_{};
  std::uint64_t counter_ = 0;

  struct Pending {
    std::string bytes;
    bool sample;
  };
  std::deque<Pending> queue_;
  std::size_t queued_samples_ = 0;
  std::size_t queued_replies_ = 0;  // everything queued that is not a sample
  std::size_t in_flight_replies_ = 0;  // of those, the ones in a write not yet complete
  int corked_ = 0;
  std::string in_flight_;
  bool writing_ = false;
  std::uint64_t dropped_pending_ = 0;  // not yet reported to the client
  std::uint64_t dropped_total_ = 0;
  bool open_ = true;
  bool closing_after_write_ = false;
};

}  // namespace imufuse::daemon
