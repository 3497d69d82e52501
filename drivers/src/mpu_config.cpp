#include "imufuse/drivers/mpu_config.hpp"

#include <algorithm>

#include "imufuse/drivers/mpu_registers.hpp"

namespace imufuse::drivers {

MpuConfigTable::MpuConfigTable(MpuModel model, const MpuSettings& s) {
  using namespace mpu;
  const auto& info = mpu_model_info(model);
  const std::uint32_t rate = std::clamp<std::uint32_t>(s.sample_rate_hz, 4, kInternalRateHz);
  const auto div = static_cast<std::uint8_t>(std::clamp<std::uint32_t>((kInternalRateHz + rate / 2) / rate, 1, 256) - 1);
  divider_ = div;
  // DLPF 0 and 7 switch the gyro to 8 kHz, which the divider maths above
  // does not describe; keep to 1..6.
  const auto dlpf = static_cast<std::uint8_t>(std::clamp<int>(s.dlpf_cfg, 1, 6));

  // The clock source first: the gyro PLL is the stable one (PS §4.28).
  add(reg::PWR_MGMT_1, bit::CLKSEL_PLL_GYRO_X);
  add(reg::PWR_MGMT_2, 0x00);  // every axis on
  add(reg::SMPLRT_DIV, div);
  add(reg::CONFIG, dlpf, 0x07);  // FSYNC bits left alone
  add(reg::GYRO_CONFIG, static_cast<std::uint8_t>(static_cast<unsigned>(s.gyro_range) << bit::FS_SEL_SHIFT), 0x18);
  add(reg::ACCEL_CONFIG, static_cast<std::uint8_t>(static_cast<unsigned>(s.accel_range) << bit::FS_SEL_SHIFT), 0x18);
  if (info.has_accel_config2) add(reg::ACCEL_CONFIG2, dlpf, 0x0F);
  // The magnetometer is reachable only with the aux master off and the bypass on.
  const bool bypass = s.magnetometer && info.has_ak8975;
  add(reg::USER_CTRL, 0x00, bit::I2C_MST_EN);
  add(reg::INT_PIN_CFG, static_cast<std::uint8_t>(bit::INT_RD_CLEAR | (bypass ? bit::I2C_BYPASS_EN : 0)));
  add(reg::INT_ENABLE, bit::DATA_RDY_EN);
}

void MpuConfigTable::add(std::uint8_t reg, std::uint8_t value, std::uint8_t mask) {
  entries_[size_++] = RegisterSetting{reg, value, mask};
}

}  // namespace imufuse::drivers
