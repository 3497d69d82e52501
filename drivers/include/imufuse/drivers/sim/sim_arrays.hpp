// Ready-made simulated sensor arrays: N simulated MPUs, one per bus, behind
// either simulator. What `imufuse probe --backend sim|sim-wire`, the tests and
// the benchmark all start from.
#pragma once

#include <array>
#include <memory>

#include "imufuse/drivers/bitbang_bus.hpp"
#include "imufuse/drivers/bus_lane.hpp"
#include "imufuse/drivers/sim/sim_mpu.hpp"
#include "imufuse/drivers/sim/sim_register_bus.hpp"
#include "imufuse/drivers/sim/sim_wire_port.hpp"

namespace imufuse::drivers::sim {

// Register level: each MPU behind its SimRegisterBus, the buses taken in turn.
class SimRegisterArray {
 public:
  SimRegisterArray(std::size_t buses, MpuModel model);

  std::size_t size() const { return count_; }
  SimMpu& mpu(std::size_t b) { return *mpus_[b]; }
  ParallelBus& bus() { return *array_; }

 private:
  std::size_t count_;
  std::array<std::unique_ptr<SimMpu>, kMaxBuses> mpus_{};
  std::array<std::unique_ptr<SimRegisterBus>, kMaxBuses> buses_{};
  std::unique_ptr<SequentialBusArray> array_;
};

// Wire level: the MPUs as I2C slaves on the simulated lines, driven by the
// lockstep bit-bang engine in virtual time.
class SimWireArray {
 public:
  SimWireArray(std::size_t buses, MpuModel model, bool shared_scl, const BitBangTiming& timing);

  std::size_t size() const { return count_; }
  SimMpu& mpu(std::size_t b) { return *mpus_[b]; }
  SimWirePort& port() { return *port_; }
  BitBangBus<SimWirePort>& bus() { return *bus_; }
  std::uint32_t all() const { return (1U << count_) - 1U; }

  // Virtual time: the array is SensorArray::bring_up's Clock.
  std::uint64_t now() const { return port_->now_ns(); }
  std::uint64_t sleep_until(std::uint64_t t) {
    port_->wait_until_ns(t);
    return port_->now_ns();
  }

 private:
  std::size_t count_;
  std::array<std::unique_ptr<SimMpu>, kMaxBuses> mpus_{};
  std::unique_ptr<SimWirePort> port_;
  std::unique_ptr<BitBangBus<SimWirePort>> bus_;
};

}  // namespace imufuse::drivers::sim
