// What the guest tests of the whole daemon share: the installed binaries, a
// shell command's output, the i2c adapters a stub module made, and an MPU
// register image to preload into them.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace imufuse::vmtest {

// /imufuse/bin/<name> in the guest (IMUFUSE_BIN_DIR).
std::string guest_binary(const std::string& name);

// Runs `command` through /bin/sh; its stdout, and its exit status in `status`.
std::string run_output(const std::string& command, int* status = nullptr);

// /dev/i2c-N of every adapter whose sysfs name starts with `name_prefix`, in
// the order of the number after the prefix ("imufuse-i2c-stub 0", "... 1").
std::vector<std::string> adapters_named(const std::string& name_prefix);

// One MPU's data registers ACCEL_XOUT_H (0x3B) .. GYRO_ZOUT_L (0x48) as
// counts: accel xyz, temperature, gyro xyz, big-endian on the wire.
struct MpuCounts {
  std::array<std::int16_t, 3> accel{};
  std::int16_t temp = 0;
  std::array<std::int16_t, 3> gyro{};
  std::array<std::uint8_t, 14> bytes() const;
};

// Plain I2C writes through /dev/i2c-N (I2C_RDWR): `values` from register `reg`.
// Throws std::runtime_error naming the adapter on failure.
void i2c_write_registers(const std::string& dev, std::uint8_t address, std::uint8_t reg,
                         const std::vector<std::uint8_t>& values);

}  // namespace imufuse::vmtest
