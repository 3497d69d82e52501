// RecentHistogram: percentiles over the last 8-10 s only, so an old bad
// moment ages out of `status` and `top`, and a stalled writer shows as an
// empty window rather than as its last figures.
#include <gtest/gtest.h>

#include "alloc_counter.hpp"
#include "recent_histogram.hpp"

using imufuse::daemon::RecentHistogram;

namespace {

constexpr std::int64_t kS = 1'000'000'000;
constexpr std::int64_t kT0 = 1000 * kS;  // some monotonic time well past boot, at a slot boundary

}  // namespace

TEST(RecentHistogram, SummarisesWhatWasAddedInTheWindow) {
  RecentHistogram h;
  for (int i = 0; i < 99; ++i) h.add(20'500, kT0 + std::int64_t{i} * 10'000'000);  // 20.5 us over ~1 s
  h.add(900'000, kT0 + 3 * kS);                                       // one 900 us cycle
  const auto s = h.summary(kT0 + 4 * kS).counts;
  EXPECT_EQ(s.count, 100u);
  EXPECT_EQ(s.p50_ns, 21'000);  // the bin's upper edge, as JitterHistogram
  EXPECT_EQ(s.p99_ns, 21'000);
  EXPECT_EQ(s.max_ns, 900'000);
}

TEST(RecentHistogram, AnOldOutlierAgesOutWhileNewerCountsStay) {
  RecentHistogram h;
  h.add(5'000'000, kT0);  // a 5 ms moment
  for (int i = 0; i < 50; ++i) h.add(30'000, kT0 + 6 * kS + std::int64_t{i} * 10'000'000);
  EXPECT_EQ(h.summary(kT0 + 7 * kS).counts.max_ns, 5'000'000);  // still inside the window
  EXPECT_EQ(h.summary(kT0 + 7 * kS).counts.count, 51u);
  // At +11 s the window starts at +2 s: the outlier's slot has just left it.
  const auto later = h.summary(kT0 + 11 * kS);
  EXPECT_EQ(later.counts.count, 50u);
  EXPECT_EQ(later.counts.max_ns, 30'000);
  EXPECT_DOUBLE_EQ(later.seconds, 9.0);
}

TEST(RecentHistogram, AStalledWriterLeavesAnEmptyWindow) {
  RecentHistogram h;
  for (int i = 0; i < 10; ++i) h.add(1'000, kT0 + i * kS / 10);
  EXPECT_EQ(h.summary(kT0 + kS).counts.count, 10u);
  const auto s = h.summary(kT0 + 12 * kS + kS / 2);
  EXPECT_EQ(s.counts.count, 0u);
  EXPECT_EQ(s.counts.max_ns, 0);
  EXPECT_EQ(s.counts.p99_ns, 0);
  EXPECT_DOUBLE_EQ(s.seconds, 8.5);  // the empty window: from +4 s to +12.5 s
}

TEST(RecentHistogram, CoversOnlyTheTimeSinceTheFirstAdd) {
  RecentHistogram h;
  EXPECT_EQ(h.summary(kT0).seconds, 0.0);  // nothing measured yet
  h.add(1'000, kT0 + kS / 2);
  EXPECT_DOUBLE_EQ(h.summary(kT0 + 3 * kS).seconds, 2.5);
  // Once older than the window: between 8 and 10 s, by where now is in its slot.
  EXPECT_DOUBLE_EQ(h.summary(kT0 + 20 * kS).seconds, 8.0);
  EXPECT_DOUBLE_EQ(h.summary(kT0 + 21 * kS + kS / 2).seconds, 9.5);
}

TEST(RecentHistogram, ASlotReusedAroundTheRingStartsEmpty) {
  RecentHistogram h;
  h.add(700'000, kT0);  // slot of epoch e
  // kSlots slots later the same ring slot is reused: the writer clears it first.
  const std::int64_t again = kT0 + RecentHistogram::kSlots * RecentHistogram::kSlotNs;
  h.add(2'000, again);
  const auto s = h.summary(again).counts;
  EXPECT_EQ(s.count, 1u);
  EXPECT_EQ(s.max_ns, 2'000);
}

TEST(RecentHistogram, AWriterAMomentAheadOfTheReaderIsCounted) {
  RecentHistogram h;
  h.add(3'000, kT0 + 2 * kS + 1);  // the writer's clock has entered the next slot
  EXPECT_EQ(h.summary(kT0 + 2 * kS - 1).counts.count, 1u);
}

// The real-time cycle calls add(); entering and clearing slots must not allocate.
TEST(RecentHistogram, AddNeverAllocatesAcrossSlots) {
  RecentHistogram h;
  h.add(1'000, kT0);
  const auto before = imufuse::test::allocation_count();
  for (int i = 0; i < 3000; ++i) h.add(1'000 + i, kT0 + std::int64_t{i} * 10'000'000);  // 30 s: every slot cleared 3 times
  EXPECT_EQ(imufuse::test::allocation_count(), before);
  EXPECT_EQ(h.summary(kT0 + 30 * kS).counts.count, 800u);  // at a slot boundary: the last 8 s of them
}
