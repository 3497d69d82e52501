#include "device_clock.hpp"

namespace imufuse::daemon {

std::int64_t DeviceClock::map(std::uint32_t t_us, std::int64_t arrival_ns) {
  if (!have_) {
    have_ = true;
    last_us_ = t_us;
    device_ns_ = 0;
    offset_ = arrival_ns;
    late_ns_ = 0;
    return arrival_ns;
  }
  // Unsigned difference: right across the 32-bit wrap. A stamp before the
  // last one (more than half the range "ahead") is a clock started again.
  const std::uint32_t elapsed_us = t_us - last_us_;
  if (elapsed_us >= 0x80000000U) {
    ++steps_;
    have_ = false;
    return map(t_us, arrival_ns);
  }
  last_us_ = t_us;
  const std::int64_t elapsed_ns = static_cast<std::int64_t>(elapsed_us) * 1000;
  device_ns_ += elapsed_ns;
  const std::int64_t d = arrival_ns - device_ns_;
  const std::int64_t risen = offset_ + static_cast<std::int64_t>(static_cast<double>(elapsed_ns) * kMaxDrift);
  // Lowered to d, the stamp is the arrival itself, which is no earlier than
  // the last arrival and so than the last stamp: the stamps never go back.
  offset_ = d < risen ? d : risen;
  if (d - offset_ <= kMaxLag) {
    late_ns_ = 0;
  } else if ((late_ns_ += elapsed_ns) > kLagNs) {
    ++steps_;
    offset_ = d;
    late_ns_ = 0;
  }
  return device_ns_ + offset_;
}

}  // namespace imufuse::daemon
