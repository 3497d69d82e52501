#include "acquisition_source.hpp"
#include "array_setup.hpp"
#include "imufuse/drivers/mpu_sample.hpp"

namespace imufuse::daemon {
namespace {

// "MPU-9150" -> "mpu9150": the kernel IIO `name` of the inv_mpu6050 driver.
std::string model_name(drivers::MpuModel m) {
  std::string s;
  for (const char* p = drivers::mpu_model_info(m).name; *p; ++p) {
    if (*p != '-') s += static_cast<char>(*p >= 'A' && *p <= 'Z' ? *p - 'A' + 'a' : *p);
  }
  return s;
}

}  // namespace

SensorInfo make_sensor_info(const config::SensorConfig& s, drivers::MpuModel model, const std::string& bus) {
  const drivers::MpuScale scale =
      drivers::make_mpu_scale(model, hardware::gyro_range(s.gyro_range_dps), hardware::accel_range(s.accel_range_g));
  SensorInfo info;
  info.model = model_name(model);
  info.bus = bus;
  info.address = s.address;
  info.gyro_scale = scale.gyro_rad_s_per_lsb;
  info.accel_scale = scale.accel_m_s2_per_lsb;
  info.temp_scale = scale.temp_c_per_lsb;
  // IIO: degC = (raw + offset) * scale, so offset = offset_c / scale.
  info.temp_offset = scale.temp_offset_c / scale.temp_c_per_lsb;
  return info;
}

}  // namespace imufuse::daemon
