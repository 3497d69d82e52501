#include "array_backend.hpp"

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <span>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "array_setup.hpp"
#include "imufuse/drivers/monotonic_clock.hpp"

namespace imufuse::hardware {
namespace {

namespace drv = imufuse::drivers;
using config::Backend;

[[noreturn]] void fail(const std::string& message) { throw std::runtime_error(message); }

std::string num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", v);
  return b;
}

}  // namespace

ArrayBackend::ArrayBackend(const config::DaemonConfig& c, const SimWireOptions& sim) {
  switch (c.backend) {
    case Backend::Gpio: open_gpio(c); break;
    case Backend::I2cDev: open_i2cdev(c); break;
    case Backend::SimWire: open_sim_wire(c, sim); break;
    case Backend::Sim: open_sim(c); break;
    case Backend::Serial: throw std::runtime_error("acquisition.backend: serial is not a bus backend");
  }
}

void ArrayBackend::open_gpio(const config::DaemonConfig& c) {
  const auto& g = c.gpio;
  drv::GpiodPortConfig pc;
  pc.chip = g.chip;
  pc.scl = g.scl;
  pc.sda = g.sda;
  if (c.data_ready == "int") pc.data_ready = g.int_lines;
  pc.pull_up = g.bias_pull_up;
  pc.consumer = "imufused";
  gpio_port_ = std::make_unique<drv::GpiodLinePort>();
  if (const auto r = gpio_port_->open(pc); !r) {
    std::string key = "acquisition.gpio";
    switch (r.error) {
      case drv::GpiodError::chip_not_found:
      case drv::GpiodError::permission: key += ".chip"; break;
      case drv::GpiodError::invalid_line:
      case drv::GpiodError::line_busy: {
        // The port names the line ("gpiochip0 line 3 ..."); name the key it came from.
        const auto at = r.message.find("line ");
        if (at != std::string::npos) {
          const unsigned long off = std::strtoul(r.message.c_str() + at + 5, nullptr, 10);
          auto has = [off](const std::vector<unsigned>& v) { return std::find(v.begin(), v.end(), off) != v.end(); };
          if (has(g.scl)) key += ".scl";
          else if (has(g.sda)) key += ".sda";
          else if (has(pc.data_ready)) key += ".int";
        }
        break;
      }
      case drv::GpiodError::request_failed:
        if (g.bias_pull_up) key += ".bias_pull_up";
        break;
      default: break;
    }
    fail(key + ": " + r.message);
  }
  auto timing = drv::BitBangTiming::for_rate(static_cast<std::uint32_t>(g.clock_hz));
  timing.stretch_timeout_ns = static_cast<std::uint64_t>(g.stretch_timeout_s * 1e9);
  gpio_ = std::make_unique<drv::BitBangBus<drv::GpiodLinePort>>(*gpio_port_, timing);
  bus_ = gpio_.get();
  for (std::size_t b = 0; b < g.sda.size(); ++b) {
    names_.push_back(g.chip + ":sda=" + std::to_string(g.sda[b]) + ",scl=" +
                        std::to_string(g.scl[g.scl.size() == 1 ? 0 : b]));
  }
  description_ = "bit-banged I2C on " + g.chip + ", " + std::to_string(g.sda.size()) + " buses, SCL " +
                 (g.scl.size() == 1 ? "shared" : "per bus") + ", target " + num(g.clock_hz / 1000) + " kHz";
}

void ArrayBackend::open_i2cdev(const config::DaemonConfig& c) {
  const auto& list = c.i2c_buses;
  std::vector<drv::I2cDevBus*> ptrs;
  for (std::size_t i = 0; i < list.size(); ++i) {
    const std::string key = "acquisition.i2cdev.buses[" + std::to_string(i) + "]: ";
    const std::string& path = list[i];
    DeviceClaim claim;
    if (claim.acquire(path) == EWOULDBLOCK)
      fail(key + path + " is in use by another imufused (or another program holding a lock on it); "
                 "two on one adapter would interleave their transfers");
    claims_.push_back(std::move(claim));
    auto a = std::make_unique<drv::I2cDevBus>();
    if (const int rc = a->open(path); rc < 0) {
      const int err = -rc;
      if (err == ENOENT) fail(key + path + " not found (is i2c-dev loaded? modprobe i2c-dev)");
      if (err == EACCES || err == EPERM) fail(key + "permission denied opening " + path + " (add the user to group i2c)");
      if (err == EOPNOTSUPP) fail(key + path + ": adapter supports neither I2C_RDWR nor SMBus I2C-block reads");
      if (err == ENOTTY) fail(key + path + " is not an I2C adapter (I2C_FUNCS: " + std::strerror(err) + ")");
      fail(key + "cannot open " + path + ": " + std::strerror(err));
    }
    names_.push_back(path);
    ptrs.push_back(a.get());
    adapters_.push_back(std::move(a));
  }
  i2c_ = std::make_unique<drv::I2cDevParallelBus>(ptrs);
  bus_ = i2c_.get();
  description_ = "/dev/i2c-N, " + std::to_string(ptrs.size()) + " adapters, one worker thread each";
}

void ArrayBackend::open_sim_wire(const config::DaemonConfig& c, const SimWireOptions& sim) {
  std::size_t n = 0;
  std::vector<drv::sim::SimPart> parts;
  for (std::size_t i = 0; i < c.sensors.size(); ++i) {
    const auto& s = c.sensors[i];
    drv::sim::SimPart p;
    p.bus = static_cast<std::size_t>(s.bus);
    p.address = static_cast<std::uint8_t>(s.address);
    p.model = model_hint(s);
    p.seed = static_cast<std::uint32_t>(c.sim.seed + i);  // distinct noise: equal sensors would look stuck
    p.wired = !(sim.empty_buses >> p.bus & 1U);
    parts.push_back(p);
    n = std::max(n, p.bus + 1);
  }
  wire_ = std::make_unique<drv::sim::SimWireArray>(parts, n, sim.shared_scl,
                                                  drv::BitBangTiming::for_rate(static_cast<std::uint32_t>(sim.clock_hz)));
  bus_ = &wire_->bus();
  wire_clock_.emplace(wire_->port(), sim.paced);
  for (std::size_t b = 0; b < n; ++b) names_.push_back("sim-wire" + std::to_string(b));
  description_ = "wire-level simulator, " + std::to_string(n) + " buses, SCL " + (sim.shared_scl ? "shared" : "per bus") +
                 ", bit-banged at " + num(sim.clock_hz / 1000) + " kHz" + (sim.paced ? "" : " in virtual time");

  std::vector<drv::sim::ScheduledFault> faults;
  for (const auto& f : c.sim.faults) {
    drv::sim::ScheduledFault sf;
    sf.part = static_cast<std::size_t>(f.sensor);
    sf.at_ns = static_cast<std::uint64_t>(f.t_s * 1e9);
    sf.kind = f.kind == fusion::Fault::Kind::Dead ? drv::sim::ScheduledFault::Kind::nack
                                                   : drv::sim::ScheduledFault::Kind::stuck_data;
    faults.push_back(sf);
  }
  faults_ = drv::sim::FaultSchedule(std::move(faults));
  if (sim.before_bring_up) {
    for (std::size_t i = 0; i < wire_->size(); ++i) sim.before_bring_up(wire_->mpu(i), static_cast<int>(i));
  }
}

void ArrayBackend::open_sim(const config::DaemonConfig& c) {
  std::size_t n = 0;
  for (const auto& s : c.sensors) n = std::max(n, static_cast<std::size_t>(s.bus) + 1);
  const drv::MpuModel model = c.sensors.empty() ? drv::MpuModel::mpu6050 : model_hint(c.sensors[0]);
  registers_ = std::make_unique<drv::sim::SimRegisterArray>(n, model);
  bus_ = &registers_->bus();
  for (std::size_t b = 0; b < n; ++b) names_.push_back("sim bus " + std::to_string(b));
  description_ = "register-level simulator, " + std::to_string(n) + " sensors (buses read in turn)";
}

std::uint64_t ArrayBackend::now() {
  if (wire_clock_) return wire_clock_->now();
  if (registers_) return virtual_clock_.now();
  return drv::monotonic_ns();
}

void ArrayBackend::sleep_until(std::uint64_t t) {
  if (wire_clock_) wire_clock_->sleep_until(t);
  else if (registers_) virtual_clock_.sleep_until(t);
  else drv::sleep_until_monotonic(t);
}

void ArrayBackend::settle() {
  if (wire_clock_) wire_clock_->settle();
}

void ArrayBackend::apply_faults(std::uint64_t now_ns) {
  if (faults_.empty()) return;
  faults_.apply(now_ns, [this](std::size_t i) -> drv::sim::SimMpu& { return wire_->mpu(i); });
}

void ArrayBackend::start_faults(std::uint64_t t0_ns) { faults_.start(t0_ns); }

drv::sim::SimMpu* ArrayBackend::sim_mpu(std::size_t i) {
  if (wire_ && i < wire_->size()) return &wire_->mpu(i);
  if (registers_ && i < registers_->size()) return &registers_->mpu(i);
  return nullptr;
}

const drv::BitBangStats* ArrayBackend::bitbang_stats() const {
  if (wire_) return &wire_->bus().stats();
  if (gpio_) return &gpio_->stats();
  return nullptr;
}

std::uint64_t ArrayBackend::port_calls() const {
  if (wire_) return wire_->port().calls();
  return gpio_port_ ? gpio_port_->calls() : 0;
}

}  // namespace imufuse::hardware
