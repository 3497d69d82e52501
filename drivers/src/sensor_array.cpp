#include "imufuse/drivers/sensor_array.hpp"

namespace imufuse::drivers {

std::array<SensorSpec, kMaxBuses> one_sensor_per_bus(std::size_t buses, MpuModel hint, const MpuSettings& settings) {
  std::array<SensorSpec, kMaxBuses> specs{};
  for (std::size_t b = 0; b < std::min(buses, kMaxBuses); ++b) {
    specs[b].bus = b;
    specs[b].hint = hint;
    specs[b].settings = settings;
  }
  return specs;
}

SensorArray::SensorArray(ParallelBus& bus, std::span<const SensorSpec> specs) : bus_(bus) {
  if (specs.empty()) error_ = SensorArrayError::no_sensors;
  else if (specs.size() > kMaxSensors) error_ = SensorArrayError::too_many;
  for (std::size_t i = 0; i < specs.size() && error_ == SensorArrayError::none; ++i) {
    if (specs[i].bus >= std::min(bus.bus_count(), kMaxBuses)) error_ = SensorArrayError::no_such_bus;
    for (std::size_t j = 0; j < i; ++j) {
      if (specs[j].bus == specs[i].bus && specs[j].address == specs[i].address) error_ = SensorArrayError::duplicate;
    }
  }
  if (error_ != SensorArrayError::none) return;

  count_ = specs.size();
  for (std::size_t i = 0; i < count_; ++i) {
    const SensorSpec& s = specs_[i] = specs[i];
    auto& lane = lanes_[s.bus];
    if (!lane) lane.emplace(bus, s.bus);
    drivers_[i].emplace(*lane, s.hint, s.settings, s.address);
    std::size_t g = 0;
    while (g < groups_ && group_[g].address != s.address) ++g;
    if (g == groups_) group_[groups_++].address = s.address;
    group_[g].buses |= 1U << s.bus;
    group_[g].sensor[s.bus] = static_cast<std::uint8_t>(i);
  }
}

bool SensorArray::coming_up(std::size_t i) const {
  const MpuDriver& d = *drivers_[i];
  return !d.running() && d.state() != MpuState::failed && d.failure() != MpuFailure::config_rejected;
}

std::uint32_t SensorArray::running_mask() const {
  std::uint32_t mask = 0;
  for (std::size_t i = 0; i < count_; ++i) {
    if (drivers_[i]->running()) mask |= 1U << i;
  }
  return mask;
}

bool SensorArray::settled() const {
  for (std::size_t i = 0; i < count_; ++i) {
    if (coming_up(i)) return false;
  }
  return true;
}

std::uint32_t SensorArray::read(std::span<MpuSample> out) {
  std::uint32_t valid = 0;
  skew_ns_ = 0;
  for (std::size_t i = 0; i < count_; ++i) out[i] = MpuSample{};
  for (std::size_t g = 0; g < groups_; ++g) read_group(group_[g], out, valid);
  return valid;
}

void SensorArray::read_group(const Group& g, std::span<MpuSample> out, std::uint32_t& valid) {
  const std::size_t n = std::min(bus_.bus_count(), kMaxBuses);
  std::uint32_t mask = 0;
  for (std::size_t b = 0; b < n; ++b) {
    if ((g.buses >> b & 1U) && drivers_[g.sensor[b]]->running()) mask |= 1U << b;
  }
  if (!mask) return;

  std::array<std::uint8_t, kMaxBuses * 14> bytes{};
  std::array<Transfer, kMaxBuses> results{};
  bus_.read_registers(mask, g.address, mpu::reg::ACCEL_XOUT_H, 14, std::span(bytes.data(), n * 14),
                      std::span(results.data(), n));
  skew_ns_ = std::max(skew_ns_, start_skew_ns(std::span(results.data(), n)));
  std::uint32_t pending = 0;  // by bus: drivers due a re-check of their next table entry
  for (std::size_t b = 0; b < n; ++b) {
    if (!(mask >> b & 1U)) continue;
    const std::size_t i = g.sensor[b];
    MpuDriver& d = *drivers_[i];
    d.accept_sample(std::span<const std::uint8_t, 14>(&bytes[b * 14], 14), results[b], out[i]);
    if (out[i].valid) valid |= 1U << i;
    if (d.check_due()) pending |= 1U << b;
  }

  // The re-check: buses grouped by the register their driver wants next.
  while (pending) {
    std::size_t first = 0;
    while (!(pending >> first & 1U)) ++first;
    const std::uint8_t reg = drivers_[g.sensor[first]]->next_check().reg;
    std::uint32_t same = 0;
    for (std::size_t b = first; b < n; ++b) {
      if ((pending >> b & 1U) && drivers_[g.sensor[b]]->next_check().reg == reg) same |= 1U << b;
    }
    std::array<std::uint8_t, kMaxBuses> values{};
    bus_.read_registers(same, g.address, reg, 1, std::span(values.data(), n), std::span(results.data(), n));
    for (std::size_t b = 0; b < n; ++b) {
      if (same >> b & 1U) drivers_[g.sensor[b]]->accept_check(values[b], results[b]);
    }
    pending &= ~same;
  }
}

std::uint32_t SensorArray::read_magnetometers(std::uint64_t now_ns, std::span<MagSample> mag) {
  for (std::size_t i = 0; i < count_; ++i) mag[i] = MagSample{};
  const std::size_t n = std::min(bus_.bus_count(), kMaxBuses);
  std::array<std::uint8_t, kMaxBuses> sensor_on{};  // by bus
  std::uint32_t mask = 0;
  for (std::size_t i = 0; i < count_; ++i) {
    const MpuDriver& d = *drivers_[i];
    const std::size_t b = specs_[i].bus;
    if (!d.running() || !d.has_magnetometer() || mag_due_[i] > now_ns || (mask >> b & 1U)) continue;
    mask |= 1U << b;
    sensor_on[b] = static_cast<std::uint8_t>(i);
  }
  if (!mask) return 0;

  std::array<std::uint8_t, kMaxBuses * 8> bytes{};
  std::array<Transfer, kMaxBuses> results{};
  bus_.read_registers(mask, ak8975::kAddress, ak8975::reg::ST1, 8, std::span(bytes.data(), n * 8),
                      std::span(results.data(), n));
  std::uint32_t valid = 0, start = 0;
  for (std::size_t b = 0; b < n; ++b) {
    if (!(mask >> b & 1U)) continue;
    const std::size_t i = sensor_on[b];
    if (drivers_[i]->accept_magnetometer(std::span<const std::uint8_t, 8>(&bytes[b * 8], 8), results[b], mag[i])) {
      start |= 1U << b;
      mag_waits_[i] = 0;
    } else if (results[b].ok() && ++mag_waits_[i] >= 2) {
      // Not ready twice, 18 ms after a start that takes 9: the start was
      // lost (or the part reset). Start it again.
      start |= 1U << b;
      mag_waits_[i] = 0;
    }
    if (mag[i].valid) valid |= 1U << i;
  }
  if (start) {
    std::array<std::uint8_t, kMaxBuses> single{};
    single.fill(ak8975::mode::SINGLE);
    bus_.write_register(start, ak8975::kAddress, ak8975::reg::CNTL, std::span(single.data(), n),
                        std::span(results.data(), n));
  }
  // A measurement takes at most 9 ms: look again after as long.
  for (std::size_t b = 0; b < n; ++b) {
    if (mask >> b & 1U) mag_due_[sensor_on[b]] = now_ns + ak8975::kMeasurementUs * 1000ULL;
  }
  return valid;
}

void SensorArray::recover(std::uint64_t now_ns) {
  for (std::size_t i = 0; i < count_; ++i) {
    if (drivers_[i]->running()) {
      was_running_[i] = true;
    } else if (was_running_[i]) {
      was_running_[i] = false;  // it fell out in this cycle: due at once
      due_[i] = now_ns;
    }
  }
  // One driver step per cycle: a configure step is the table written and
  // read back, ~2 ms of bit-banged bus time. A driver that failed is tried
  // again when it says (a sensor that comes back is taken back).
  for (std::size_t k = 0; k < count_; ++k) {
    const std::size_t i = (recover_next_ + k) % count_;
    MpuDriver& d = *drivers_[i];
    if (d.running() || due_[i] > now_ns) continue;
    due_[i] = d.step(now_ns);
    if (d.running()) was_running_[i] = true;
    recover_next_ = (i + 1) % count_;
    break;
  }
}

}  // namespace imufuse::drivers
