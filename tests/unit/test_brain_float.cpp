#include "imufuse/fusion/brain_float.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

using imufuse::fusion::BrainFloat;

namespace {
float through(float v) { return static_cast<float>(BrainFloat(v)); }
}  // namespace

TEST(BrainFloat, KeepsWhatSevenMantissaBitsHoldExactly) {
  for (float v : {0.0f, -0.0f, 1.0f, -2.0f, 0.5f, 1.5f, 1.9921875f, 0x1.fcp127f, 0x1p-126f, -0x1.8p-100f, -0.0078125f})
    EXPECT_EQ(through(v), v) << v;
  EXPECT_TRUE(std::signbit(through(-0.0f)));
}

TEST(BrainFloat, RoundsToTheNearestStepWithin0Point4PercentAtAnyMagnitude) {
  double worst = 0;
  for (float v = 1e-30f; v < 1e30f; v *= 1.0137f) {
    for (float s : {v, -v}) {
      const double r = std::abs((static_cast<double>(through(s)) - s) / s);
      worst = std::max(worst, r);
    }
  }
  EXPECT_LE(worst, 1.0 / 256 + 1e-9);  // half a step of 2^-7
  EXPECT_GT(worst, 1.0 / 512);         // and not better: it is 16 bits
}

TEST(BrainFloat, TiesGoToTheEvenStep) {
  // 1 + 2^-8 lies halfway between 1 and 1 + 2^-7: the even one is 1.
  EXPECT_EQ(through(1.0f + 1.0f / 256), 1.0f);
  // 1 + 3 * 2^-8 lies halfway between 1 + 2^-7 (odd) and 1 + 2^-6 (even).
  EXPECT_EQ(through(1.0f + 3.0f / 256), 1.0f + 1.0f / 64);
  // Just above a half step rounds up.
  EXPECT_EQ(through(std::nextafter(1.0f + 1.0f / 256, 2.0f)), 1.0f + 1.0f / 128);
}

TEST(BrainFloat, InfinitiesStayAndANaNStaysANaN) {
  const float inf = std::numeric_limits<float>::infinity();
  EXPECT_EQ(through(inf), inf);
  EXPECT_EQ(through(-inf), -inf);
  EXPECT_TRUE(std::isnan(through(std::numeric_limits<float>::quiet_NaN())));
  // A NaN whose payload is all in the low bits is not turned into infinity.
  EXPECT_TRUE(std::isnan(through(std::bit_cast<float>(0x7f800001U))));
  // The largest float rounds up to infinity, as IEEE rounding does.
  EXPECT_EQ(through(std::numeric_limits<float>::max()), inf);
}
