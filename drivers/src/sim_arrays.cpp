#include "imufuse/drivers/sim/sim_arrays.hpp"

#include <algorithm>

namespace imufuse::drivers::sim {

SimRegisterArray::SimRegisterArray(std::size_t buses, MpuModel model) : count_(std::min(buses, kMaxBuses)) {
  std::array<RegisterBus*, kMaxBuses> ptrs{};
  for (std::size_t b = 0; b < count_; ++b) {
    // Distinct noise seeds: four sensors that agree to the LSB would look stuck.
    mpus_[b] = std::make_unique<SimMpu>(model, 0x68, static_cast<std::uint32_t>(b + 1));
    buses_[b] = std::make_unique<SimRegisterBus>(*mpus_[b]);
    ptrs[b] = buses_[b].get();
  }
  array_ = std::make_unique<SequentialBusArray>(std::span(ptrs.data(), count_));
}

std::array<SimPart, kMaxBuses> one_part_per_bus(std::size_t buses, MpuModel model) {
  std::array<SimPart, kMaxBuses> parts{};
  for (std::size_t b = 0; b < std::min(buses, kMaxBuses); ++b) {
    parts[b].bus = b;
    parts[b].model = model;
    parts[b].seed = static_cast<std::uint32_t>(b + 1);
  }
  return parts;
}

SimWireArray::SimWireArray(std::size_t buses, MpuModel model, bool shared_scl, const BitBangTiming& timing)
    : SimWireArray(std::span(one_part_per_bus(buses, model).data(), std::min(buses, kMaxBuses)), buses, shared_scl,
                   timing) {}

SimWireArray::SimWireArray(std::span<const SimPart> parts, std::size_t buses, bool shared_scl,
                           const BitBangTiming& timing)
    : count_(std::min(parts.size(), mpus_.size())), buses_(std::min(buses, kMaxBuses)) {
  buses = buses_;
  std::array<SimI2cDevice*, kMaxBuses> devices{};
  for (std::size_t i = 0; i < count_; ++i) {
    const SimPart& p = parts[i];
    mpus_[i] = std::make_unique<SimMpu>(p.model, p.address, p.seed);
    if (!p.wired || p.bus >= buses) continue;
    SimI2cDevice*& d = devices[p.bus];
    if (!d) {
      d = mpus_[i].get();
      continue;
    }
    if (!shared_[p.bus]) {  // a second part on this bus
      shared_[p.bus] = std::make_unique<SimBusDevices>();
      shared_[p.bus]->add(d);
      d = shared_[p.bus].get();
    }
    shared_[p.bus]->add(mpus_[i].get());
  }
  port_ = std::make_unique<SimWirePort>(std::span(devices.data(), buses), shared_scl);
  bus_ = std::make_unique<BitBangBus<SimWirePort>>(*port_, timing);
}

}  // namespace imufuse::drivers::sim
