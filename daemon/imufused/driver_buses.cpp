// The buses DriverSource's drivers run on: the libgpiod lines bit-banged in
// lockstep, the /dev/i2c-N adapters read in parallel, or the simulated wire.
// Kept apart from the read cycle: none of it runs after start(), and most of
// it turns a bad setting or adapter into an error naming its config key.
#include <sched.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "driver_source_impl.hpp"
#include "imufuse/drivers/sim/sim_bus_devices.hpp"
#include "log.hpp"

namespace imufuse::daemon {
namespace {

namespace drv = imufuse::drivers;
using config::Backend;
using driver_source_detail::fail;
using driver_source_detail::model_hint;

}  // namespace

std::size_t DriverSource::Impl::open_gpio() {
  const auto& g = cfg.gpio;
  drv::GpiodPortConfig pc;
  pc.chip = g.chip;
  pc.scl = g.scl;
  pc.sda = g.sda;
  if (use_int) pc.data_ready = g.int_lines;
  pc.pull_up = g.bias_pull_up;
  pc.consumer = "imufused";
  gpio_port = std::make_unique<drv::GpiodLinePort>();
  if (const auto r = gpio_port->open(pc); !r) {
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
  gpio_bus = std::make_unique<drv::BitBangBus<drv::GpiodLinePort>>(*gpio_port, timing);
  bus = gpio_bus.get();
  for (std::size_t b = 0; b < g.sda.size(); ++b) {
    bus_names.push_back(g.chip + ":sda=" + std::to_string(g.sda[b]) + ",scl=" +
                        std::to_string(g.scl[g.scl.size() == 1 ? 0 : b]));
  }
  return g.sda.size();
}

std::size_t DriverSource::Impl::open_i2cdev() {
  const auto& list = cfg.i2c_buses;
  std::vector<drv::I2cDevBus*> ptrs;
  for (std::size_t i = 0; i < list.size(); ++i) {
    const std::string key = "acquisition.i2cdev.buses[" + std::to_string(i) + "]: ";
    const std::string& path = list[i];
    DeviceClaim claim;
    if (claim.acquire(path) == EWOULDBLOCK)
      fail(key + path + " is in use by another imufused (or another program holding a lock on it); "
                 "two on one adapter would interleave their transfers");
    adapter_claims.push_back(std::move(claim));
    auto a = std::make_unique<drv::I2cDevBus>();
    if (const int rc = a->open(path); rc < 0) {
      const int err = -rc;
      if (err == ENOENT) fail(key + path + " not found (is i2c-dev loaded? modprobe i2c-dev)");
      if (err == EACCES || err == EPERM) fail(key + "permission denied opening " + path + " (add the user to group i2c)");
      if (err == EOPNOTSUPP) fail(key + path + ": adapter supports neither I2C_RDWR nor SMBus I2C-block reads");
      if (err == ENOTTY) fail(key + path + " is not an I2C adapter (I2C_FUNCS: " + std::strerror(err) + ")");
      fail(key + "cannot open " + path + ": " + std::strerror(err));
    }
    bus_names.push_back(path);
    ptrs.push_back(a.get());
    adapters.push_back(std::move(a));
  }
  i2c_bus = std::make_unique<drv::I2cDevParallelBus>(ptrs);
  bus = i2c_bus.get();
  return list.size();
}

void DriverSource::follow_acquisition_priority(int priority) {
  if (!impl_->i2c_bus) return;  // the other backends run in the caller's thread
  if (const int e = impl_->i2c_bus->set_worker_scheduling(SCHED_FIFO, priority)) {
    log_warning("realtime.priority = %d: the i2cdev adapter threads cannot have SCHED_FIFO (%s); "
                "the cycle may wait behind normal threads",
                priority, std::strerror(e));
  }
}

std::size_t DriverSource::Impl::open_sim_wire() {
  std::size_t n = 0;
  for (const auto& s : cfg.sensors) n = std::max(n, static_cast<std::size_t>(s.bus) + 1);
  std::array<drv::sim::SimBusDevices*, drv::kMaxBuses> shared{};
  std::array<drv::sim::SimI2cDevice*, drv::kMaxBuses> devices{};
  for (std::size_t i = 0; i < cfg.sensors.size(); ++i) {
    const auto& s = cfg.sensors[i];
    const auto seed = static_cast<std::uint32_t>(cfg.sim.seed + i);  // distinct noise: equal sensors would look stuck
    sim_mpus.push_back(std::make_unique<drv::sim::SimMpu>(model_hint(s), static_cast<std::uint8_t>(s.address), seed));
    const auto b = static_cast<std::size_t>(s.bus);
    if (sim.empty_buses >> b & 1U) continue;
    if (!devices[b]) {
      devices[b] = sim_mpus.back().get();
      continue;
    }
    if (!shared[b]) {
      auto d = std::make_unique<drv::sim::SimBusDevices>();
      shared[b] = d.get();
      sim_shared.push_back(std::move(d));
      shared[b]->add(devices[b]);
      devices[b] = shared[b];
    }
    shared[b]->add(sim_mpus.back().get());
  }
  wire_port = std::make_unique<drv::sim::SimWirePort>(std::span(devices.data(), n), sim.shared_scl);
  wire_bus = std::make_unique<drv::BitBangBus<drv::sim::SimWirePort>>(
      *wire_port, drv::BitBangTiming::for_rate(static_cast<std::uint32_t>(sim.clock_hz)));
  bus = wire_bus.get();
  for (std::size_t b = 0; b < n; ++b) bus_names.push_back("sim-wire" + std::to_string(b));
  catch_up_virtual();  // virtual time starts at CLOCK_MONOTONIC now

  wire_faults = cfg.sim.faults;
  wire_fault_done.assign(wire_faults.size(), false);
  if (sim.before_bring_up) {
    for (std::size_t i = 0; i < sim_mpus.size(); ++i) sim.before_bring_up(*sim_mpus[i], static_cast<int>(i));
  }
  return n;
}

std::size_t DriverSource::Impl::open_backend() {
  switch (cfg.backend) {
    case Backend::Gpio: return open_gpio();
    case Backend::I2cDev: return open_i2cdev();
    case Backend::SimWire: return open_sim_wire();
    case Backend::Sim: break;
  }
  fail(std::string("acquisition.backend: '") + config::backend_name(cfg.backend) + "' is not a driver backend");
}

}  // namespace imufuse::daemon
