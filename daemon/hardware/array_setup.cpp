#include "array_setup.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "imufuse/drivers/mpu_registers.hpp"

namespace imufuse::hardware {
namespace {

namespace drv = imufuse::drivers;

std::string hex2(unsigned v) {
  char b[8];
  std::snprintf(b, sizeof b, "0x%02X", v & 0xFFU);
  return b;
}

}  // namespace

drv::MpuModel model_hint(const config::SensorConfig& s) {
  if (s.model != "auto") {
    if (const auto m = drv::parse_mpu_model(s.model.c_str())) return *m;
  }
  return s.magnetometer ? drv::MpuModel::mpu9150 : drv::MpuModel::mpu6050;
}

drv::GyroRange gyro_range(double dps) {
  if (dps <= 250) return drv::GyroRange::dps250;
  if (dps <= 500) return drv::GyroRange::dps500;
  if (dps <= 1000) return drv::GyroRange::dps1000;
  return drv::GyroRange::dps2000;
}

drv::AccelRange accel_range(double g) {
  if (g <= 2) return drv::AccelRange::g2;
  if (g <= 4) return drv::AccelRange::g4;
  if (g <= 8) return drv::AccelRange::g8;
  return drv::AccelRange::g16;
}

std::array<drv::SensorSpec, drv::SensorArray::kMaxSensors> sensor_specs(const config::DaemonConfig& c) {
  // Sample-rate divider: the fastest output rate the divider gives that is
  // not slower than the loop, so every cycle reads a new sample.
  const auto k = std::clamp<long>(static_cast<long>(std::floor(drv::mpu::kInternalRateHz / c.rate_hz)), 1, 256);
  drv::MpuSettings base;
  base.frozen_samples = static_cast<std::uint16_t>(c.frozen_samples);
  base.sample_rate_hz = static_cast<std::uint32_t>(std::ceil(static_cast<double>(drv::mpu::kInternalRateHz) / k));

  std::array<drv::SensorSpec, drv::SensorArray::kMaxSensors> specs{};
  for (std::size_t i = 0; i < std::min(c.sensors.size(), specs.size()); ++i) {
    const auto& s = c.sensors[i];
    drv::SensorSpec& spec = specs[i];
    spec.bus = static_cast<std::size_t>(s.bus);
    spec.address = static_cast<std::uint8_t>(s.address);
    spec.hint = model_hint(s);
    spec.settings = base;
    spec.settings.dlpf_cfg = static_cast<std::uint8_t>(s.dlpf);
    spec.settings.gyro_range = gyro_range(s.gyro_range_dps);
    spec.settings.accel_range = accel_range(s.accel_range_g);
    spec.settings.magnetometer = s.magnetometer;
  }
  return specs;
}

std::string sensor_label(const config::SensorConfig& s, std::size_t i, const std::string& bus_name) {
  std::string bus = "bus " + std::to_string(s.bus);
  if (!bus_name.empty()) bus += " = " + bus_name;
  return "sensor[" + std::to_string(i) + "] (" + bus + ", address " + hex2(s.address) + ")";
}

std::string sensor_problem(const drv::SensorArray& a, std::size_t i, const std::string& model) {
  const drv::MpuDriver& d = a.driver(i);
  const drv::MpuCounters& c = d.counters();
  if (d.running()) {
    // An explicit model must be what WHO_AM_I says (the 0x68 parts cannot be
    // told apart, so any of 6000/6050/9150 matches those).
    const auto wanted = drv::parse_mpu_model(model.c_str());
    if (model == "auto" || !wanted || d.model() == a.spec(i).hint) return "";
    return "WHO_AM_I " + hex2(d.who_am_i()) + " is an " + drv::mpu_model_info(d.model()).name + ", but sensor[" +
           std::to_string(i) + "].model is " + model + " (or set it to auto)";
  }
  switch (d.failure()) {
    case drv::MpuFailure::wrong_who_am_i:
      return "answers, but WHO_AM_I is " + hex2(d.who_am_i()) + ", not an MPU-60x0/9150/6500/9250/9255";
    case drv::MpuFailure::config_rejected:
      return "configuration does not read back (" + std::to_string(c.register_mismatch) + " register mismatches)";
    case drv::MpuFailure::no_answer: {
      const drv::BusStatus st = a.last_failure(i);
      if (st == drv::BusStatus::nack) {
        std::string why = "no answer (" + std::to_string(c.nack) + " transfers NACKed";
        if (c.bad_transfer > c.nack) why += ", " + std::to_string(c.bad_transfer - c.nack) + " more failed";
        return why + ")";
      }
      return "no answer (" + std::to_string(c.bad_transfer) + " transfers failed, last " + drv::bus_status_name(st) +
             (st == drv::BusStatus::busy ? ": SCL or SDA held low; pull-ups?" : "") + ")";
    }
    case drv::MpuFailure::none: break;
  }
  return std::string("did not come up within 3 s (state ") + drv::mpu_state_name(d.state()) + ")";
}

}  // namespace imufuse::hardware
