// RecentHistogram: percentiles over the last 8-10 s only, so an old bad
// moment ages out of `status` and `top`, and a stalled writer shows as an
// empty window rather than as its last figures.
#include <gtest/gtest.h>

#include "recent_histogram.hpp"

using imufuse::daemon::RecentHistogram;

namespace {

constexpr std::int64_t kS = 1'000'000'000;
constexpr std::int64_t kT0 = 1000 * kS;  // some monotonic time well past boot

}  // namespace

TEST(RecentHistogram, SummarisesWhatWasAddedInTheWindow) {
  RecentHistogram h;
  for (int i = 0; i < 99; ++i) h.add(20'500, kT0 + i * 10'000'000);  // 20.5 us over ~1 s
  h.add(900'000, kT0 + 3 * kS);                                       // one 900 us cycle
  const auto s = h.summary(kT0 + 4 * kS);
  EXPECT_EQ(s.count, 100u);
  EXPECT_EQ(s.p50_ns, 21'000);  // the bin's upper edge, as JitterHistogram
  EXPECT_EQ(s.p99_ns, 21'000);
  EXPECT_EQ(s.max_ns, 900'000);
}

TEST(RecentHistogram, AnOldOutlierAgesOutWhileNewerCountsStay) {
  RecentHistogram h;
  h.add(5'000'000, kT0);  // a 5 ms moment
  for (int i = 0; i < 50; ++i) h.add(30'000, kT0 + 6 * kS + i * 10'000'000);
  EXPECT_EQ(h.summary(kT0 + 7 * kS).max_ns, 5'000'000);  // still inside the window
  EXPECT_EQ(h.summary(kT0 + 7 * kS).count, 51u);
  // Its 2-s slot is more than kWindowS old at +11 s (the window covers the last 8 to 10 s).
  const auto later = h.summary(kT0 + 11 * kS);
  EXPECT_EQ(later.count, 50u);
  EXPECT_EQ(later.max_ns, 30'000);
}

TEST(RecentHistogram, AStalledWriterLeavesAnEmptyWindow) {
  RecentHistogram h;
  for (int i = 0; i < 10; ++i) h.add(1'000, kT0 + i * kS / 10);
  EXPECT_EQ(h.summary(kT0 + kS).count, 10u);
  const auto s = h.summary(kT0 + 12 * kS);
  EXPECT_EQ(s.count, 0u);
  EXPECT_EQ(s.max_ns, 0);
  EXPECT_EQ(s.p99_ns, 0);
}

TEST(RecentHistogram, ASlotReusedAroundTheRingStartsEmpty) {
  RecentHistogram h;
  h.add(700'000, kT0);  // slot of epoch e
  // kSlots slots later the same ring slot is reused: the writer clears it first.
  const std::int64_t again = kT0 + RecentHistogram::kSlots * RecentHistogram::kSlotNs;
  h.add(2'000, again);
  const auto s = h.summary(again);
  EXPECT_EQ(s.count, 1u);
  EXPECT_EQ(s.max_ns, 2'000);
}

TEST(RecentHistogram, AWriterAMomentAheadOfTheReaderIsCounted) {
  RecentHistogram h;
  h.add(3'000, kT0 + 2 * kS + 1);  // the writer's clock has entered the next slot
  EXPECT_EQ(h.summary(kT0 + 2 * kS - 1).count, 1u);
}
