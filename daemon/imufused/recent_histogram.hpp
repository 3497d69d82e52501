// The same histogram over the last few seconds only. A daemon's lifetime
// percentiles keep a bad minute of an hour ago in `max` and move ever more
// slowly; someone watching `imufuse top` wants to know how it does now.
//
// The window is kSlots slots of kSlotNs each, in a ring indexed by the
// monotonic time. The one writer thread clears a slot when it enters it, so
// no other thread ever writes one (clearing is ~2000 relaxed stores, about
// 1 us every 2 s: cheap enough for the real-time cycle, and no call). A reader
// takes the slots whose time is inside the window, which is also how a
// stalled writer's counts age out. A reader that meets a slot being cleared
// sees part of it cleared: one reply off by a moment, never a crash or a lock.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>

#include "jitter_histogram.hpp"

namespace imufuse::daemon {

class RecentHistogram {
 public:
  static constexpr int kSlots = 5;
  // A summary covers the slot now being filled and the kSlots - 1 before
  // it: between 8 and 10 s.
  static constexpr std::int64_t kSlotNs = 2'000'000'000;

  struct Summary {
    JitterHistogram::Summary counts;
    // The time the counts cover, up to now: from the start of the oldest slot
    // in the window, or from the first add() when that came later.
    double seconds = 0;
  };

  // Only one thread may call add(); `now_ns` is CLOCK_MONOTONIC.
  void add(std::int64_t value_ns, std::int64_t now_ns);
  Summary summary(std::int64_t now_ns) const;

 private:
  struct Slot {
    std::atomic<std::int64_t> epoch{-1};  // now_ns / kSlotNs of the counts it holds
    JitterHistogram counts;
  };
  std::array<Slot, kSlots> slots_{};
  std::atomic<std::int64_t> first_add_ns_{-1};
};

}  // namespace imufuse::daemon
