// ROS 2 stamps messages on the system clock (CLOCK_REALTIME); the daemon's
// samples are stamped on CLOCK_MONOTONIC, which never steps. The offset
// between the two is constant but for steps of the system clock (NTP slews
// both alike), so it is measured at start and again each second, and a new
// value is taken only when it moved by more than a millisecond: between
// steps, stamp - t_ns is exactly the same for every sample.
#pragma once

#include <cstdint>

namespace imufuse::daemon::dds {

class RealtimeStamp {
 public:
  RealtimeStamp() { offset_ns_ = measure_offset(); }

  std::int64_t to_realtime(std::int64_t monotonic_ns) const { return monotonic_ns + offset_ns_; }

  // Once a second. True when the system clock was stepped.
  bool recheck();

  std::int64_t offset_ns() const { return offset_ns_; }
  std::uint64_t steps() const { return steps_; }

  // CLOCK_REALTIME - CLOCK_MONOTONIC, from the tightest of a few bracketing reads.
  static std::int64_t measure_offset();

 private:
  std::int64_t offset_ns_ = 0;
  std::uint64_t steps_ = 0;
};

}  // namespace imufuse::daemon::dds
