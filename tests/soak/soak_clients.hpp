// The soak's clients of imufused (issue 12): each runs in a thread of its own
// and checks what the protocol promises it (docs/protocol.md):
//   fast       watch (JSON or binary) and read everything: seq has no gap and
//              no DROPPED ever comes;
//   slow       watch and read a little every 250 ms (8 KiB at 1 kHz, in
//              proportion at other rates), so the daemon drops for them: they get DROPPED, the gaps in seq add up to the counts,
//              and they stay connected;
//   reconnect  connect, do a little, close, again: watch and read a while
//              (sometimes unwatch first), or send status/get/version/a bad
//              command and check each reply, or close half way through a line.
// A client records its first failure and stops checking; counters are atomic
// so that the main thread can print progress while the clients run.
#pragma once

#include <atomic>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace imufuse::soak {

enum class ClientKind { FastJson, FastBinary, SlowJson, SlowBinary, ReconnectWatch, ReconnectCommands, ReconnectMidline };

const char* kind_name(ClientKind k);
bool is_fast(ClientKind k);
bool is_slow(ClientKind k);
bool is_reconnecting(ClientKind k);

// The kinds of n clients: for 16, 6 fast (3 JSON, 3 binary), 3 slow and 7
// reconnecting (3 watch, 2 commands, 2 mid-line); the first 7 already hold
// one of each kind, and more than 16 repeat the pattern.
std::vector<ClientKind> client_mix(int n);

// What the main thread tells the clients.
struct SoakControl {
  std::string socket;
  double rate_hz = 1000;                       // the daemon's rate: slow clients read in proportion
  std::atomic<bool> stop_reconnecting{false};  // reconnecting clients finish their cycle and return
  std::atomic<bool> ending{false};             // the daemon is being stopped: EOF is expected now
  std::atomic<bool> stop{false};               // every client returns
};

struct ClientCounts {
  std::atomic<std::uint64_t> samples{0};        // IMU samples (JSON lines or type 1 frames)
  std::atomic<std::uint64_t> seq_missing{0};    // samples missing between consecutive seq
  std::atomic<std::uint64_t> dropped_msgs{0};   // DROPPED messages
  std::atomic<std::uint64_t> dropped{0};        // their counts added up
  std::atomic<std::uint64_t> connections{0};    // connects (1 for fast and slow clients)
  std::atomic<std::uint64_t> replies{0};        // command replies checked
  std::atomic<std::uint64_t> midline_closes{0}; // connections closed half way through a line
  std::atomic<bool> failed{false};              // error() is set (read it after the thread ends)
};

class SoakClient {
 public:
  SoakClient(ClientKind kind, int index, const SoakControl& control);
  // The thread body: returns at control.stop (reconnecting ones at
  // stop_reconnecting too), or at the first failure.
  void run();

  ClientKind kind() const { return kind_; }
  int index() const { return index_; }
  const ClientCounts& counts() const { return counts_; }
  // After the thread has ended: the first failure, empty if none.
  const std::string& error() const { return error_; }
  // Fast clients, after the thread has ended: t_ns of the first and last
  // sample, and the longest step of t_ns between two consecutive samples.
  std::int64_t first_t_ns() const { return first_t_ns_; }
  std::int64_t last_t_ns() const { return last_t_ns_; }
  std::int64_t max_step_ns() const { return max_step_ns_; }
  // Changes of the `used` mask as a fast client saw them: (t_ns, new mask),
  // the first sample's mask first; at most 64.
  const std::vector<std::pair<std::int64_t, std::uint32_t>>& used_changes() const { return used_changes_; }

 private:
  class Tally;
  void run_streaming();
  void run_slow();
  void run_reconnect_watch();
  void run_reconnect_commands();
  void run_reconnect_midline();
  void fail(std::string why);
  bool stopping() const;
  void keep(const Tally& t);  // a fast client's stream figures

  ClientKind kind_;
  int index_;
  const SoakControl& control_;
  ClientCounts counts_;
  std::string error_;
  std::int64_t first_t_ns_ = 0, last_t_ns_ = 0, max_step_ns_ = 0;
  std::vector<std::pair<std::int64_t, std::uint32_t>> used_changes_;
};

}  // namespace imufuse::soak
