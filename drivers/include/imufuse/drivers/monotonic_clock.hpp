// CLOCK_MONOTONIC in nanoseconds: the one clock every timestamp in drivers/ uses,
// so samples from different backends and the INT-line events compare directly.
#pragma once

#include <time.h>

#include <cerrno>
#include <cstdint>
#include <ctime>

namespace imufuse::drivers {

inline std::uint64_t monotonic_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::uint64_t>(ts.tv_sec) * 1000000000ULL + static_cast<std::uint64_t>(ts.tv_nsec);
}

// Sleeps until CLOCK_MONOTONIC reaches t_ns (absolute, so no drift), through signals.
inline void sleep_until_monotonic(std::uint64_t t_ns) {
  const timespec ts{static_cast<time_t>(t_ns / 1000000000ULL), static_cast<long>(t_ns % 1000000000ULL)};
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

}  // namespace imufuse::drivers
