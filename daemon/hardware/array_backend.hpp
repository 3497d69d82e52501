// The buses a sensor array runs on, opened from imufused.conf's
// [acquisition]:
//   gpio      lockstep bit-banged I2C on libgpiod lines,
//   i2cdev    /dev/i2c-N adapters read in parallel (one worker per adapter),
//   sim-wire  simulated MPUs on simulated wires, driven by the same bit-bang
//             engine, so the whole hardware path runs with no hardware;
//   sim       (probe only) the register-level simulator, one MPU a bus.
// The daemon's DriverSource and `imufuse probe` open their hardware here, so
// a setting means the same in both and fails with the same words, naming its
// config key. It is also the engine's clock (now(), sleep_until()).
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "daemon_config.hpp"
#include "device_claim.hpp"
#include "imufuse/drivers/bitbang_bus.hpp"
#include "imufuse/drivers/gpiod_line_port.hpp"
#include "imufuse/drivers/i2c_dev_bus.hpp"
#include "imufuse/drivers/i2c_dev_parallel_bus.hpp"
#include "imufuse/drivers/sim/fault_schedule.hpp"
#include "imufuse/drivers/sim/sim_arrays.hpp"
#include "imufuse/drivers/sim/sim_wire_clock.hpp"
#include "imufuse/drivers/sim/virtual_clock.hpp"

namespace imufuse::hardware {

// What sits on the simulated buses (tests, benchmarks and probe; the daemon
// takes the defaults: one simulated MPU per configured sensor, paced).
struct SimWireOptions {
  std::uint32_t empty_buses = 0;  // bit b: nothing is wired to bus b, so nothing answers there
  bool shared_scl = false;        // one SCL line for every bus, as on the reference board
  double clock_hz = 400000;       // bit-bang target
  bool paced = true;              // virtual time kept level with CLOCK_MONOTONIC (false: probe)
  // Called for every sensor's simulated part before bring-up (fault injection).
  std::function<void(drivers::sim::SimMpu&, int sensor)> before_bring_up;
};

class ArrayBackend {
 public:
  // Opens the backend of `c` (check_acquisition() must have passed). Throws
  // std::runtime_error "KEY: message" for what the hardware refuses.
  explicit ArrayBackend(const config::DaemonConfig& c, const SimWireOptions& sim = {});
  ArrayBackend(const ArrayBackend&) = delete;
  ArrayBackend& operator=(const ArrayBackend&) = delete;

  drivers::ParallelBus& bus() { return *bus_; }
  std::size_t bus_count() const { return names_.size(); }
  // "gpiochip0:sda=27,scl=17", "/dev/i2c-1", "sim-wire2".
  const std::string& bus_name(std::size_t b) const { return names_[b]; }
  // One line on the whole backend, for probe.
  const std::string& description() const { return description_; }

  // The engine's clock: CLOCK_MONOTONIC on hardware; the simulators' own.
  std::uint64_t now();
  void sleep_until(std::uint64_t t);
  // sim-wire, paced: lets real time catch up with the bus time just spent.
  void settle();

  // sim-wire's acquisition.sim.faults: their times count from start_faults(),
  // and apply_faults() sets those due by now.
  void start_faults(std::uint64_t t0_ns);
  void apply_faults(std::uint64_t now_ns);

  // What only some backends have; nullptr elsewhere.
  drivers::GpiodLinePort* gpio_port() { return gpio_port_.get(); }
  drivers::I2cDevParallelBus* i2c() { return i2c_.get(); }
  drivers::sim::SimWirePort* wire_port() { return wire_ ? &wire_->port() : nullptr; }
  // The simulated part of sensor i (sim-wire), or on bus i (sim).
  drivers::sim::SimMpu* sim_mpu(std::size_t i);
  const drivers::BitBangStats* bitbang_stats() const;
  std::uint64_t port_calls() const;

 private:
  void open_gpio(const config::DaemonConfig& c);
  void open_i2cdev(const config::DaemonConfig& c);
  void open_sim_wire(const config::DaemonConfig& c, const SimWireOptions& sim);
  void open_sim(const config::DaemonConfig& c);

  std::unique_ptr<drivers::GpiodLinePort> gpio_port_;
  std::unique_ptr<drivers::BitBangBus<drivers::GpiodLinePort>> gpio_;
  std::vector<DeviceClaim> claims_;  // one per adapter, held while we run
  std::vector<std::unique_ptr<drivers::I2cDevBus>> adapters_;
  std::unique_ptr<drivers::I2cDevParallelBus> i2c_;
  std::unique_ptr<drivers::sim::SimWireArray> wire_;
  std::optional<drivers::sim::SimWireClock> wire_clock_;
  drivers::sim::FaultSchedule faults_;
  std::unique_ptr<drivers::sim::SimRegisterArray> registers_;
  drivers::sim::VirtualClock virtual_clock_;
  drivers::ParallelBus* bus_ = nullptr;
  std::vector<std::string> names_;
  std::string description_;
};

}  // namespace imufuse::hardware
