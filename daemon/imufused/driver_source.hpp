// The hardware-backed acquisition source (SPEC §3, §4): an adapter from the
// sensor-array engine of imufuse_drivers, on the buses hardware::ArrayBackend
// opens (gpio, i2cdev or sim-wire), to the daemon's AcquisitionSource. The
// engine does bring-up, the lockstep cycle, re-initialisation and the
// counters; this adds the data-ready wait on INT lines, SI samples for the
// pipeline, and counters another thread may read.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>

#include "acquisition_source.hpp"
#include "array_backend.hpp"

namespace imufuse::drivers {
class MpuDriver;
struct MpuSample;
namespace sim {
class SimMpu;
class SimWirePort;
}  // namespace sim
}  // namespace imufuse::drivers

namespace imufuse::daemon {

// What sits on the simulated buses of sim-wire (tests and benchmarks).
using hardware::SimWireOptions;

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
