// Samples with every awkward value the codecs must carry (the largest seq,
// a denormal, a missing channel, a dead sensor), shared by the JSON and the
// binary-frame tests.
#pragma once

#include <gtest/gtest.h>

#include <cmath>

#include "protocol_codec.hpp"

namespace imufuse::codec::test {

using imufuse::fusion::ArraySample;
using imufuse::fusion::FusedSample;

inline FusedSample make_fused() {
  FusedSample s;
  s.seq = 18446744073709551000ull;
  s.t_ns = 1234567890123456789;
  s.gyro = {0.1, -1.0 / 3.0, 1e-300};
  s.accel = {-9.80665, 6.02214076e23, 0.0};
  s.temp = 36.6;
  s.used = 0xb;
  s.valid = 0x3f;
  return s;
}

inline ArraySample make_raw() {
  ArraySample a;
  a.t_ns = 1234567890123456789;
  a.n_sensors = 3;
  for (int i = 0; i < 3; ++i) {
    auto& s = a.sensor[i];
    s.gyro = {0.01 * i, -0.02 * i, 1.0 / (i + 3)};
    s.accel = {0.5 + i, -0.25, 9.81 + i / 7.0};
    s.temp = 30.0 + i;
    s.temp_valid = true;
    s.valid = 0x3f;
  }
  a.sensor[1].valid = 0x3f & ~0x12;  // gyro y and accel y missing
  a.sensor[2].temp_valid = false;
  a.sensor[2].valid = 0;  // dead sensor
  return a;
}

// Equal, or both NaN.
inline void expect_same(double want, double got) {
  if (std::isnan(want))
    EXPECT_TRUE(std::isnan(got));
  else
    EXPECT_EQ(want, got);
}

}  // namespace imufuse::codec::test
