#include "driver_source.hpp"

#include <time.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include "driver_source_impl.hpp"
#include "imufuse/drivers/monotonic_clock.hpp"
#include "imufuse/drivers/mpu_registers.hpp"

namespace imufuse::daemon {
namespace {

namespace drv = imufuse::drivers;
using config::Backend;
using driver_source_detail::fail;
using driver_source_detail::kMs;
using driver_source_detail::model_hint;

// A data-ready wait is cut into slices this long so interrupt() is seen soon.
constexpr std::uint64_t kIntSliceNs = 10 * kMs;

std::string hex2(unsigned v) {
  char b[8];
  std::snprintf(b, sizeof b, "0x%02X", v & 0xFFU);
  return b;
}

// "MPU-9150" -> "mpu9150": the kernel IIO `name` of the inv_mpu6050 driver.
std::string model_name(drv::MpuModel m) {
  std::string s;
  for (const char* p = drv::mpu_model_info(m).name; *p; ++p) {
    if (*p != '-') s += static_cast<char>(*p >= 'A' && *p <= 'Z' ? *p - 'A' + 'a' : *p);
  }
  return s;
}

drv::GyroRange gyro_range(double dps) {
  if (dps <= 250) return drv::GyroRange::dps250;
  if (dps <= 500) return drv::GyroRange::dps500;
  if (dps <= 1000) return drv::GyroRange::dps1000;
  return drv::GyroRange::dps2000;
}

drv::AccelRange accel_range(double g) {
  if (g <= 2) return drv::AccelRange::g2;
  if (g <= 4) return drv::AccelRange::g4;
  if (g <= 8) return drv::AccelRange::g8;
  return drv::AccelRange::g16;
}

void sleep_until_real(std::uint64_t t) {
  const timespec ts{static_cast<time_t>(t / 1000000000ULL), static_cast<long>(t % 1000000000ULL)};
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

SensorInfo info_for(const config::SensorConfig& s, drv::MpuModel model, const std::string& bus) {
  const drv::MpuScale scale = drv::make_mpu_scale(model, gyro_range(s.gyro_range_dps), accel_range(s.accel_range_g));
  SensorInfo info;
  info.model = model_name(model);
  info.bus = bus;
  info.address = s.address;
  info.gyro_scale = scale.gyro_rad_s_per_lsb;
  info.accel_scale = scale.accel_m_s2_per_lsb;
  info.temp_scale = scale.temp_c_per_lsb;
  // IIO: degC = (raw + offset) * scale, so offset = offset_c / scale.
  info.temp_offset = scale.temp_offset_c / scale.temp_c_per_lsb;
  return info;
}

}  // namespace

namespace driver_source_detail {

[[noreturn]] void fail(const std::string& message) { throw std::runtime_error(message); }

// The configured part, or for "auto" the one WHO_AM_I 0x68 is taken for: a
// 6050, or a 9150 when its magnetometer is asked for. Other WHO_AM_I values
// name their part whatever the hint.
drv::MpuModel model_hint(const config::SensorConfig& s) {
  if (s.model != "auto") {
    if (const auto m = drv::parse_mpu_model(s.model.c_str())) return *m;
  }
  return s.magnetometer ? drv::MpuModel::mpu9150 : drv::MpuModel::mpu6050;
}

}  // namespace driver_source_detail

// sim-wire: the virtual clock is brought up to real time before bus work...
void DriverSource::Impl::catch_up_virtual() {
  if (!wire_port) return;
  const std::uint64_t real = drv::monotonic_ns();
  if (wire_port->now_ns() < real) wire_port->wait_until_ns(real);
}

// ...and real time is let catch up with the bus time it took.
void DriverSource::Impl::settle_virtual() const {
  if (!wire_port) return;
  const std::uint64_t v = wire_port->now_ns();
  if (v > drv::monotonic_ns()) sleep_until_real(v);
}

std::uint64_t DriverSource::Impl::now() {
  catch_up_virtual();
  return wire_port ? wire_port->now_ns() : drv::monotonic_ns();
}

void DriverSource::Impl::sleep_until(std::uint64_t t) {
  sleep_until_real(t);
  catch_up_virtual();
}

std::string DriverSource::Impl::sensor_label(std::size_t i) const {
  const auto& s = cfg.sensors[i];
  std::string bus = "bus " + std::to_string(s.bus);
  if (static_cast<std::size_t>(s.bus) < bus_names.size()) bus += " = " + bus_names[static_cast<std::size_t>(s.bus)];
  return "sensor[" + std::to_string(i) + "] (" + bus + ", address " + hex2(s.address) + ")";
}

void DriverSource::Impl::build_array() {
  // Sample-rate divider: the fastest output rate the divider gives that is
  // not slower than the loop, so every cycle reads a new sample.
  const auto k = std::clamp<long>(static_cast<long>(std::floor(drv::mpu::kInternalRateHz / cfg.rate_hz)), 1, 256);
  drv::MpuSettings base;
  base.frozen_samples = static_cast<std::uint16_t>(cfg.frozen_samples);
  base.sample_rate_hz = static_cast<std::uint32_t>(std::ceil(static_cast<double>(drv::mpu::kInternalRateHz) / k));

  std::array<drv::SensorSpec, drv::SensorArray::kMaxSensors> specs{};
  const std::size_t n = std::min(cfg.sensors.size(), specs.size());
  for (std::size_t i = 0; i < n; ++i) {
    const auto& s = cfg.sensors[i];
    drv::SensorSpec& spec = specs[i];
    spec.bus = static_cast<std::size_t>(s.bus);
    spec.address = static_cast<std::uint8_t>(s.address);
    spec.hint = model_hint(s);
    spec.settings = base;
    spec.settings.dlpf_cfg = static_cast<std::uint8_t>(s.dlpf);
    spec.settings.gyro_range = gyro_range(s.gyro_range_dps);
    spec.settings.accel_range = accel_range(s.accel_range_g);
    spec.settings.magnetometer = s.magnetometer;
  }
  array.emplace(*bus, std::span(specs.data(), n));
  // The config has refused all of these already, naming its keys.
  if (array->error() != drv::SensorArrayError::none)
    fail("sensor: the sensor array refused the [[sensor]] tables (" + std::to_string(static_cast<int>(array->error())) + ")");
}

// The engine's bring-up on the daemon's clock: on sim-wire, real time and
// virtual time are brought level before every step.
void DriverSource::Impl::bring_up() {
  struct Clock {
    Impl& m;
    std::uint64_t now() {
      m.settle_virtual();
      return m.now();
    }
    void sleep_until(std::uint64_t t) { m.sleep_until(t); }
  } clock{*this};
  array->bring_up(clock);
}

void DriverSource::Impl::check_sensors() {
  std::string first;
  std::vector<std::size_t> failed;
  for (std::size_t i = 0; i < array->size(); ++i) {
    const auto& d = array->driver(i);
    const auto& c = d.counters();
    std::string why;
    if (d.running()) {
      // An explicit model must be what WHO_AM_I says (the 0x68 parts cannot
      // be told apart, so any of 6000/6050/9150 matches those).
      const auto& s = cfg.sensors[i];
      if (s.model != "auto" && d.model() != model_hint(s)) {
        why = "WHO_AM_I " + hex2(d.who_am_i()) + " is an " + drv::mpu_model_info(d.model()).name + ", but sensor[" +
              std::to_string(i) + "].model is " + s.model + " (or set it to auto)";
      }
    } else if (d.failure() == drv::MpuFailure::wrong_who_am_i) {
      why = "answers, but WHO_AM_I is " + hex2(d.who_am_i()) + ", not an MPU-60x0/9150/6500/9250/9255";
    } else if (d.failure() == drv::MpuFailure::config_rejected) {
      why = "configuration does not read back (" + std::to_string(c.register_mismatch) + " register mismatches)";
    } else if (d.failure() == drv::MpuFailure::no_answer) {
      const drv::BusStatus st = array->last_failure(i);
      if (st == drv::BusStatus::nack) {
        why = "no answer (" + std::to_string(c.nack) + " transfers NACKed";
        if (c.bad_transfer > c.nack) why += ", " + std::to_string(c.bad_transfer - c.nack) + " more failed";
        why += ")";
      } else {
        why = "no answer (" + std::to_string(c.bad_transfer) + " transfers failed, last " + drv::bus_status_name(st) +
              (st == drv::BusStatus::busy ? ": SCL or SDA held low; pull-ups?" : "") + ")";
      }
    } else {
      why = std::string("did not come up within 3 s (state ") + drv::mpu_state_name(d.state()) + ")";
    }
    if (why.empty()) continue;
    if (first.empty()) first = sensor_label(i) + ": " + why;
    failed.push_back(i);
  }
  if (failed.empty()) return;
  std::string msg = first;
  if (failed.size() > 1) {
    msg += "; also";
    for (std::size_t k = 1; k < failed.size(); ++k) msg += (k > 1 ? ", sensor[" : " sensor[") + std::to_string(failed[k]) + "]";
    msg += " (" + std::to_string(failed.size()) + " of " + std::to_string(array->size()) + " sensors failed)";
  }
  fail(msg);
}

void DriverSource::Impl::publish_counters() {
  for (std::size_t i = 0; i < array->size(); ++i) {
    const drv::MpuCounters& c = array->counters(i);
    for (std::size_t k = 0; k < drv::kMpuCounterFields.size(); ++k)
      counters[i][k].store(c.*drv::kMpuCounterFields[k].member, std::memory_order_relaxed);
  }
}

// Data-ready: the newest rising edge of every running sensor's INT line
// since the last cycle, waiting (at most two periods) for the lines that
// have not fired yet. Returns the mean kernel timestamp, 0 if none fired.
std::uint64_t DriverSource::Impl::wait_data_ready(std::uint32_t needed) {
  const std::span<std::uint64_t> stamps(int_stamps.data(), cfg.sensors.size());
  std::uint32_t fresh = 0;
  auto merge = [&](int mask) {
    for (std::size_t i = 0; i < cfg.sensors.size(); ++i) {
      if (mask >> i & 1) {
        int_latest[i] = int_stamps[i];
        fresh |= 1U << i;
      }
    }
  };
  // What is queued already: one event per line per call, the newest wins.
  for (int k = 0; k < 64; ++k) {
    const int m = gpio_port->wait_data_ready(0, stamps);
    if (m <= 0) break;
    merge(m);
  }
  const std::uint64_t deadline = drv::monotonic_ns() + 2 * period_ns;
  while ((fresh & needed) != needed && !interrupted.load(std::memory_order_relaxed)) {
    const std::uint64_t t = drv::monotonic_ns();
    if (t >= deadline) break;
    const int m = gpio_port->wait_data_ready(std::min(deadline - t, kIntSliceNs), stamps);
    if (m < 0) break;  // the port failed: the cycle goes on, timed by the bus
    merge(m);
  }
  long double sum = 0;
  int n = 0;
  for (std::size_t i = 0; i < cfg.sensors.size(); ++i) {
    if (fresh >> i & 1U) {
      sum += int_latest[i];
      ++n;
    }
  }
  return n ? static_cast<std::uint64_t>(sum / n) : 0;
}

void DriverSource::Impl::apply_wire_faults(std::uint64_t now_ns) {
  for (std::size_t k = 0; k < wire_faults.size(); ++k) {
    if (wire_fault_done[k]) continue;
    const auto& f = wire_faults[k];
    if (static_cast<double>(now_ns - t0_ns) < f.t_s * 1e9) continue;
    auto& faults = sim_mpus[static_cast<std::size_t>(f.sensor)]->faults();
    if (f.kind == fusion::Fault::Kind::Dead) faults.nack = true;
    else faults.stuck_data = true;
    wire_fault_done[k] = true;
  }
}

// ---------------------------------------------------------------------------

DriverSource::DriverSource(const config::DaemonConfig& config, const SimWireOptions& sim)
    : impl_(std::make_unique<Impl>(config, sim)) {
  // Until start() has identified the parts, what the config says.
  for (const auto& s : config.sensors) {
    const std::string bus = std::string(config::backend_name(config.backend)) + " bus " + std::to_string(s.bus);
    impl_->info.push_back(info_for(s, model_hint(s), bus));
  }
}

DriverSource::~DriverSource() = default;

void DriverSource::start() {
  Impl& m = *impl_;
  if (m.started) fail(std::string("acquisition.backend: ") + name() + " source started twice");
  const auto& cfg = m.cfg;
  config::check_acquisition(cfg);  // a config built in code has not been through the loader
  m.use_int = cfg.data_ready == "int";
  m.period_ns = static_cast<std::uint64_t>(1e9 / cfg.rate_hz);
  m.open_backend();
  m.build_array();
  m.bring_up();
  m.check_sensors();

  for (std::size_t i = 0; i < cfg.sensors.size(); ++i) {
    m.info[i] = info_for(cfg.sensors[i], m.array->driver(i).model(), m.bus_names[m.array->spec(i).bus]);
  }
  m.publish_counters();
  m.t0_ns = m.now();
  m.started = true;
}

bool DriverSource::read(fusion::ArraySample& out, std::int64_t& start_ns, std::int64_t& end_ns) {
  Impl& m = *impl_;
  const int n = static_cast<int>(m.cfg.sensors.size());
  out.n_sensors = n;
  if (!m.started || m.interrupted.load(std::memory_order_relaxed)) {
    for (int i = 0; i < n; ++i) out.sensor[static_cast<std::size_t>(i)] = fusion::SensorSample{};
    start_ns = end_ns = static_cast<std::int64_t>(drv::monotonic_ns());
    out.t_ns = start_ns;
    return false;
  }

  const std::uint64_t int_t = m.use_int ? m.wait_data_ready(m.array->running_mask()) : 0;
  const std::uint64_t t_read = m.now();
  if (!m.wire_faults.empty()) m.apply_wire_faults(t_read);
  m.array->read(m.samples);

  std::uint64_t lo = ~0ULL, hi = 0;
  bool any = false;
  for (int i = 0; i < n; ++i) {
    const drv::MpuSample& ms = m.samples[static_cast<std::size_t>(i)];
    fusion::SensorSample& o = out.sensor[static_cast<std::size_t>(i)];
    if (ms.status != drv::BusStatus::inactive) {
      lo = std::min(lo, ms.t_start_ns);
      hi = std::max(hi, ms.t_end_ns);
    }
    if (!ms.valid) {
      o = fusion::SensorSample{};
      continue;
    }
    o.gyro = ms.gyro;
    o.accel = ms.accel;
    o.temp = ms.temp_c;
    o.temp_valid = true;
    o.valid = fusion::kAllChannels;
    any = true;
  }
  if (lo > hi) lo = hi = t_read;
  start_ns = static_cast<std::int64_t>(lo);
  end_ns = static_cast<std::int64_t>(hi);
  out.t_ns = static_cast<std::int64_t>(int_t ? int_t : lo);

  m.array->recover(m.now());
  m.publish_counters();
  m.settle_virtual();
  return any;
}

void DriverSource::interrupt() { impl_->interrupted.store(true, std::memory_order_relaxed); }

const std::vector<SensorInfo>& DriverSource::sensors() const { return impl_->info; }

drivers::MpuCounters DriverSource::counters(int sensor) const {
  const Impl& m = *impl_;
  drv::MpuCounters out;
  if (!m.started || sensor < 0 || static_cast<std::size_t>(sensor) >= m.array->size()) return out;
  const auto& c = m.counters[static_cast<std::size_t>(sensor)];
  for (std::size_t k = 0; k < drv::kMpuCounterFields.size(); ++k)
    out.*drv::kMpuCounterFields[k].member = c[k].load(std::memory_order_relaxed);
  return out;
}

bool DriverSource::paces_itself() const { return impl_->use_int; }

const char* DriverSource::name() const { return config::backend_name(impl_->cfg.backend); }

const drivers::MpuDriver* DriverSource::driver(int sensor) const {
  const Impl& m = *impl_;
  if (!m.array || sensor < 0 || static_cast<std::size_t>(sensor) >= m.array->size()) return nullptr;
  return &m.array->driver(static_cast<std::size_t>(sensor));
}

const drivers::MpuSample* DriverSource::last_sample(int sensor) const {
  const Impl& m = *impl_;
  if (!m.array || sensor < 0 || static_cast<std::size_t>(sensor) >= m.array->size()) return nullptr;
  return &m.samples[static_cast<std::size_t>(sensor)];
}

std::uint64_t DriverSource::last_skew_ns() const { return impl_->array ? impl_->array->last_skew_ns() : 0; }

drivers::sim::SimMpu* DriverSource::sim_mpu(int sensor) {
  Impl& m = *impl_;
  if (sensor < 0 || static_cast<std::size_t>(sensor) >= m.sim_mpus.size()) return nullptr;
  return m.sim_mpus[static_cast<std::size_t>(sensor)].get();
}

drivers::sim::SimWirePort* DriverSource::sim_port() { return impl_->wire_port.get(); }

std::unique_ptr<AcquisitionSource> make_driver_source(const config::DaemonConfig& config) {
  if (config.backend == Backend::Sim)
    throw std::invalid_argument("acquisition.backend: 'sim' is not a driver backend (use SimSource)");
  return std::make_unique<DriverSource>(config);
}

}  // namespace imufuse::daemon
