#include "realtime_stamp.hpp"

#include <time.h>

#include <cstdlib>
#include <limits>

namespace imufuse::daemon::dds {

namespace {

std::int64_t now_ns(clockid_t clock) {
  timespec t{};
  clock_gettime(clock, &t);
  return static_cast<std::int64_t>(t.tv_sec) * 1'000'000'000 + t.tv_nsec;
}

constexpr std::int64_t kStepNs = 1'000'000;

}  // namespace

std::int64_t RealtimeStamp::measure_offset() {
  std::int64_t best_window = std::numeric_limits<std::int64_t>::max(), best = 0;
  for (int i = 0; i < 5; ++i) {
    const std::int64_t before = now_ns(CLOCK_MONOTONIC);
    const std::int64_t real = now_ns(CLOCK_REALTIME);
    const std::int64_t after = now_ns(CLOCK_MONOTONIC);
    if (after - before < best_window) {
      best_window = after - before;
      best = real - (before + (after - before) / 2);
    }
  }
  return best;
}

bool RealtimeStamp::recheck() {
  const std::int64_t fresh = measure_offset();
  if (std::llabs(fresh - offset_ns_) <= kStepNs) return false;
  offset_ns_ = fresh;
  ++steps_;
  return true;
}

}  // namespace imufuse::daemon::dds
