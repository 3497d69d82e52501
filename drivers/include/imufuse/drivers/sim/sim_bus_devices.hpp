// Several simulated parts on one simulated bus (an MPU at 0x68 and one at
// 0x69), told apart by their addresses as on a real bus. The wire-level
// faults of the bus itself (bus_busy, stretch_ns) are those of the first part.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "imufuse/drivers/sim/sim_i2c_device.hpp"

namespace imufuse::drivers::sim {

class SimBusDevices final : public SimI2cDevice {
 public:
  static constexpr std::size_t kMaxDevices = 8;

  // Parts past kMaxDevices are not connected.
  void add(SimI2cDevice* d) {
    if (n_ < devices_.size()) devices_[n_++] = d;
  }
  bool select(std::uint8_t address, bool read) override {
    current_ = nullptr;
    for (std::size_t i = 0; i < n_; ++i) {
      if (devices_[i]->select(address, read) && !current_) current_ = devices_[i];
    }
    return current_ != nullptr;
  }
  bool write(std::uint8_t byte) override { return current_ && current_->write(byte); }
  std::uint8_t read() override { return current_ ? current_->read() : 0xFF; }
  void stop() override {
    for (std::size_t i = 0; i < n_; ++i) devices_[i]->stop();
    current_ = nullptr;
  }
  SimFaults& faults() override { return devices_[0]->faults(); }

 private:
  std::array<SimI2cDevice*, kMaxDevices> devices_{};
  std::size_t n_ = 0;
  SimI2cDevice* current_ = nullptr;
};

}  // namespace imufuse::drivers::sim
