// The MPU configuration as data: a table of (register, value, verify mask)
// built from the user's settings, applied in order, read back and verified,
// and re-checked one entry at a time while running (PX4 style: every read
// cycle, or at MpuSettings::recheck_hz).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "imufuse/drivers/mpu_model.hpp"
#include "imufuse/drivers/mpu_sample.hpp"

namespace imufuse::drivers {

struct MpuSettings {
  std::uint32_t sample_rate_hz = 200;   // 1 kHz / (1 + SMPLRT_DIV), 4 Hz .. 1 kHz
  std::uint8_t dlpf_cfg = 3;            // CONFIG DLPF_CFG 1..6 (3: ~44 Hz gyro on the 6050)
  GyroRange gyro_range = GyroRange::dps2000;
  AccelRange accel_range = AccelRange::g4;
  bool magnetometer = false;            // MPU-9150: open the bypass and read the AK8975
  // Identical 14-byte bursts in a row that mean the part stopped sampling
  // (asleep after a silent reset, or hung): the driver resets it. A whole
  // frozen sample is the driver's to see: a live part's noise makes even two
  // in a row rare. 0 turns it off (then the fusion's stuck_samples applies).
  std::uint16_t frozen_samples = 4;
  // Table entries re-checked a second while running (PX4's InvenSense
  // drivers check one every 100 ms); 0 checks one every read cycle. A
  // re-check is a transaction of its own: on the firmware's bit-banged bus
  // 38 bit times, 95 us of each 5 ms tick at 200 Hz.
  std::uint16_t recheck_hz = 0;
};

struct RegisterSetting {
  std::uint8_t reg;
  std::uint8_t value;
  std::uint8_t verify_mask;  // bits that must read back as written
};

class MpuConfigTable {
 public:
  static constexpr std::size_t kCapacity = 12;

  MpuConfigTable() = default;
  MpuConfigTable(MpuModel model, const MpuSettings& settings);

  std::span<const RegisterSetting> entries() const { return {entries_.data(), size_}; }
  std::size_t size() const { return size_; }
  const RegisterSetting& operator[](std::size_t i) const { return entries_[i]; }

  // The achieved output rate (the divider rounds) and its period: the
  // internal 1 kHz divided by 1 + SMPLRT_DIV.
  double sample_rate_hz() const { return 1000.0 / (1 + divider_); }
  std::uint64_t period_ns() const { return (1 + std::uint64_t{divider_}) * 1000000U; }

 private:
  void add(std::uint8_t reg, std::uint8_t value, std::uint8_t mask = 0xFF);

  std::array<RegisterSetting, kCapacity> entries_{};
  std::uint8_t size_ = 0;
  std::uint8_t divider_ = 0;  // SMPLRT_DIV
};

}  // namespace imufuse::drivers
