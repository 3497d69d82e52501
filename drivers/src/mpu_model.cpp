#include "imufuse/drivers/mpu_model.hpp"

#include <cstddef>
#include <cstring>

#include "imufuse/drivers/mpu_registers.hpp"

namespace imufuse::drivers {

namespace {

// Temperature: MPU-6000/6050 PS rev 3.4 §6.4 and MPU-9150 PS §6.4 (340 LSB/°C,
// 36.53 °C offset); MPU-6500/9250 register map §4.22 (333.87 LSB/°C, 21 °C at
// raw 0, RoomTemp_Offset 0).
constexpr MpuModelInfo kModels[] = {
    {MpuModel::mpu6000, "MPU-6000", mpu::who_am_i::MPU6050, 0x40, false, false, 340.0, 36.53},
    {MpuModel::mpu6050, "MPU-6050", mpu::who_am_i::MPU6050, 0x40, false, false, 340.0, 36.53},
    {MpuModel::mpu9150, "MPU-9150", mpu::who_am_i::MPU6050, 0x40, false, true, 340.0, 36.53},
    {MpuModel::mpu6500, "MPU-6500", mpu::who_am_i::MPU6500, 0x01, true, false, 333.87, 21.0},
    {MpuModel::mpu9250, "MPU-9250", mpu::who_am_i::MPU9250, 0x01, true, false, 333.87, 21.0},
    {MpuModel::mpu9255, "MPU-9255", mpu::who_am_i::MPU9255, 0x01, true, false, 333.87, 21.0},
};

}  // namespace

const MpuModelInfo& mpu_model_info(MpuModel model) { return kModels[static_cast<int>(model)]; }

std::optional<MpuModel> mpu_model_from_who_am_i(std::uint8_t who_am_i, MpuModel hint) {
  if (who_am_i == mpu::who_am_i::MPU6050) {
    if (hint == MpuModel::mpu6000 || hint == MpuModel::mpu6050 || hint == MpuModel::mpu9150) return hint;
    return MpuModel::mpu6050;
  }
  for (const auto& m : kModels) {
    if (m.who_am_i == who_am_i) return m.model;
  }
  return std::nullopt;
}

std::optional<MpuModel> parse_mpu_model(const char* text) {
  // Lower case without '-' and '_', in a fixed buffer: the firmware has no heap.
  char s[16];
  std::size_t n = 0;
  for (const char* p = text; *p; ++p) {
    if (*p == '-' || *p == '_') continue;
    if (n + 1 >= sizeof s) return std::nullopt;
    s[n++] = static_cast<char>(*p >= 'A' && *p <= 'Z' ? *p - 'A' + 'a' : *p);
  }
  s[n] = '\0';
  const char* digits = std::strncmp(s, "mpu", 3) == 0 ? s + 3 : s;
  for (const auto& m : kModels) {
    if (std::strcmp(digits, m.name + 4) == 0) return m.model;  // skip "MPU-"
  }
  return std::nullopt;
}

}  // namespace imufuse::drivers
