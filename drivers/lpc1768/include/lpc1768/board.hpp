// The board: where the sensors are wired and how fast everything runs. One
// table for the pins, so a different wiring is one edit here.
#pragma once

#include <cstdint>

#include "lpc1768/fio_line_port.hpp"

namespace lpc1768::board {

inline constexpr std::uint32_t kCrystalHz = 12000000;
inline constexpr std::uint32_t kCpuHz = 100000000;  // PLL0: 12 MHz x 2 x 25 / 2 = 300 MHz, / 3
inline constexpr std::uint32_t kUartBaud = 921600;  // 460800 is the fallback for long cables
inline constexpr std::uint32_t kDefaultRateHz = 200;

// The four I2C buses on port 2 (mbed pins p26..p22): SCL on P2.0, shared, and
// SDA of bus b on P2.(b + 1). External 2.2 kOhm pull-ups to 3.3 V.
inline constexpr unsigned kI2cPort = 2;
inline FioPins i2c_pins() {
  FioPins p;
  p.buses = 4;
  p.shared_scl = true;
  p.scl[0] = 0;
  p.sda = {1, 2, 3, 4};
  return p;
}

}  // namespace lpc1768::board
