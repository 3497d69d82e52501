// One bus of a ParallelBus seen as a RegisterBus, so a driver can be
// initialised on its own bus while its siblings are read in lockstep later.
// It remembers how its last failed transfer failed, so a sensor that does not
// come up can say why.
#pragma once

#include <array>

#include "imufuse/drivers/parallel_bus.hpp"
#include "imufuse/drivers/register_bus.hpp"

namespace imufuse::drivers {

class BusLane final : public RegisterBus {
 public:
  BusLane(ParallelBus& bus, std::size_t index) : bus_(bus), index_(index) {}

  Transfer write_register(std::uint8_t address, std::uint8_t reg, std::uint8_t value) override;
  Transfer read_registers(std::uint8_t address, std::uint8_t reg, std::span<std::uint8_t> out) override;

  std::size_t index() const { return index_; }
  BusStatus last_failure() const { return last_failure_; }

 private:
  Transfer note(Transfer t) {
    if (!t.ok()) last_failure_ = t.status;
    return t;
  }

  ParallelBus& bus_;
  std::size_t index_;
  BusStatus last_failure_ = BusStatus::ok;
};

// The converse: N independent RegisterBus objects driven one after the other.
// Not lockstep; used for the register-level simulator, whose "bus" costs nothing.
class SequentialBusArray final : public ParallelBus {
 public:
  explicit SequentialBusArray(std::span<RegisterBus* const> buses);

  std::size_t bus_count() const override { return count_; }
  void write_register(std::uint32_t mask, std::uint8_t address, std::uint8_t reg,
                      std::span<const std::uint8_t> values, std::span<Transfer> results) override;
  void read_registers(std::uint32_t mask, std::uint8_t address, std::uint8_t reg, std::size_t length,
                      std::span<std::uint8_t> out, std::span<Transfer> results) override;

 private:
  std::array<RegisterBus*, kMaxBuses> buses_{};
  std::size_t count_ = 0;
};

}  // namespace imufuse::drivers
