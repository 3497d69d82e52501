// The token bucket of the command and accept limits: a full burst at first, then the rate.
#include <gtest/gtest.h>

#include "token_bucket.hpp"

using imufuse::daemon::TokenBucket;

namespace {

constexpr std::int64_t kMs = 1000000;

int handled_until_empty(TokenBucket& b, std::int64_t now) {
  int n = 0;
  while (b.available(now)) {
    b.spend();
    ++n;
  }
  return n;
}

}  // namespace

TEST(TokenBucket, AFullBurstThenOneCommandPerInterval) {
  TokenBucket b(1000, 32);  // 1 ms per command
  EXPECT_EQ(handled_until_empty(b, 5 * kMs), 32);
  EXPECT_FALSE(b.available(5 * kMs + kMs / 2));
  EXPECT_EQ(b.wait(5 * kMs + kMs / 2).count(), kMs / 2);
  EXPECT_TRUE(b.available(6 * kMs));
  b.spend();
  EXPECT_EQ(handled_until_empty(b, 16 * kMs), 10);
}

TEST(TokenBucket, IdleTimeRefillsNoMoreThanTheBurst) {
  TokenBucket b(1000, 32);
  EXPECT_EQ(handled_until_empty(b, 0), 32);
  EXPECT_EQ(handled_until_empty(b, 3600000 * kMs), 32);  // an hour idle
}

TEST(TokenBucket, AvailableSpendsNothingAndTimeGoingBackwardsAddsNothing) {
  TokenBucket b(100, 1);  // 10 ms per command
  EXPECT_TRUE(b.available(50 * kMs));
  EXPECT_TRUE(b.available(50 * kMs));
  b.spend();
  EXPECT_FALSE(b.available(40 * kMs));
  EXPECT_FALSE(b.available(59 * kMs));
  EXPECT_EQ(b.wait(59 * kMs).count(), kMs);
  EXPECT_TRUE(b.available(60 * kMs));
}

TEST(TokenBucket, SustainedRateOverASecondIsTheRate) {
  TokenBucket b(1000, 32);
  int n = 0;
  for (std::int64_t t = 0; t <= 1000 * kMs; t += kMs / 4) n += handled_until_empty(b, t);
  EXPECT_EQ(n, 32 + 1000);
}
