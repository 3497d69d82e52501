#include "jitter_histogram.hpp"

namespace imufuse::daemon {

namespace {
std::int64_t upper_edge_ns(int bin) {
  if (bin < JitterHistogram::kFineBins) return (bin + 1) * 1000LL;
  return (JitterHistogram::kFineBins + (bin - JitterHistogram::kFineBins + 1) * 64LL) * 1000LL;
}
}  // namespace

JitterHistogram::Summary JitterHistogram::summary() const {
  Counts c;
  add_counts_to(c);
  return summarize(c);
}

void JitterHistogram::add_counts_to(Counts& into) const {
  for (std::size_t i = 0; i < into.bins.size(); ++i) into.bins[i] += bins_[i].load(std::memory_order_relaxed);
  into.max_ns = std::max(into.max_ns, max_.load(std::memory_order_relaxed));
}

JitterHistogram::Summary JitterHistogram::summarize(const Counts& c) {
  Summary s;
  for (std::uint64_t n : c.bins) s.count += n;
  s.max_ns = c.max_ns;
  if (s.count == 0) return s;
  const std::uint64_t p50 = (s.count + 1) / 2, p99 = s.count - s.count / 100;
  std::uint64_t acc = 0;
  bool have50 = false;
  for (int i = 0; i < kBins; ++i) {
    acc += c.bins[static_cast<std::size_t>(i)];
    if (!have50 && acc >= p50) {
      s.p50_ns = std::min(upper_edge_ns(i), s.max_ns);
      have50 = true;
    }
    if (acc >= p99) {
      s.p99_ns = std::min(upper_edge_ns(i), s.max_ns);
      break;
    }
  }
  return s;
}

void JitterHistogram::reset() {
  for (auto& b : bins_) b.store(0, std::memory_order_relaxed);
  max_.store(0, std::memory_order_relaxed);
  count_.store(0, std::memory_order_relaxed);
}

}  // namespace imufuse::daemon
