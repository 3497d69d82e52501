#include "imufuse/fusion/inverse_sqrt.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>

using imufuse::fusion::inverse_sqrt;

namespace {

// How many floats apart y is from the exact 1/sqrt(x) (in double, which is
// exact enough to round from), in ulps of the correctly rounded result.
double ulps_off(float x) {
  const double exact = 1.0 / std::sqrt(static_cast<double>(x));
  const float y = inverse_sqrt(x);
  const float rounded = static_cast<float>(exact);
  const double ulp = static_cast<double>(std::nextafter(rounded, std::numeric_limits<float>::infinity())) - rounded;
  return std::abs(static_cast<double>(y) - exact) / ulp;
}

}  // namespace

// [1, 4) is every mantissa with an even and an odd exponent: the integer
// path sees nothing else (other exponents only shift the result's).
TEST(InverseSqrt, EveryFloatFromOneToFourIsWithinOneUlp) {
  double worst = 0;
  std::uint64_t exact = 0, n = 0;
  for (std::uint32_t bits = std::bit_cast<std::uint32_t>(1.0f); bits < std::bit_cast<std::uint32_t>(4.0f); ++bits) {
    const float x = std::bit_cast<float>(bits);
    const double off = ulps_off(x);
    worst = std::max(worst, off);
    exact += inverse_sqrt(x) == static_cast<float>(1.0 / std::sqrt(static_cast<double>(x)));
    ++n;
  }
  EXPECT_EQ(n, 1U << 24);
  EXPECT_LT(worst, 1.0);
  EXPECT_GT(static_cast<double>(exact) / static_cast<double>(n), 0.99);  // almost always the rounded value itself
}

TEST(InverseSqrt, EveryExponentOfANormalFloat) {
  for (std::uint32_t biased = 1; biased < 255; ++biased) {
    for (std::uint32_t mantissa : {0U, 1U, 0x2A5A5AU, 0x400000U, 0x7FFFFEU, 0x7FFFFFU}) {
      const float x = std::bit_cast<float>(biased << 23 | mantissa);
      EXPECT_LT(ulps_off(x), 1.0) << x;
    }
  }
  EXPECT_EQ(inverse_sqrt(4.0f), 0.5f);
  EXPECT_EQ(inverse_sqrt(0.25f), 2.0f);
  EXPECT_EQ(inverse_sqrt(1.0f), 1.0f);
  EXPECT_EQ(inverse_sqrt(0x1p-126f), 0x1p63f);
}

TEST(InverseSqrt, WhatTheIntegerPathDoesNotTakeIsTheLibrarys) {
  EXPECT_EQ(inverse_sqrt(0.0f), std::numeric_limits<float>::infinity());
  EXPECT_EQ(inverse_sqrt(std::numeric_limits<float>::infinity()), 0.0f);
  EXPECT_TRUE(std::isnan(inverse_sqrt(-1.0f)));
  EXPECT_TRUE(std::isnan(inverse_sqrt(std::numeric_limits<float>::quiet_NaN())));
  const float tiny = std::numeric_limits<float>::denorm_min() * 12345;
  EXPECT_EQ(inverse_sqrt(tiny), 1 / std::sqrt(tiny));
  EXPECT_EQ(inverse_sqrt(4.0), 0.5);  // double: the library's
}
