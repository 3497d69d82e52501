#include "imufuse/drivers/bus_lane.hpp"

#include <algorithm>

namespace imufuse::drivers {

Transfer BusLane::write_register(std::uint8_t address, std::uint8_t reg, std::uint8_t value) {
  std::array<std::uint8_t, kMaxBuses> values{};
  std::array<Transfer, kMaxBuses> results{};
  values[index_] = value;
  const std::size_t n = bus_.bus_count();
  bus_.write_register(1U << index_, address, reg, std::span(values.data(), n), std::span(results.data(), n));
  return note(results[index_]);
}

Transfer BusLane::read_registers(std::uint8_t address, std::uint8_t reg, std::span<std::uint8_t> out) {
  const std::size_t n = bus_.bus_count();
  if (out.size() > kMaxBurst) return note(Transfer{BusStatus::io_error, 0, 0});
  std::array<std::uint8_t, kMaxBuses * kMaxBurst> buffer{};
  std::array<Transfer, kMaxBuses> results{};
  bus_.read_registers(1U << index_, address, reg, out.size(), std::span(buffer.data(), n * out.size()),
                      std::span(results.data(), n));
  std::copy_n(buffer.begin() + static_cast<std::ptrdiff_t>(index_ * out.size()), out.size(), out.begin());
  return note(results[index_]);
}

SequentialBusArray::SequentialBusArray(std::span<RegisterBus* const> buses)
    : count_(std::min(buses.size(), kMaxBuses)) {
  std::copy_n(buses.begin(), count_, buses_.begin());
}

void SequentialBusArray::write_register(std::uint32_t mask, std::uint8_t address, std::uint8_t reg,
                                        std::span<const std::uint8_t> values,
                                        std::span<Transfer> results) {
  for (std::size_t b = 0; b < count_; ++b) {
    results[b] = (mask >> b & 1U) ? buses_[b]->write_register(address, reg, values[b]) : Transfer{};
  }
}

void SequentialBusArray::read_registers(std::uint32_t mask, std::uint8_t address, std::uint8_t reg,
                                        std::size_t length, std::span<std::uint8_t> out,
                                        std::span<Transfer> results) {
  for (std::size_t b = 0; b < count_; ++b) {
    results[b] = (mask >> b & 1U) ? buses_[b]->read_registers(address, reg, out.subspan(b * length, length))
                                  : Transfer{};
  }
}

}  // namespace imufuse::drivers
