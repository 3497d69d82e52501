// Ready-made simulated sensor arrays: N simulated MPUs, one per bus, behind
// either simulator. What `imufuse probe --backend sim|sim-wire`, the tests and
// the benchmark all start from.
#pragma once

#include <array>
#include <memory>
#include <span>

#include "imufuse/drivers/bitbang_bus.hpp"
#include "imufuse/drivers/bus_lane.hpp"
#include "imufuse/drivers/sim/sim_bus_devices.hpp"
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

// One simulated part of a SimWireArray.
struct SimPart {
  std::size_t bus = 0;
  std::uint8_t address = 0x68;
  MpuModel model = MpuModel::mpu6050;
  std::uint32_t seed = 1;  // distinct noise: parts that agree to the LSB would look stuck
  bool wired = true;       // false: the part exists but nothing on its bus answers
};

// One part at 0x68 on each of `buses` buses, each with its own noise: what
// the first SimWireArray constructor builds, for a caller to change first.
std::array<SimPart, kMaxBuses> one_part_per_bus(std::size_t buses, MpuModel model);

// Wire level: the MPUs as I2C slaves on the simulated lines, driven by the
// lockstep bit-bang engine in virtual time.
class SimWireArray {
 public:
  // One part at 0x68 on each bus.
  SimWireArray(std::size_t buses, MpuModel model, bool shared_scl, const BitBangTiming& timing);
  // `parts` on `buses` buses; several on one bus are told apart by address.
  SimWireArray(std::span<const SimPart> parts, std::size_t buses, bool shared_scl, const BitBangTiming& timing);

  // Parts, in the order given (one a bus for the first constructor).
  std::size_t size() const { return count_; }
  SimMpu& mpu(std::size_t i) { return *mpus_[i]; }
  SimWirePort& port() { return *port_; }
  BitBangBus<SimWirePort>& bus() { return *bus_; }
  std::size_t bus_count() const { return buses_; }
  std::uint32_t all() const { return (1U << buses_) - 1U; }  // every bus

  // Virtual time: the array is SensorArray::bring_up's Clock.
  std::uint64_t now() const { return port_->now_ns(); }
  std::uint64_t sleep_until(std::uint64_t t) {
    port_->wait_until_ns(t);
    return port_->now_ns();
  }

 private:
  std::size_t count_ = 0;
  std::size_t buses_ = 0;
  std::array<std::unique_ptr<SimMpu>, SimBusDevices::kMaxDevices> mpus_{};
  std::array<std::unique_ptr<SimBusDevices>, kMaxBuses> shared_{};
  std::unique_ptr<SimWirePort> port_;
  std::unique_ptr<BitBangBus<SimWirePort>> bus_;
};

}  // namespace imufuse::drivers::sim
