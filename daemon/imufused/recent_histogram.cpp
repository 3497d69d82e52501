#include "recent_histogram.hpp"

namespace imufuse::daemon {

void RecentHistogram::add(std::int64_t value_ns, std::int64_t now_ns) {
  const std::int64_t epoch = now_ns / kSlotNs;
  Slot& s = slots_[static_cast<std::size_t>(epoch % kSlots)];
  if (s.epoch.load(std::memory_order_relaxed) != epoch) {
    s.counts.reset();
    s.epoch.store(epoch, std::memory_order_release);
  }
  s.counts.add(value_ns);
}

JitterHistogram::Summary RecentHistogram::summary(std::int64_t now_ns) const {
  const std::int64_t now_epoch = now_ns / kSlotNs;
  JitterHistogram::Counts c;
  for (const Slot& s : slots_) {
    const std::int64_t e = s.epoch.load(std::memory_order_acquire);
    // A writer a moment ahead of this thread's clock may be one slot on.
    if (e >= 0 && now_epoch - e < kSlots && e - now_epoch <= 1) s.counts.add_counts_to(c);
  }
  return JitterHistogram::summarize(c);
}

}  // namespace imufuse::daemon
