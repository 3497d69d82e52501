#include "driver_source.hpp"

#include <algorithm>
#include <array>
#include <atomic>
#include <cstdio>
#include <cstring>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include "array_backend.hpp"
#include "array_setup.hpp"
#include "imufuse/drivers/monotonic_clock.hpp"
#include "imufuse/drivers/sensor_array.hpp"
#include "log.hpp"

namespace imufuse::daemon {
namespace {

namespace drv = imufuse::drivers;
using config::Backend;

constexpr std::uint64_t kMs = 1000000ULL;
// A data-ready wait is cut into slices this long so interrupt() is seen soon.
constexpr std::uint64_t kIntSliceNs = 10 * kMs;

[[noreturn]] void fail(const std::string& message) { throw std::runtime_error(message); }

}  // namespace

struct DriverSource::Impl {
  Impl(const config::DaemonConfig& c, const SimWireOptions& o) : cfg(c), sim(o) {}

  config::DaemonConfig cfg;
  SimWireOptions sim;
  std::unique_ptr<hardware::ArrayBackend> backend;  // before the array, which refers to its bus
  std::optional<drv::SensorArray> array;            // sensor i of the config is its sensor i
  std::vector<SensorInfo> info;

  // Cycle state: fixed sizes, nothing allocated after start().
  bool started = false;
  bool use_int = false;
  std::uint64_t period_ns = 5 * kMs;
  std::array<drv::MpuSample, fusion::kMaxSensors> samples{};
  std::array<drv::MagSample, fusion::kMaxSensors> mags{};
  // Each sensor's counters, published after every cycle for the I/O thread.
  std::array<std::array<std::atomic<std::uint64_t>, drv::kMpuCounterFields.size()>, fusion::kMaxSensors> counters{};
  std::array<std::uint64_t, fusion::kMaxSensors> int_stamps{};
  std::array<std::uint64_t, fusion::kMaxSensors> int_latest{};
  std::atomic<bool> interrupted{false};

  void check_sensors() const;
  void publish_counters();
  std::uint64_t wait_data_ready(std::uint32_t needed);
};

// Every sensor must run, and be the part its config names: one line naming
// the first that is not, and how many more.
void DriverSource::Impl::check_sensors() const {
  std::string first;
  std::vector<std::size_t> failed;
  for (std::size_t i = 0; i < array->size(); ++i) {
    const std::string why = hardware::sensor_problem(*array, i, cfg.sensors[i].model);
    if (why.empty()) continue;
    if (first.empty()) first = hardware::sensor_label(cfg.sensors[i], i, backend->bus_name(array->spec(i).bus)) + ": " + why;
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
    const int m = backend->gpio_port()->wait_data_ready(0, stamps);
    if (m <= 0) break;
    merge(m);
  }
  const std::uint64_t deadline = drv::monotonic_ns() + 2 * period_ns;
  while ((fresh & needed) != needed && !interrupted.load(std::memory_order_relaxed)) {
    const std::uint64_t t = drv::monotonic_ns();
    if (t >= deadline) break;
    const int m = backend->gpio_port()->wait_data_ready(std::min(deadline - t, kIntSliceNs), stamps);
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

// ---------------------------------------------------------------------------

DriverSource::DriverSource(const config::DaemonConfig& config, const SimWireOptions& sim)
    : impl_(std::make_unique<Impl>(config, sim)) {
  // Until start() has identified the parts, what the config says.
  for (const auto& s : config.sensors) {
    const std::string bus = std::string(config::backend_name(config.backend)) + " bus " + std::to_string(s.bus);
    impl_->info.push_back(make_sensor_info(s, hardware::model_hint(s), bus));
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
  m.backend = std::make_unique<hardware::ArrayBackend>(cfg, m.sim);
  const auto specs = hardware::sensor_specs(cfg);
  m.array.emplace(m.backend->bus(), std::span(specs.data(), cfg.sensors.size()));
  // The config has refused all of these already, naming its keys.
  if (m.array->error() != drv::SensorArrayError::none)
    fail("sensor: the sensor array refused the [[sensor]] tables (" + std::to_string(static_cast<int>(m.array->error())) +
         ")");
  m.array->bring_up(*m.backend);
  m.check_sensors();
  for (std::size_t i = 0; i < cfg.sensors.size(); ++i) {
    const drv::MpuDriver& d = m.array->driver(i);
    m.info[i] = make_sensor_info(cfg.sensors[i], d.model(), m.backend->bus_name(m.array->spec(i).bus));
    if (d.has_magnetometer()) m.info[i].magn_scale = d.magnetometer_scale();
    else if (cfg.sensors[i].magnetometer)
      log_warning("sensor[%zu].magnetometer: no AK8975 answers behind this %s; its field is not read", i,
                  drv::mpu_model_info(d.model()).name);
  }
  m.publish_counters();
  m.backend->start_faults(m.backend->now());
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
  const std::uint64_t t_read = m.backend->now();
  m.backend->apply_faults(t_read);
  m.array->read(m.samples);
  m.array->read_magnetometers(t_read, m.mags);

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
    o.mag_valid = m.mags[static_cast<std::size_t>(i)].valid;
    o.mag = m.mags[static_cast<std::size_t>(i)].field;
    any = true;
  }
  if (lo > hi) lo = hi = t_read;
  start_ns = static_cast<std::int64_t>(lo);
  end_ns = static_cast<std::int64_t>(hi);
  out.t_ns = static_cast<std::int64_t>(int_t ? int_t : lo);

  m.array->recover(m.backend->now());
  m.publish_counters();
  m.backend->settle();
  return any;
}

void DriverSource::interrupt() { impl_->interrupted.store(true, std::memory_order_relaxed); }

void DriverSource::follow_acquisition_priority(int priority) {
  drv::I2cDevParallelBus* i2c = impl_->backend ? impl_->backend->i2c() : nullptr;
  if (!i2c) return;  // the other backends run in the caller's thread
  if (const int e = i2c->set_worker_scheduling(SCHED_FIFO, priority)) {
    log_warning("realtime.priority = %d: the i2cdev adapter threads cannot have SCHED_FIFO (%s); "
                "the cycle may wait behind normal threads",
                priority, std::strerror(e));
  }
}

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
  if (!impl_->backend || sensor < 0) return nullptr;
  return impl_->backend->sim_mpu(static_cast<std::size_t>(sensor));
}

drivers::sim::SimWirePort* DriverSource::sim_port() { return impl_->backend ? impl_->backend->wire_port() : nullptr; }

std::unique_ptr<AcquisitionSource> make_driver_source(const config::DaemonConfig& config) {
  if (config.backend == Backend::Sim)
    throw std::invalid_argument("acquisition.backend: 'sim' is not a driver backend (use SimSource)");
  return std::make_unique<DriverSource>(config);
}

}  // namespace imufuse::daemon
