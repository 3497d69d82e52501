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
using driver_source_detail::num;

// Bring-up gives up on a sensor that neither runs nor has failed by then
// (one whose configuration keeps reading back wrong).
constexpr std::uint64_t kBringUpLimitNs = 3000 * kMs;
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

std::string num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", v);
  return b;
}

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

void DriverSource::Impl::build_drivers() {
  // Sample-rate divider: the fastest output rate the divider gives that is
  // not slower than the loop, so every cycle reads a new sample.
  const auto k = std::clamp<long>(static_cast<long>(std::floor(drv::mpu::kInternalRateHz / cfg.rate_hz)), 1, 256);
  drv::MpuSettings base;
  base.frozen_samples = static_cast<std::uint16_t>(cfg.frozen_samples);
  base.sample_rate_hz = static_cast<std::uint32_t>(std::ceil(static_cast<double>(drv::mpu::kInternalRateHz) / k));

  for (std::size_t i = 0; i < cfg.sensors.size(); ++i) {
    const auto& s = cfg.sensors[i];
    auto sensor = std::make_unique<Sensor>();
    sensor->bus = static_cast<std::size_t>(s.bus);
    auto& lane = lanes[sensor->bus];
    if (!lane) lane = std::make_unique<Lane>(*bus, sensor->bus);
    sensor->lane = lane.get();
    drv::MpuSettings st = base;
    st.dlpf_cfg = static_cast<std::uint8_t>(s.dlpf);
    st.gyro_range = gyro_range(s.gyro_range_dps);
    st.accel_range = accel_range(s.accel_range_g);
    st.magnetometer = s.magnetometer;
    sensor->driver = std::make_unique<drv::MpuDriver>(*lane, model_hint(s), st, static_cast<std::uint8_t>(s.address));
    std::size_t g = 0;
    while (g < groups.size() && groups[g].address != s.address) ++g;
    if (g == groups.size()) {
      groups.emplace_back();
      groups.back().address = static_cast<std::uint8_t>(s.address);
    }
    groups[g].drivers[sensor->bus] = sensor->driver.get();
    sensor->group = g;
    sensors.push_back(std::move(sensor));
  }
  for (auto& g : groups) {
    g.reader = std::make_unique<drv::MpuLockstepReader>(*bus, std::span(g.drivers.data(), bus->bus_count()));
  }
}

// All drivers stepped together, as MpuArray does, so the 100 ms reset waits
// overlap; until every sensor runs or has failed, or the time limit.
void DriverSource::Impl::bring_up() {
  const std::uint64_t limit = now() + kBringUpLimitNs;
  for (;;) {
    std::uint64_t next = drv::MpuDriver::kNever;
    bool pending = false;
    for (auto& s : sensors) {
      auto& d = *s->driver;
      if (d.running() || d.state() == drv::MpuState::failed || d.failure() == drv::MpuFailure::config_rejected) continue;
      const std::uint64_t t = now();
      if (s->due <= t) {
        s->due = d.step(t);
        settle_virtual();
      }
      if (!d.running() && d.state() != drv::MpuState::failed) {
        pending = true;
        next = std::min(next, s->due);
      }
    }
    if (!pending || now() >= limit) break;
    sleep_until(std::min(next, limit));
  }
  for (auto& s : sensors) {
    s->was_running = s->driver->running();
    s->due = s->driver->running() ? 0 : s->due;
  }
}

void DriverSource::Impl::check_sensors() {
  std::string first;
  std::vector<std::size_t> failed;
  for (std::size_t i = 0; i < sensors.size(); ++i) {
    const auto& d = *sensors[i]->driver;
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
      const drv::BusStatus st = sensors[i]->lane->last_failure();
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
    msg += " (" + std::to_string(failed.size()) + " of " + std::to_string(sensors.size()) + " sensors failed)";
  }
  fail(msg);
}

void DriverSource::Impl::publish_counters() {
  for (auto& s : sensors) {
    const auto& c = s->driver->counters();
    s->counters[0].store(c.bad_transfer, std::memory_order_relaxed);
    s->counters[1].store(c.nack, std::memory_order_relaxed);
    s->counters[2].store(c.register_mismatch, std::memory_order_relaxed);
    s->counters[3].store(c.reset, std::memory_order_relaxed);
    s->counters[4].store(c.stuck, std::memory_order_relaxed);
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
  if (cfg.sensors.empty()) fail("sensor: no [[sensor]] tables");
  if (cfg.sensors.size() > static_cast<std::size_t>(fusion::kMaxSensors))
    fail("sensor: " + std::to_string(cfg.sensors.size()) + " sensors, at most " + std::to_string(fusion::kMaxSensors));
  if (!(cfg.rate_hz > 0) || cfg.rate_hz > drv::mpu::kInternalRateHz)
    fail("acquisition.rate: " + num(cfg.rate_hz) + " Hz; the MPU outputs at most 1000 Hz");
  if (cfg.data_ready != "timer" && cfg.data_ready != "int")
    fail("acquisition.data_ready: \"" + cfg.data_ready + "\" is not \"timer\" or \"int\"");
  m.use_int = cfg.data_ready == "int";
  m.period_ns = static_cast<std::uint64_t>(1e9 / cfg.rate_hz);
  for (std::size_t i = 0; i < cfg.sensors.size(); ++i) {
    const auto& s = cfg.sensors[i];
    if (s.bus < 0 || static_cast<std::size_t>(s.bus) >= drv::kMaxBuses)
      fail("sensor[" + std::to_string(i) + "].bus: " + std::to_string(s.bus) + "; buses are 0..7");
    if (s.address < 0x08 || s.address > 0x77)
      fail("sensor[" + std::to_string(i) + "].address: " + hex2(s.address) + " is not a 7-bit device address");
    for (std::size_t j = 0; j < i; ++j) {
      if (cfg.sensors[j].bus == s.bus && cfg.sensors[j].address == s.address)
        fail("sensor[" + std::to_string(i) + "]: bus " + std::to_string(s.bus) + ", address " + hex2(s.address) +
             " is also sensor[" + std::to_string(j) + "]");
    }
  }

  const std::size_t buses = m.open_backend();
  for (std::size_t i = 0; i < cfg.sensors.size(); ++i) {
    if (static_cast<std::size_t>(cfg.sensors[i].bus) >= buses) {
      const char* what = cfg.backend == Backend::Gpio ? "acquisition.gpio.sda has" : "acquisition.i2cdev.buses lists";
      fail("sensor[" + std::to_string(i) + "].bus: " + std::to_string(cfg.sensors[i].bus) + ", but " + what + " " +
           std::to_string(buses) + " (buses 0.." + std::to_string(buses - 1) + ")");
    }
  }
  m.build_drivers();
  m.bring_up();
  m.check_sensors();

  for (std::size_t i = 0; i < cfg.sensors.size(); ++i) {
    const auto& d = *m.sensors[i]->driver;
    SensorInfo& info = m.info[i];
    info = info_for(cfg.sensors[i], d.model(), m.bus_names[m.sensors[i]->bus]);
  }
  m.publish_counters();
  m.t0_ns = m.now();
  m.started = true;
}

bool DriverSource::read(fusion::ArraySample& out, std::int64_t& start_ns, std::int64_t& end_ns) {
  Impl& m = *impl_;
  const int n = static_cast<int>(m.sensors.size());
  out.n_sensors = n;
  if (!m.started || m.interrupted.load(std::memory_order_relaxed)) {
    for (int i = 0; i < n; ++i) out.sensor[static_cast<std::size_t>(i)] = fusion::SensorSample{};
    start_ns = end_ns = static_cast<std::int64_t>(drv::monotonic_ns());
    out.t_ns = start_ns;
    return false;
  }

  std::uint64_t int_t = 0;
  if (m.use_int) {
    std::uint32_t needed = 0;
    for (int i = 0; i < n; ++i) {
      if (m.sensors[static_cast<std::size_t>(i)]->driver->running()) needed |= 1U << i;
    }
    int_t = m.wait_data_ready(needed);
  }
  const std::uint64_t t_read = m.now();
  if (!m.wire_faults.empty()) m.apply_wire_faults(t_read);

  // One lockstep burst per address group (normally one), with the re-check.
  m.skew_ns = 0;
  for (auto& g : m.groups) {
    g.reader->read(g.samples);
    m.skew_ns = std::max(m.skew_ns, g.reader->last_skew_ns());
  }

  std::uint64_t lo = ~0ULL, hi = 0;
  bool any = false;
  for (int i = 0; i < n; ++i) {
    const Impl::Sensor& s = *m.sensors[static_cast<std::size_t>(i)];
    const drv::MpuSample& ms = m.groups[s.group].samples[s.bus];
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

  // Re-initialisation: a sensor that fell out (silent reset, stuck data) is
  // stepped back up, at most one driver step per cycle so the cycle stays
  // short (a configure step is the table written and read back, ~2 ms of
  // bit-banged bus time); the 100 ms reset waits overlap.
  const std::uint64_t t = m.now();
  for (auto& s : m.sensors) {
    if (s->driver->running()) {
      s->was_running = true;
    } else if (s->was_running) {
      s->was_running = false;
      s->due = t;
    }
  }
  for (int k = 0; k < n; ++k) {
    Impl::Sensor& s = *m.sensors[(m.step_next + static_cast<std::size_t>(k)) % static_cast<std::size_t>(n)];
    if (s.driver->running() || s.due > t) continue;
    s.due = s.driver->step(t);
    if (s.driver->running()) s.was_running = true;
    m.step_next = (m.step_next + static_cast<std::size_t>(k) + 1) % static_cast<std::size_t>(n);
    break;
  }
  m.publish_counters();
  m.settle_virtual();
  return any;
}

void DriverSource::interrupt() { impl_->interrupted.store(true, std::memory_order_relaxed); }

const std::vector<SensorInfo>& DriverSource::sensors() const { return impl_->info; }

SensorCounters DriverSource::counters(int sensor) const {
  const Impl& m = *impl_;
  if (!m.started || sensor < 0 || static_cast<std::size_t>(sensor) >= m.sensors.size()) return {};
  const auto& c = m.sensors[static_cast<std::size_t>(sensor)]->counters;
  SensorCounters out;
  out.bad_transfer = c[0].load(std::memory_order_relaxed);
  out.nack = c[1].load(std::memory_order_relaxed);
  out.register_mismatch = c[2].load(std::memory_order_relaxed);
  out.reset = c[3].load(std::memory_order_relaxed);
  out.stuck = c[4].load(std::memory_order_relaxed);
  return out;
}

bool DriverSource::paces_itself() const { return impl_->use_int; }

const char* DriverSource::name() const { return config::backend_name(impl_->cfg.backend); }

const drivers::MpuDriver* DriverSource::driver(int sensor) const {
  const Impl& m = *impl_;
  if (sensor < 0 || static_cast<std::size_t>(sensor) >= m.sensors.size()) return nullptr;
  return m.sensors[static_cast<std::size_t>(sensor)]->driver.get();
}

const drivers::MpuSample* DriverSource::last_sample(int sensor) const {
  const Impl& m = *impl_;
  if (sensor < 0 || static_cast<std::size_t>(sensor) >= m.sensors.size()) return nullptr;
  const Impl::Sensor& s = *m.sensors[static_cast<std::size_t>(sensor)];
  return &m.groups[s.group].samples[s.bus];
}

std::uint64_t DriverSource::last_skew_ns() const { return impl_->skew_ns; }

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
