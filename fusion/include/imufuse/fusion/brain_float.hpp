// A float kept in 16 bits: the top half of its IEEE 754 bit pattern (sign,
// the whole 8-bit exponent, 7 mantissa bits), rounded to nearest even. For
// values that are only ever looked back at, like the health model's history
// of residuals: 0.4 % steps at any magnitude, no range to clamp, and on a
// Cortex-M3 without an FPU a conversion is a few integer instructions where
// a fixed-point scale would cost two soft-float calls. Same storage on every
// build, so the host and the firmware keep the same history.
#pragma once

#include <bit>
#include <cstdint>

namespace imufuse::fusion {

class BrainFloat {
 public:
  BrainFloat() = default;
  explicit BrainFloat(float v) : bits_(round(std::bit_cast<std::uint32_t>(v))) {}
  explicit operator float() const { return std::bit_cast<float>(static_cast<std::uint32_t>(bits_) << 16); }
  std::uint16_t bits() const { return bits_; }

 private:
  static std::uint16_t round(std::uint32_t u) {
    // A NaN keeps a mantissa bit of its own, so that rounding cannot make it
    // an infinity.
    if ((u & 0x7fffffffU) > 0x7f800000U) return static_cast<std::uint16_t>((u >> 16) | 0x40U);
    return static_cast<std::uint16_t>((u + 0x7fffU + ((u >> 16) & 1U)) >> 16);
  }
  std::uint16_t bits_ = 0;
};

}  // namespace imufuse::fusion
