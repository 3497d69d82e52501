#include "recent_histogram.hpp"

#include <algorithm>

namespace imufuse::daemon {

void RecentHistogram::add(std::int64_t value_ns, std::int64_t now_ns) {
  if (first_add_ns_.load(std::memory_order_relaxed) < 0) first_add_ns_.store(now_ns, std::memory_order_relaxed);
  const std::int64_t epoch = now_ns / kSlotNs;
  Slot& s = slots_[static_cast<std::size_t>(epoch % kSlots)];
  if (s.epoch.load(std::memory_order_relaxed) != epoch) {
    s.counts.reset();
    s.epoch.store(epoch, std::memory_order_release);
  }
  s.counts.add(value_ns);
}

RecentHistogram::Summary RecentHistogram::summary(std::int64_t now_ns) const {
  const std::int64_t now_epoch = now_ns / kSlotNs;
  JitterHistogram::Counts c;
  for (const Slot& s : slots_) {
    const std::int64_t e = s.epoch.load(std::memory_order_acquire);
    // A writer a moment ahead of this thread's clock may be one slot on.
    if (e >= 0 && now_epoch - e < kSlots && e - now_epoch <= 1) s.counts.add_counts_to(c);
  }
  Summary out;
  out.counts = JitterHistogram::summarize(c);
  const std::int64_t first = first_add_ns_.load(std::memory_order_relaxed);
  if (first >= 0) {
    const std::int64_t from = std::max((now_epoch - (kSlots - 1)) * kSlotNs, first);
    out.seconds = static_cast<double>(std::max<std::int64_t>(now_ns - from, 0)) * 1e-9;
  }
  return out;
}

}  // namespace imufuse::daemon
