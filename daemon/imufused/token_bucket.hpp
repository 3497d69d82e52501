// A token bucket in nanoseconds of credit: how many commands one session, or
// how many connections the server, may take. The socket is usually open to
// every local user (imufused.socket is 0666) and the I/O thread runs at
// SCHED_FIFO, so no client may keep it busy by flooding either. Pure: the
// caller passes the time, so the arithmetic is testable without a clock.
#pragma once

#include <algorithm>
#include <chrono>
#include <cstdint>

namespace imufuse::daemon {

class TokenBucket {
 public:
  // `per_second` events on average, up to `burst` back to back.
  TokenBucket(std::int64_t per_second, std::int64_t burst)
      : cost_ns_(1000000000 / per_second), cap_ns_(cost_ns_ * burst), credit_ns_(cap_ns_) {}

  // True if one more may be taken at `now_ns`. Does not spend anything:
  // there may be nothing to spend it on yet.
  bool available(std::int64_t now_ns) {
    refill(now_ns);
    return credit_ns_ >= cost_ns_;
  }
  void spend() { credit_ns_ -= cost_ns_; }
  // How long until the next one may be taken (0 if one may be now): what
  // the caller's timer waits.
  std::chrono::nanoseconds wait(std::int64_t now_ns) {
    refill(now_ns);
    return std::chrono::nanoseconds(std::max<std::int64_t>(0, cost_ns_ - credit_ns_));
  }

 private:
  void refill(std::int64_t now_ns) {
    if (!started_) {
      started_ = true;
      last_ns_ = now_ns;
    } else if (now_ns > last_ns_) {
      credit_ns_ = std::min(cap_ns_, credit_ns_ + (now_ns - last_ns_));
      last_ns_ = now_ns;
    }
  }

  std::int64_t cost_ns_;
  std::int64_t cap_ns_;
  std::int64_t credit_ns_;
  std::int64_t last_ns_ = 0;
  bool started_ = false;
};

// The clock the daemon's buckets run on, matching Asio's steady_timer.
inline std::int64_t steady_now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace imufuse::daemon
