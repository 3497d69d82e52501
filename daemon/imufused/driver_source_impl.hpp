// DriverSource's state, private to its two source files: driver_source.cpp
// (bring-up, read cycle, counters) and driver_buses.cpp (opening the gpio,
// i2cdev or sim-wire backend the drivers run on). Not for anyone else.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "device_claim.hpp"
#include "driver_source.hpp"
#include "imufuse/drivers/bitbang_bus.hpp"
#include "imufuse/drivers/gpiod_line_port.hpp"
#include "imufuse/drivers/i2c_dev_bus.hpp"
#include "imufuse/drivers/i2c_dev_parallel_bus.hpp"
#include "imufuse/drivers/mpu_driver.hpp"
#include "imufuse/drivers/sensor_array.hpp"
#include "imufuse/drivers/sim/sim_i2c_device.hpp"
#include "imufuse/drivers/sim/sim_mpu.hpp"
#include "imufuse/drivers/sim/sim_wire_port.hpp"

namespace imufuse::daemon {

// Named, not anonymous, because both source files share them.
namespace driver_source_detail {

inline constexpr std::uint64_t kMs = 1000000ULL;

// Configuration errors leave start() as one-line std::runtime_errors.
[[noreturn]] void fail(const std::string& message);
drivers::MpuModel model_hint(const config::SensorConfig& s);

}  // namespace driver_source_detail

struct DriverSource::Impl {
  explicit Impl(const config::DaemonConfig& c, const SimWireOptions& o) : cfg(c), sim(o) {}

  config::DaemonConfig cfg;
  SimWireOptions sim;

  // Backends. Declared before the drivers that refer to them, so they are
  // destroyed after them.
  std::unique_ptr<drivers::GpiodLinePort> gpio_port;
  std::unique_ptr<drivers::BitBangBus<drivers::GpiodLinePort>> gpio_bus;
  std::vector<DeviceClaim> adapter_claims;  // one per adapter, held while we run
  std::vector<std::unique_ptr<drivers::I2cDevBus>> adapters;
  std::unique_ptr<drivers::I2cDevParallelBus> i2c_bus;
  std::vector<std::unique_ptr<drivers::sim::SimMpu>> sim_mpus;  // per sensor
  // Held by the base so the multi-device type stays with the code that builds it.
  std::vector<std::unique_ptr<drivers::sim::SimI2cDevice>> sim_shared;
  std::unique_ptr<drivers::sim::SimWirePort> wire_port;
  std::unique_ptr<drivers::BitBangBus<drivers::sim::SimWirePort>> wire_bus;
  drivers::ParallelBus* bus = nullptr;
  std::vector<std::string> bus_names;

  std::optional<drivers::SensorArray> array;  // sensor i of the config is its sensor i
  std::vector<SensorInfo> info;

  // Cycle state: fixed sizes, nothing allocated after start().
  bool started = false;
  bool use_int = false;
  std::array<drivers::MpuSample, fusion::kMaxSensors> samples{};
  // Each sensor's counters, published after every cycle for the I/O thread.
  std::array<std::array<std::atomic<std::uint64_t>, drivers::kMpuCounterFields.size()>, fusion::kMaxSensors> counters{};
  std::uint64_t period_ns = 5 * driver_source_detail::kMs;
  std::array<std::uint64_t, fusion::kMaxSensors> int_stamps{};
  std::array<std::uint64_t, fusion::kMaxSensors> int_latest{};
  std::atomic<bool> interrupted{false};
  // sim-wire: config faults (Dead -> NACK, Stuck -> frozen data) and when they start.
  std::vector<fusion::Fault> wire_faults;
  std::vector<bool> wire_fault_done;
  std::uint64_t t0_ns = 0;

  // --- time (driver_source.cpp) -------------------------------------------
  void catch_up_virtual();
  void settle_virtual() const;
  std::uint64_t now();
  void sleep_until(std::uint64_t t);

  // --- backends (driver_buses.cpp) ----------------------------------------
  // Each opens its backend, sets bus and bus_names, and returns the number of
  // buses; a bad setting or an adapter that cannot be opened fail()s.
  std::size_t open_backend();
  std::size_t open_gpio();
  std::size_t open_i2cdev();
  std::size_t open_sim_wire();

  // --- start-up (driver_source.cpp) ---------------------------------------
  void build_array();
  void bring_up();
  void check_sensors();
  void publish_counters();
  std::string sensor_label(std::size_t i) const;

  // --- cycle (driver_source.cpp) ------------------------------------------
  std::uint64_t wait_data_ready(std::uint32_t needed);
  void apply_wire_faults(std::uint64_t now_ns);
};

}  // namespace imufuse::daemon
