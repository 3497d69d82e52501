// From imufused.conf to the sensor-array engine and back to words: the specs
// of the configured sensors, and why a sensor did not come up, said the same
// way by the daemon and by `imufuse probe`.
#pragma once

#include <array>
#include <cstddef>
#include <string>

#include "daemon_config.hpp"
#include "imufuse/drivers/sensor_array.hpp"

namespace imufuse::hardware {

// The configured part, or for "auto" the one WHO_AM_I 0x68 is taken for: a
// 6050, or a 9150 when its magnetometer is asked for. Other WHO_AM_I values
// name their part whatever the hint.
drivers::MpuModel model_hint(const config::SensorConfig& s);

drivers::GyroRange gyro_range(double dps);
drivers::AccelRange accel_range(double g);

// Sensor i of the config as specs[i]: bus, address, hint, ranges, DLPF, the
// sample-rate divider for acquisition.rate and frozen_samples. Use the
// first c.sensors.size() entries.
std::array<drivers::SensorSpec, drivers::SensorArray::kMaxSensors> sensor_specs(const config::DaemonConfig& c);

// "sensor[1] (bus 1 = /dev/i2c-2, address 0x68)"; bus_name may be empty.
std::string sensor_label(const config::SensorConfig& s, std::size_t i, const std::string& bus_name);

// Why sensor i is not fit to run, or "" when it is: it did not come up, or it
// is not the model its config names. `model` is sensor i's model setting
// ("auto" accepts any part).
std::string sensor_problem(const drivers::SensorArray& a, std::size_t i, const std::string& model = "auto");

}  // namespace imufuse::hardware
