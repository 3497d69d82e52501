// Logging on stderr with sd-daemon priority prefixes (<3> error, <4> warning,
// <6> info, <7> debug), which journald turns into priorities. Never called
// from the real-time cycle.
#pragma once

#include <cstdarg>
#include <cstdint>

namespace imufuse::daemon {

void log_set_verbose(bool verbose);
bool log_verbose();

void log_error(const char* fmt, ...) __attribute__((format(printf, 1, 2)));
void log_warning(const char* fmt, ...) __attribute__((format(printf, 1, 2)));
void log_info(const char* fmt, ...) __attribute__((format(printf, 1, 2)));
void log_debug(const char* fmt, ...) __attribute__((format(printf, 1, 2)));

// At most one line per interval for an event anyone may cause as often as
// they like (a refused client): the first is logged, the rest are counted,
// and the next line that is logged says how many were not. Pure: the caller
// passes the time.
class LogThrottle {
 public:
  explicit LogThrottle(std::int64_t every_ns) : every_ns_(every_ns) {}
  // True when a line may be written at `now_ns`; otherwise the event is counted.
  bool allow(std::int64_t now_ns) {
    if (started_ && now_ns - last_ns_ < every_ns_) {
      ++pending_;
      return false;
    }
    started_ = true;
    last_ns_ = now_ns;
    suppressed_ = pending_;
    pending_ = 0;
    return true;
  }
  // How many were not logged before the line allow() just let through.
  std::uint64_t suppressed() const { return suppressed_; }

 private:
  std::int64_t every_ns_;
  std::int64_t last_ns_ = 0;
  bool started_ = false;
  std::uint64_t pending_ = 0, suppressed_ = 0;
};

}  // namespace imufuse::daemon
