// A histogram of short durations (the cycle's period jitter, the daemon's
// sample latency), written by one thread and read by another without locks:
// one relaxed atomic counter per bin. Bins are
// 1 us wide up to 1 ms, then 64 us wide up to ~66 ms; beyond that the last
// bin (and `max`) catch it.
#pragma once

#include <algorithm>
#include <array>
#include <atomic>
#include <cstdint>

namespace imufuse::daemon {

class JitterHistogram {
 public:
  static constexpr int kFineBins = 1000;     // 0..999 us by 1 us
  static constexpr int kCoarseBins = 1024;   // then by 64 us
  static constexpr int kBins = kFineBins + kCoarseBins;

  void add(std::int64_t jitter_ns) {
    const std::int64_t a = jitter_ns < 0 ? -jitter_ns : jitter_ns;
    const std::int64_t us = a / 1000;
    int bin = us < kFineBins ? static_cast<int>(us)
                             : kFineBins + static_cast<int>(std::min<std::int64_t>((us - kFineBins) / 64, kCoarseBins - 1));
    bins_[static_cast<std::size_t>(bin)].fetch_add(1, std::memory_order_relaxed);
    std::int64_t m = max_.load(std::memory_order_relaxed);
    while (a > m && !max_.compare_exchange_weak(m, a, std::memory_order_relaxed)) {
    }
    count_.fetch_add(1, std::memory_order_relaxed);
  }

  struct Summary {
    std::uint64_t count = 0;
    std::int64_t p50_ns = 0, p99_ns = 0, max_ns = 0;
  };
  // Percentiles at bin resolution (the bin's upper edge: never optimistic).
  Summary summary() const;
  void reset();

  // A snapshot that several histograms can be added into, for one summary
  // over all of them (RecentHistogram's slots).
  struct Counts {
    std::array<std::uint64_t, kBins> bins{};
    std::int64_t max_ns = 0;
  };
  void add_counts_to(Counts& into) const;
  static Summary summarize(const Counts& counts);

 private:
  std::array<std::atomic<std::uint64_t>, kBins> bins_{};
  std::atomic<std::int64_t> max_{0};
  std::atomic<std::uint64_t> count_{0};
};

}  // namespace imufuse::daemon
