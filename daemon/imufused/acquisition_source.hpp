// Where the real-time cycle gets its samples: a small table of operations in
// the chrony style, so the simulator, the lockstep bit-bang engine and
// /dev/i2c-N plug in alike.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "daemon_config.hpp"
#include "imufuse/drivers/mpu_counters.hpp"
#include "imufuse/drivers/mpu_model.hpp"
#include "imufuse/fusion/types.hpp"

namespace imufuse::daemon {

struct SensorInfo {
  std::string model = "unknown";     // "mpu9150", ...
  std::string bus;                   // "sim0", "/dev/i2c-1", "gpiochip0:sda=3"
  unsigned address = 0x68;
  double gyro_scale = 0;             // rad/s per LSB
  double accel_scale = 0;            // m/s^2 per LSB
  double temp_scale = 0;             // degC per LSB
  double temp_offset = 0;            // LSB, IIO convention: (raw + offset) * scale
  // An MPU-9150's AK8975 found at start(): tesla per count on each axis (the
  // MPU's axes, its sensitivity adjustment in). Empty: no magnetometer.
  std::optional<std::array<double, 3>> magn_scale;
};

// What the config and the part found say of a sensor, with the datasheet
// scales of its model and configured ranges; `bus` names where it is.
SensorInfo make_sensor_info(const config::SensorConfig& s, drivers::MpuModel model, const std::string& bus);

class AcquisitionSource {
 public:
  virtual ~AcquisitionSource() = default;

  // Start-up, not real-time: open, probe, configure. Throws std::runtime_error
  // with a message naming the bus and the config key on failure.
  virtual void start() = 0;

  // Real-time: one sample of every sensor, SI units, timestamps of the bus
  // transaction. No allocation, no exceptions; sensors that failed have their
  // valid bits clear. Returns false when the whole read failed.
  virtual bool read(fusion::ArraySample& out, std::int64_t& start_ns, std::int64_t& end_ns) = 0;

  // True when read() itself waits for the sensors' data-ready edges: the
  // cycle then follows the sensors' clock instead of sleeping on its timer.
  virtual bool paces_itself() const { return false; }

  // Called once, from the acquisition thread, after it was granted SCHED_FIFO
  // at `priority`. A source whose read() waits on threads of its own (the
  // i2cdev backend's per-adapter workers) gives them the same priority, so
  // the cycle never waits behind what it outranks. Warns, never throws.
  virtual void follow_acquisition_priority(int /*priority*/) {}

  // A source that fuses on the device (the serial backend with
  // acquisition.serial.fusion = "firmware"): real-time, after the daemon's
  // pipeline has run on the last read()'s raw samples, replaces the fused
  // values and `used` in `out` with the device's for the same sample and
  // returns true. False, and `out` untouched, for the others.
  virtual bool device_fused(fusion::FusedSample& /*out*/) { return false; }
  // Real-time: the daemon's filter was retuned (`set`); a device that fuses
  // follows. Never fails: what the device answers is counted by the source.
  virtual void retune(fusion::SensorType /*type*/, fusion::FilterTuning /*tuning*/) {}

  // Called from another thread at shutdown: a read() that hangs on a wedged
  // bus must give up soon after.
  virtual void interrupt() {}

  virtual const std::vector<SensorInfo>& sensors() const = 0;
  // Snapshot for status; may be called from another thread (the source keeps
  // its counters in atomics or returns a copy made at a safe point).
  virtual drivers::MpuCounters counters(int sensor) const = 0;
  virtual const char* name() const = 0;
  // A link between the sensors and the daemon (the serial backend's UART):
  // its counters by name, for STATUS. Empty for the others.
  virtual std::vector<std::pair<const char*, std::uint64_t>> link_counters() const { return {}; }
};

// Builds the source for `config.backend`. Throws std::runtime_error when the
// backend is not available in this build.
std::unique_ptr<AcquisitionSource> make_source(const config::DaemonConfig& config);

}  // namespace imufuse::daemon
