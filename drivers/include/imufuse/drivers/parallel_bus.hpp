// The lockstep form of RegisterBus: one transaction on every selected bus at
// once, with a result per bus. For the bit-bang engine "at once" means on the
// same clock edges; for /dev/i2c-N it means worker threads released together.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "imufuse/drivers/bus_status.hpp"

// The array's capacity in sensors: 8 on the host, as the fusion core's
// (fusion/types.hpp); CMake passes the one value to both.
#ifndef IMUFUSE_MAX_SENSORS
#define IMUFUSE_MAX_SENSORS 8
#endif

namespace imufuse::drivers {

// A bus per sensor at most: a bus with no sensor on it is of no use to an
// array. The firmware builds for its four (drivers/lpc1768/CMakeLists.txt).
inline constexpr std::size_t kMaxBuses = IMUFUSE_MAX_SENSORS;
// Longest burst any backend must carry: the SMBus I2C-block limit, and more than
// the 14-byte MPU sample.
inline constexpr std::size_t kMaxBurst = 32;

class ParallelBus {
 public:
  virtual ~ParallelBus() = default;

  virtual std::size_t bus_count() const = 0;

  // values[b] is written on bus b; results[b] reports it. Buses not in `mask`
  // are left alone and reported inactive. values and results hold bus_count().
  virtual void write_register(std::uint32_t mask, std::uint8_t address, std::uint8_t reg,
                              std::span<const std::uint8_t> values, std::span<Transfer> results) = 0;

  // Reads `length` bytes on every bus in `mask`; bus b's bytes land in
  // out[b*length ... b*length+length-1]. out holds bus_count()*length bytes.
  virtual void read_registers(std::uint32_t mask, std::uint8_t address, std::uint8_t reg,
                              std::size_t length, std::span<std::uint8_t> out,
                              std::span<Transfer> results) = 0;
};

// Largest minus smallest start time over the buses whose transfer succeeded:
// the inter-sensor skew of one parallel transaction.
inline std::uint64_t start_skew_ns(std::span<const Transfer> results) {
  std::uint64_t lo = ~0ULL, hi = 0;
  for (const auto& r : results) {
    if (!r.ok()) continue;
    if (r.t_start_ns < lo) lo = r.t_start_ns;
    if (r.t_start_ns > hi) hi = r.t_start_ns;
  }
  return hi >= lo ? hi - lo : 0;
}

}  // namespace imufuse::drivers
