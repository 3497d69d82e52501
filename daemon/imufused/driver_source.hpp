// The hardware-backed acquisition sources (SPEC §3, §4): the MPU driver of
// imufuse_drivers behind the daemon's AcquisitionSource, on
//   gpio      lockstep bit-banged I2C on libgpiod lines,
//   i2cdev    /dev/i2c-N adapters read in parallel (one worker per adapter),
//   sim-wire  the wire-level simulated port driven by the same bit-bang
//             engine, so the daemon runs the whole hardware path with no
//             hardware.
//
// Sensors that share an address form one lockstep group (normally all of
// them: one MPU at 0x68 per bus); each group is read with one parallel
// 14-byte burst per cycle, plus the drivers' one-entry configuration
// re-check. A second sensor on a bus (AD0 high, 0x69) is a second group.
//
// sim-wire runs its virtual clock in step with real time: the virtual clock
// is set to CLOCK_MONOTONIC before every transaction, and read() (and the
// bring-up) then sleeps until real time has caught up with the bus time the
// transaction took in virtual time. So a sim-wire read takes as long as the
// same read on real lines (about 0.4 ms for a 4-bus burst at 400 kHz), and
// its timestamps are CLOCK_MONOTONIC values, comparable with everything else
// in the daemon and never in the future.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>

#include "acquisition_source.hpp"

namespace imufuse::drivers {
class MpuDriver;
struct MpuSample;
namespace sim {
class SimMpu;
class SimWirePort;
}  // namespace sim
}  // namespace imufuse::drivers

namespace imufuse::daemon {

// What sits on the simulated buses of sim-wire (tests and benchmarks; the
// daemon uses the defaults: one simulated MPU per configured sensor).
struct SimWireOptions {
  std::uint32_t empty_buses = 0;  // bit b: nothing is wired to bus b, so nothing answers there
  bool shared_scl = false;        // one SCL line for every bus, as on the reference board
  double clock_hz = 400000;       // bit-bang target
  // Called for every sensor's simulated part before bring-up (fault injection).
  std::function<void(drivers::sim::SimMpu&, int sensor)> before_bring_up;
};

class DriverSource final : public AcquisitionSource {
 public:
  explicit DriverSource(const config::DaemonConfig& config, const SimWireOptions& sim = {});
  ~DriverSource() override;
  DriverSource(const DriverSource&) = delete;
  DriverSource& operator=(const DriverSource&) = delete;

  void start() override;
  bool read(fusion::ArraySample& out, std::int64_t& start_ns, std::int64_t& end_ns) override;
  void interrupt() override;
  const std::vector<SensorInfo>& sensors() const override;
  drivers::MpuCounters counters(int sensor) const override;
  const char* name() const override;
  bool paces_itself() const override;
  void follow_acquisition_priority(int priority) override;

  // Not thread-safe; for tests and diagnostics from the reading thread.
  // The driver of sensor i (after start()), its last sample, and the
  // largest start-time spread of the last cycle's bursts.
  const drivers::MpuDriver* driver(int sensor) const;
  const drivers::MpuSample* last_sample(int sensor) const;
  std::uint64_t last_skew_ns() const;

  // sim-wire only, nullptr otherwise or before start(): the simulated part of
  // sensor i and the simulated lines, for fault injection.
  drivers::sim::SimMpu* sim_mpu(int sensor);
  drivers::sim::SimWirePort* sim_port();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The source for backend gpio, i2cdev or sim-wire (throws std::invalid_argument
// for any other). Nothing is opened until start().
std::unique_ptr<AcquisitionSource> make_driver_source(const config::DaemonConfig& config);

}  // namespace imufuse::daemon
