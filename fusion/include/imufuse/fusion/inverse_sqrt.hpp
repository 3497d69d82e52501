// 1 / sqrt(x), for the health model's motion term, which needs one for
// every sensor and channel of an array that moves. In double (every host
// build) it is the C library's. In float it is computed here with integer
// arithmetic: on the firmware's Cortex-M3, which has no FPU, newlib's sqrtf
// is a bit-by-bit loop (about 310 instructions) and the division after it
// another 140 or so; this is a few dozen (README, "a fused sample on the M3").
// Within one ulp of the exact value for every normal positive float
// (tests/unit/test_inverse_sqrt.cpp checks every float in [1, 4), which
// holds every mantissa of both exponent parities); zero, subnormals,
// infinities and NaN go to the library.
#pragma once

#include <array>
#include <bit>
#include <cmath>
#include <cstdint>

namespace imufuse::fusion {

inline double inverse_sqrt(double x) { return 1 / std::sqrt(x); }

inline float inverse_sqrt(float x) {
  const std::uint32_t bits = std::bit_cast<std::uint32_t>(x);
  const std::uint32_t biased = bits >> 23;  // the sign bit makes a negative x >= 256
  if (biased == 0 || biased >= 255) return 1 / std::sqrt(x);
  // x = M 2^E with E even and M in [1, 4): M in Q30, so 1/sqrt(x) =
  // M^-1/2 2^(-E/2), and M^-1/2 in (0.5, 1] is found in Q31.
  const int e = static_cast<int>(biased) - 127;
  const std::uint32_t mantissa = (bits & 0x7FFFFFU) | 0x800000U;  // Q23, [1, 2)
  const bool odd = (e & 1) != 0;
  const std::uint32_t m = odd ? mantissa << 8 : mantissa << 7;
  const int half_e = odd ? (e - 1) / 2 : e / 2;
  // A first guess per quarter of [1, 4): (a b)^-1/4 for the quarter [a, b),
  // within 6 %. Newton's step y (3 - M y^2) / 2 squares the error (times
  // 1.5) and comes at the root from below: 6e-2, 5e-3, 4e-5, 2e-9.
  static constexpr std::array<std::uint32_t, 12> kGuess = {
      0x790e0fa1U, 0x6d62ae66U, 0x648f803fU, 0x5d9506efU, 0x57e22661U, 0x531d6fbfU,
      0x4f0c548eU, 0x4b86a7ebU, 0x486fcd4fU, 0x45b2c315U, 0x433fb779U, 0x410a7e70U};
  std::uint32_t y = kGuess[(m >> 28) - 4];
  for (int step = 0; step < 3; ++step) {
    const auto y2 = static_cast<std::uint32_t>((std::uint64_t{y} * y) >> 31);   // Q31
    const auto my2 = static_cast<std::uint32_t>((std::uint64_t{m} * y2) >> 31);  // Q30, below 3
    y = static_cast<std::uint32_t>((std::uint64_t{y} * (3U * (1U << 30) - my2)) >> 31);
  }
  // y in Q31 is (0.5, 1]: 23 bits below its leading one, rounded to nearest.
  int exponent = 127 - half_e - 1;
  std::uint32_t out = (y + (1U << 6)) >> 7;  // Q24: 2y, with the leading one at bit 23
  if (out >= (1U << 24)) {                   // rounded up to 2 (y = 1)
    out >>= 1;
    ++exponent;
  }
  return std::bit_cast<float>((static_cast<std::uint32_t>(exponent) << 23) | (out & 0x7FFFFFU));
}

}  // namespace imufuse::fusion
