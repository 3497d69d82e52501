// The acquisition section's checks across keys: each backend's own settings,
// the sensors against the buses the backend has, and the simulated faults
// against the sensors. The loader runs them on every file, and whatever
// builds a DaemonConfig in code (probe's --backend, the tests) runs them
// through check_acquisition(), so each rule lives here once, under its key.
#include <cstdio>
#include <string>

#include "daemon_config.hpp"
#include "imufuse/drivers/mpu_registers.hpp"
#include "imufuse/drivers/parallel_bus.hpp"

namespace imufuse::config {
namespace {

class Checker {
 public:
  explicit Checker(const DaemonConfig& c) : c_(c) {}

  // FILE:LINE:COLUMN of `key` when the config came from a file, else its source.
  std::string where(const std::string& key) const {
    const auto at = c_.positions.find(key);
    return at != c_.positions.end() ? at->second : c_.source;
  }
  [[noreturn]] void fail(const std::string& key, const std::string& msg) const {
    throw ConfigError(where(key) + ": " + key + ": " + msg);
  }

 private:
  const DaemonConfig& c_;
};

std::string count(std::size_t n, const char* noun) {
  return std::to_string(n) + " " + noun + (n == 1 ? "" : "s");
}

std::string hex2(unsigned v) {
  char b[8];
  std::snprintf(b, sizeof b, "0x%02x", v & 0xFFU);
  return b;
}

bool has_mpu_bus(Backend b) { return b != Backend::Sim; }

void check_backend(const DaemonConfig& c, const Checker& k) {
  const std::size_t max = drivers::kMaxBuses;
  if (has_mpu_bus(c.backend) && c.rate_hz > drivers::mpu::kInternalRateHz) {
    char r[32];
    std::snprintf(r, sizeof r, "%g", c.rate_hz);
    k.fail("acquisition.rate", std::string(r) + " Hz; the MPU outputs at most 1000 Hz");
  }
  if (c.data_ready == "int" && c.backend != Backend::Gpio)
    k.fail("acquisition.data_ready", std::string("\"int\" is not available with the ") + backend_name(c.backend) +
                                         " backend (no INT lines); use \"timer\"");
  const GpioConfig& g = c.gpio;
  // The gpio table must make sense whichever backend runs: it is the board's wiring.
  if ((c.backend == Backend::Gpio || !g.sda.empty()) && g.scl.size() != 1 && g.scl.size() != g.sda.size())
    k.fail("acquisition.gpio.scl", "give one shared SCL line or one per SDA line (" + std::to_string(g.sda.size()) + ")");
  if (c.backend == Backend::Gpio) {
    if (g.sda.empty()) k.fail("acquisition.gpio.sda", "no SDA lines given (one per bus)");
    if (g.sda.size() > max) k.fail("acquisition.gpio.sda", std::to_string(g.sda.size()) + " lines, at most 8 buses");
    if (c.data_ready == "int" && g.int_lines.size() != c.sensors.size())
      k.fail("acquisition.gpio.int", "data_ready = \"int\" needs one INT line per sensor (" +
                                         count(c.sensors.size(), "sensor") + ", " +
                                         count(g.int_lines.size(), "line") + ")");
  }
  if (c.backend == Backend::Serial) {
    if (c.serial.baud != 921600 && c.serial.baud != 460800)
      k.fail("acquisition.serial.baud", std::to_string(c.serial.baud) + ": the firmware runs at 921600 or 460800");
    char r[32];
    std::snprintf(r, sizeof r, "%g", c.rate_hz);
    const auto hz = static_cast<long>(c.rate_hz);
    if (c.rate_hz < 4 || c.rate_hz > 500 || hz != c.rate_hz || 1000 % hz != 0)
      k.fail("acquisition.rate", std::string(r) + " Hz; the firmware samples at 1000/k Hz from 4 to 500 (4, 5, 8, "
                                                  "10, 20, 25, 40, 50, 100, 125, 200, 250, 500)");
    // Whole frames (127 bytes with the fused block, 10 bits a byte) within
    // 70 % of the link, so the UART drains between ticks.
    if (c.serial.fusion == SerialConfig::Fusion::Firmware) {
      // The firmware has one filter, the Kalman filter, tuned by bandwidth.
      if (c.fusion.method != fusion::Method::Kf)
        k.fail("acquisition.serial.fusion", "\"firmware\" runs the firmware's Kalman filter: fusion.method must be \"kf\"");
      if (c.fusion.gyro.by != fusion::FilterTuning::By::Bandwidth ||
          c.fusion.accel.by != fusion::FilterTuning::By::Bandwidth)
        k.fail("acquisition.serial.fusion", "\"firmware\" tunes the firmware's filters by bandwidth: use "
                                             "fusion.gyro_bandwidth and fusion.accel_bandwidth, not a process noise");
    }
    if (c.rate_hz * 127 * 10 > 0.7 * c.serial.baud)
      k.fail("acquisition.rate", std::string(r) + " Hz is more than " + std::to_string(c.serial.baud) +
                                     " baud carries (at most " +
                                     std::to_string(static_cast<long>(0.7 * c.serial.baud / 1270)) + " Hz)");
  }
  if (c.backend == Backend::I2cDev) {
    if (c.i2c_buses.empty()) k.fail("acquisition.i2cdev.buses", "no adapters given (e.g. [\"/dev/i2c-1\"])");
    if (c.i2c_buses.size() > max)
      k.fail("acquisition.i2cdev.buses", std::to_string(c.i2c_buses.size()) + " adapters, at most 8");
  }
}

// Each sensor on a bus the backend has, and no two on one address of a bus.
void check_sensors(const DaemonConfig& c, const Checker& k) {
  if (c.sensors.empty())
    k.fail("sensor", std::string("no [[sensor]] tables: the ") + backend_name(c.backend) + " backend needs at least one");
  if (c.sensors.size() > static_cast<std::size_t>(fusion::kMaxSensors))
    k.fail("sensor", std::to_string(c.sensors.size()) + " sensors, at most " + std::to_string(fusion::kMaxSensors));
  std::size_t buses = drivers::kMaxBuses;  // the simulators have a bus for every sensor
  std::string what = std::string("the ") + backend_name(c.backend) + " backend has 8 buses";
  if (c.backend == Backend::Gpio) {
    buses = c.gpio.sda.size();
    what = "acquisition.gpio.sda has " + count(buses, "line");
  } else if (c.backend == Backend::I2cDev) {
    buses = c.i2c_buses.size();
    what = "acquisition.i2cdev.buses lists " + std::to_string(buses);
  } else if (c.backend == Backend::Serial) {
    buses = 4;
    what = "the firmware reads 4 buses";
  }
  for (std::size_t i = 0; i < c.sensors.size(); ++i) {
    const std::string key = "sensor[" + std::to_string(i) + "].bus";
    const SensorConfig& s = c.sensors[i];
    if (s.bus < 0 || (has_mpu_bus(c.backend) && static_cast<std::size_t>(s.bus) >= buses))
      k.fail(key, std::to_string(s.bus) + ", but " + what +
                      (buses ? " (buses 0.." + std::to_string(buses - 1) + ")" : ": give one per bus"));
    if (c.backend == Backend::Serial) {
      // The firmware sets its parts up itself: the daemon only decodes.
      const std::string p = "sensor[" + std::to_string(i) + "].";
      if (s.address != 0x68) k.fail(p + "address", "the firmware reads its sensors at 0x68");
      if (s.gyro_range_dps != 2000) k.fail(p + "gyro_range_dps", "the firmware configures +-2000 deg/s");
      if (s.accel_range_g != 4) k.fail(p + "accel_range_g", "the firmware configures +-4 g");
      if (s.dlpf != 3) k.fail(p + "dlpf", "the firmware configures DLPF_CFG 3");
    }
    if (s.address < 0x08 || s.address > 0x77)
      k.fail("sensor[" + std::to_string(i) + "].address", hex2(s.address) + " is not a 7-bit device address");
    for (std::size_t j = 0; j < i; ++j) {
      if (c.sensors[j].bus == s.bus && c.sensors[j].address == s.address)
        k.fail(key, std::to_string(s.bus) + " with address " + hex2(s.address) + " is also sensor[" +
                        std::to_string(j) + "]'s");
      // Each MPU-9150's AK8975 answers at 0x0C once the MPU's bypass is on.
      if (s.magnetometer && c.sensors[j].magnetometer && c.sensors[j].bus == s.bus)
        k.fail("sensor[" + std::to_string(i) + "].magnetometer",
               "sensor[" + std::to_string(j) + "] on bus " + std::to_string(s.bus) +
                   " has its magnetometer on too: both AK8975 would answer at 0x0C; turn one off");
    }
  }
}

void check_faults(const DaemonConfig& c, const Checker& k) {
  for (std::size_t i = 0; i < c.sim.faults.size(); ++i) {
    const fusion::Fault& f = c.sim.faults[i];
    const std::string key = "acquisition.sim.faults[" + std::to_string(i) + "]";
    auto fail = [&](const std::string& msg) { throw ConfigError(k.where(key) + ": acquisition.sim.faults: " + msg); };
    if (c.backend != Backend::Sim && c.backend != Backend::SimWire) fail("only the sim and sim-wire backends simulate faults");
    if (f.sensor < 0 || f.sensor >= static_cast<int>(c.sensors.size()))
      fail("sensor " + std::to_string(f.sensor) + " does not exist (sensors 0.." + std::to_string(c.sensors.size() - 1) +
           ")");
    if (c.backend == Backend::SimWire && f.kind != fusion::Fault::Kind::Dead && f.kind != fusion::Fault::Kind::Stuck)
      fail("the sim-wire backend simulates dead and stuck sensors on the wire; bias, step, ramp and noise "
           "need the sim backend");
  }
}

}  // namespace

void check_acquisition(const DaemonConfig& c) {
  const Checker k(c);
  // The sensors first: a sensor on a bus the backend lacks is better told at
  // the sensor's own line.
  check_sensors(c, k);
  check_backend(c, k);
  check_faults(c, k);
}

}  // namespace imufuse::config
