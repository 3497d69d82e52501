// Plain data shared by every stage of the pipeline. Fixed sizes only: these
// structs cross the real-time hand-off and live on the microcontroller.
#pragma once

#include <array>
#include <cstdint>
#include <limits>

#include "imufuse/fusion/real.hpp"

namespace imufuse::fusion {

// The array's capacity: 8 on the host. The firmware builds the cores for its
// four sensors (IMUFUSE_MAX_SENSORS=4, drivers/lpc1768/CMakeLists.txt) to fit
// the LPC1768's RAM; the drivers' SensorArray takes the same value.
#ifndef IMUFUSE_MAX_SENSORS
#define IMUFUSE_MAX_SENSORS 8
#endif
inline constexpr int kMaxSensors = IMUFUSE_MAX_SENSORS;
inline constexpr int kAxes = 3;
// Six independent channels: gyro x, y, z then accel x, y, z.
inline constexpr int kChannels = 6;

enum class SensorType : std::uint8_t { Gyro = 0, Accel = 1 };

constexpr int channel_index(SensorType type, int axis) {
  return static_cast<int>(type) * kAxes + axis;
}

using Vec3 = std::array<Real, 3>;

// Bit c of a channel mask is channel c (channel_index order).
inline constexpr std::uint8_t kAllChannels = 0x3f;
inline constexpr std::uint8_t kGyroChannels = 0x07;
inline constexpr std::uint8_t kAccelChannels = 0x38;

inline constexpr Real kNaN = std::numeric_limits<Real>::quiet_NaN();

// One physical sensor's measurement in SI units (rad/s, m/s^2, degC).
// A channel whose bit is clear in `valid` carries no measurement this sample
// (dead sensor, NACK, empty CSV cell); its value is ignored.
struct SensorSample {
  Vec3 gyro{};
  Vec3 accel{};
  Real temp = kNaN;
  std::uint8_t valid = 0;   // channel mask
  bool temp_valid = false;
  // The magnetic field, tesla, when the sensor has a magnetometer and it gave
  // a measurement this sample. Carried through, never fused.
  bool mag_valid = false;
  Vec3 mag{};

  Real channel(int c) const { return c < kAxes ? gyro[c] : accel[c - kAxes]; }
  Real& channel(int c) { return c < kAxes ? gyro[c] : accel[c - kAxes]; }
  bool has(int c) const { return (valid >> c) & 1u; }
};

// All sensors of the array at one sampling instant.
struct ArraySample {
  std::int64_t t_ns = 0;  // CLOCK_MONOTONIC (or simulated) time of the sample
  int n_sensors = 0;
  std::array<SensorSample, kMaxSensors> sensor{};
};

// The virtual IMU's output for one sample.
struct FusedSample {
  std::int64_t t_ns = 0;
  std::uint64_t seq = 0;
  Vec3 gyro{};
  Vec3 accel{};
  Real temp = kNaN;
  // Bit i set when sensor i contributed to at least one channel.
  std::uint32_t used = 0;
  // Per channel: which sensors contributed.
  std::array<std::uint32_t, kChannels> used_per_channel{};
  // Channels with an output this sample (no valid sensor -> bit clear).
  std::uint8_t valid = 0;
  // Per channel, the output's error variance as the filter models it
  // (SteadyStateFilter::posterior_variance), SI units squared; NaN for a
  // channel without an output.
  std::array<Real, kChannels> variance{kNaN, kNaN, kNaN, kNaN, kNaN, kNaN};

  Real channel(int c) const { return c < kAxes ? gyro[c] : accel[c - kAxes]; }
  Real& channel(int c) { return c < kAxes ? gyro[c] : accel[c - kAxes]; }
};

}  // namespace imufuse::fusion
