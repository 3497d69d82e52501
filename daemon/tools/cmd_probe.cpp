// imufuse probe: find the sensors on every bus of a backend, bring them up
// with the daemon's driver, print what they are and a few lockstep samples.
#include <time.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cinttypes>
#include <cstdio>
#include <cstring>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <sstream>
#include <string>
#include <vector>

#include "cli_options.hpp"
#include "commands.hpp"
#include "imufuse/drivers/bitbang_bus.hpp"
#include "imufuse/drivers/gpiod_line_port.hpp"
#include "imufuse/drivers/i2c_dev_bus.hpp"
#include "imufuse/drivers/i2c_dev_parallel_bus.hpp"
#include "imufuse/drivers/monotonic_clock.hpp"
#include "imufuse/drivers/sensor_array.hpp"
#include "imufuse/drivers/sim/sim_arrays.hpp"
#include "imufuse/drivers/sim/vcd_trace.hpp"
#include "imufuse/drivers/sim/virtual_clock.hpp"
#include "quote.hpp"

namespace imufuse::tools {
namespace {

namespace drv = imufuse::drivers;

constexpr const char* kCmd = "probe";
constexpr const char* kSynopsis =
    "imufuse probe --backend SPEC [--trace-vcd FILE] [--samples N] [--rate HZ]\n"
    "         [--clock HZ] [--model MODEL] [--magnetometer] [--sim-fault BUS:KIND ...]\n\n"
    "Finds the MPU on every bus of the backend, brings it up with the daemon's driver\n"
    "and prints its model, WHO_AM_I, configuration and a few decoded samples with\n"
    "their CLOCK_MONOTONIC bus timestamps and the skew between the sensors.\n\n"
    "SPEC is one of\n"
    "  gpio:CHIP:scl=A[,B..]:sda=C,D,E,F[:int=G,H,..][:pullup]\n"
    "                      lockstep bit-banged I2C on libgpiod lines (one SCL shared,\n"
    "                      or one per bus; INT lines time the samples)\n"
    "  i2c:/dev/i2c-1,/dev/i2c-2,...   kernel adapters, read in parallel\n"
    "  sim[:N]             N (default 4) register-level simulated sensors\n"
    "  sim-wire[:N][:shared-scl]\n"
    "                      N simulated sensors on simulated wires, bit-banged in\n"
    "                      virtual time; --trace-vcd writes the lines for sigrok\n"
    "--sim-fault KIND: nack, whoami, stuck, busy, reset (after bring-up),\n"
    "  sda-low and stretch (sim-wire only).";

struct Options {
  std::string backend, trace;
  int samples = 5;
  unsigned rate = 200;
  unsigned clock_hz = 400000;
  std::string model = "mpu9150";
  bool magnetometer = false;
  std::vector<std::string> faults;
};

struct Failure {
  std::string message;
  int status;
};

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  for (std::string item; std::getline(ss, item, sep);) out.push_back(item);
  return out;
}

bool parse_offsets(const std::string& list, std::vector<unsigned>& out) {
  for (const auto& item : split(list, ',')) {
    char* end = nullptr;
    const unsigned long v = std::strtoul(item.c_str(), &end, 10);
    if (item.empty() || *end || v > 1023) return false;
    out.push_back(static_cast<unsigned>(v));
  }
  return !out.empty();
}

// Everything a backend is: the parallel bus, a clock, a way to wait, and
// whatever owns the hardware behind them.
struct Backend {
  std::string description;
  std::unique_ptr<drv::sim::SimRegisterArray> sim;
  std::unique_ptr<drv::sim::SimWireArray> wire;
  std::unique_ptr<drv::sim::VcdTrace> trace;
  std::vector<std::unique_ptr<drv::I2cDevBus>> adapters;
  std::unique_ptr<drv::I2cDevParallelBus> i2c;
  std::unique_ptr<drv::GpiodLinePort> gpio_port;
  std::unique_ptr<drv::BitBangBus<drv::GpiodLinePort>> gpio;
  drv::ParallelBus* bus = nullptr;
  std::vector<std::string> bus_names;

  // The engine's clock: virtual time on the simulators (the register-level
  // one costs no time at all), CLOCK_MONOTONIC on hardware.
  std::uint64_t now() const {
    if (wire) return wire->port().now_ns();
    return sim ? sim_clock.now() : drv::monotonic_ns();
  }
  void sleep_until(std::uint64_t t) {
    if (wire) {
      wire->sleep_until(t);
    } else if (sim) {
      sim_clock.sleep_until(t);
    } else {
      const timespec ts{static_cast<time_t>(t / 1000000000ULL), static_cast<long>(t % 1000000000ULL)};
      while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
      }
    }
  }
  drv::sim::VirtualClock sim_clock;

  const drv::BitBangStats* bitbang_stats() const {
    if (wire) return &wire->bus().stats();
    if (gpio) return &gpio->stats();
    return nullptr;
  }
  std::uint64_t port_calls() const {
    if (wire) return wire->port().calls();
    return gpio_port ? gpio_port->calls() : 0;
  }
};

std::optional<Failure> open_gpio(const std::vector<std::string>& parts, const Options& o, Backend& be) {
  if (parts.size() < 2 || parts[1].empty()) return Failure{"gpio backend needs a chip: gpio:CHIP:scl=..:sda=..", kExitUsage};
  drv::GpiodPortConfig c;
  c.chip = parts[1];
  for (std::size_t i = 2; i < parts.size(); ++i) {
    const auto& p = parts[i];
    bool ok = true;
    if (p.rfind("scl=", 0) == 0) ok = parse_offsets(p.substr(4), c.scl);
    else if (p.rfind("sda=", 0) == 0) ok = parse_offsets(p.substr(4), c.sda);
    else if (p.rfind("int=", 0) == 0) ok = parse_offsets(p.substr(4), c.data_ready);
    else if (p == "pullup") c.pull_up = true;
    else ok = false;
    if (!ok) return Failure{"bad gpio backend part " + codec::quote(p), kExitUsage};
  }
  if (c.scl.empty() || c.sda.empty()) return Failure{"gpio backend needs scl= and sda= lines", kExitUsage};
  be.gpio_port = std::make_unique<drv::GpiodLinePort>();
  if (const auto r = be.gpio_port->open(c); !r) {
    return Failure{r.message, r.error == drv::GpiodError::bad_config ? kExitUsage : kExitNoInput};
  }
  be.gpio = std::make_unique<drv::BitBangBus<drv::GpiodLinePort>>(*be.gpio_port, drv::BitBangTiming::for_rate(o.clock_hz));
  be.bus = be.gpio.get();
  for (std::size_t b = 0; b < c.sda.size(); ++b) {
    be.bus_names.push_back("sda " + std::to_string(c.sda[b]) + " scl " + std::to_string(c.scl[c.scl.size() == 1 ? 0 : b]));
  }
  be.description = "bit-banged I2C on " + c.chip + ", " + std::to_string(c.sda.size()) + " buses, SCL " +
                   (c.scl.size() == 1 ? "shared" : "per bus") + ", target " + std::to_string(o.clock_hz / 1000) + " kHz";
  return std::nullopt;
}

std::optional<Failure> open_i2c(const std::string& list, Backend& be) {
  std::vector<drv::I2cDevBus*> ptrs;
  for (const auto& path : split(list, ',')) {
    auto bus = std::make_unique<drv::I2cDevBus>();
    if (const int rc = bus->open(path); rc < 0) {
      const int err = -rc;
      if (err == ENOENT) return Failure{path + " not found (is i2c-dev loaded? modprobe i2c-dev)", kExitNoInput};
      if (err == EACCES || err == EPERM) return Failure{"permission denied opening " + path + " (add the user to group i2c)", kExitNoInput};
      if (err == EOPNOTSUPP) return Failure{path + ": adapter supports neither I2C_RDWR nor SMBus I2C-block reads", kExitNoInput};
      return Failure{"cannot open " + path + ": " + std::strerror(err), kExitNoInput};
    }
    be.bus_names.push_back(path + " (" + drv::i2c_method_name(bus->method()) + ")");
    ptrs.push_back(bus.get());
    be.adapters.push_back(std::move(bus));
  }
  if (ptrs.empty() || ptrs.size() > drv::kMaxBuses) return Failure{"i2c backend needs 1 to 8 adapters", kExitUsage};
  be.i2c = std::make_unique<drv::I2cDevParallelBus>(ptrs);
  be.bus = be.i2c.get();
  be.description = "/dev/i2c-N, " + std::to_string(ptrs.size()) + " adapters, one worker thread each";
  return std::nullopt;
}

std::optional<Failure> open_backend(const Options& o, drv::MpuModel model, Backend& be) {
  const auto parts = split(o.backend, ':');
  const std::string kind = parts.empty() ? "" : parts[0];
  if (kind == "gpio") return open_gpio(parts, o, be);
  if (kind == "i2c") {
    const auto list = o.backend.size() > 4 ? o.backend.substr(4) : "";
    if (list.empty()) return Failure{"i2c backend needs adapters: i2c:/dev/i2c-1,...", kExitUsage};
    return open_i2c(list, be);
  }
  if (kind != "sim" && kind != "sim-wire") return Failure{"unknown backend " + codec::quote(o.backend), kExitUsage};
  std::size_t n = 4;
  bool shared = false;
  for (std::size_t i = 1; i < parts.size(); ++i) {
    if (parts[i] == "shared-scl" && kind == "sim-wire") {
      shared = true;
    } else {
      n = std::strtoul(parts[i].c_str(), nullptr, 10);
      if (n < 1 || n > drv::kMaxBuses) return Failure{"bad simulated bus count " + codec::quote(parts[i]), kExitUsage};
    }
  }
  for (std::size_t b = 0; b < n; ++b) be.bus_names.push_back(kind + " bus " + std::to_string(b));
  if (kind == "sim") {
    be.sim = std::make_unique<drv::sim::SimRegisterArray>(n, model);
    be.bus = &be.sim->bus();
    be.description = "register-level simulator, " + std::to_string(n) + " sensors (buses read in turn)";
    return std::nullopt;
  }
  be.wire = std::make_unique<drv::sim::SimWireArray>(n, model, shared, drv::BitBangTiming::for_rate(o.clock_hz));
  be.bus = &be.wire->bus();
  be.description = "wire-level simulator, " + std::to_string(n) + " buses, SCL " + (shared ? "shared" : "per bus") +
                   ", bit-banged at " + std::to_string(o.clock_hz / 1000) + " kHz in virtual time";
  if (!o.trace.empty()) {
    be.trace = std::make_unique<drv::sim::VcdTrace>();
    if (!be.trace->open(o.trace, n)) return Failure{"cannot write " + o.trace + ": " + std::strerror(errno), kExitCantCreate};
    be.wire->port().set_trace(be.trace.get());
  }
  return std::nullopt;
}

drv::sim::SimMpu* sim_mpu(Backend& be, std::size_t b) {
  if (be.sim && b < be.sim->size()) return &be.sim->mpu(b);
  if (be.wire && b < be.wire->size()) return &be.wire->mpu(b);
  return nullptr;
}

// Faults before bring-up; "reset" is returned for after it.
std::optional<Failure> inject_faults(const Options& o, Backend& be, std::vector<std::size_t>& resets) {
  for (const auto& f : o.faults) {
    const auto colon = f.find(':');
    char* end = nullptr;
    const unsigned long b = std::strtoul(f.c_str(), &end, 10);
    if (colon == std::string::npos || end != f.c_str() + colon) return Failure{"bad --sim-fault " + codec::quote(f) + " (BUS:KIND)", kExitUsage};
    drv::sim::SimMpu* mpu = sim_mpu(be, b);
    if (!mpu) return Failure{"--sim-fault needs a simulated backend and an existing bus", kExitUsage};
    const std::string kind = f.substr(colon + 1);
    if (kind == "nack") mpu->faults().nack = true;
    else if (kind == "whoami") mpu->faults().who_am_i = 0x12;
    else if (kind == "stuck") mpu->faults().stuck_data = true;
    else if (kind == "busy") mpu->faults().bus_busy = true;
    else if (kind == "reset") resets.push_back(b);
    else if (kind == "stretch" && be.wire) mpu->faults().stretch_ns = 2000;
    else if (kind == "sda-low" && be.wire) be.wire->port().slave(b)->hold_sda_low(5);
    else return Failure{"unknown --sim-fault kind " + codec::quote(kind) + " for this backend", kExitUsage};
  }
  return std::nullopt;
}

const char* reg_name(std::uint8_t reg) {
  namespace r = drv::mpu::reg;
  switch (reg) {
    case r::PWR_MGMT_1: return "PWR_MGMT_1";
    case r::PWR_MGMT_2: return "PWR_MGMT_2";
    case r::SMPLRT_DIV: return "SMPLRT_DIV";
    case r::CONFIG: return "CONFIG";
    case r::GYRO_CONFIG: return "GYRO_CONFIG";
    case r::ACCEL_CONFIG: return "ACCEL_CONFIG";
    case r::ACCEL_CONFIG2: return "ACCEL_CONFIG2";
    case r::USER_CTRL: return "USER_CTRL";
    case r::INT_PIN_CFG: return "INT_PIN_CFG";
    case r::INT_ENABLE: return "INT_ENABLE";
  }
  return "?";
}

std::string failure_text(const drv::MpuDriver& d) {
  const drv::MpuCounters& c = d.counters();
  char buf[200];
  switch (d.failure()) {
    case drv::MpuFailure::wrong_who_am_i:
      std::snprintf(buf, sizeof buf, "answers at 0x%02X but WHO_AM_I is 0x%02X, not an MPU-60x0/9150/6500/9250/9255",
                    d.address(), d.who_am_i());
      return buf;
    case drv::MpuFailure::config_rejected: return "configuration does not read back (register_mismatch)";
    case drv::MpuFailure::no_answer:
    case drv::MpuFailure::none: break;
  }
  std::snprintf(buf, sizeof buf, "no sensor answers at 0x%02X (%" PRIu64 " NACKs, %" PRIu64 " failed transfers)",
                d.address(), c.nack, c.bad_transfer);
  return buf;
}

void print_sensor(std::size_t b, const Backend& be, const drv::MpuDriver& d) {
  const auto& info = drv::mpu_model_info(d.model());
  const auto& s = d.settings();
  std::printf("bus %zu [%s]: %s, WHO_AM_I 0x%02X, address 0x%02X\n", b, be.bus_names[b].c_str(), info.name,
              d.who_am_i(), d.address());
  std::printf("  config (written, read back, verified):");
  for (const auto& e : d.config().entries()) std::printf(" %s=0x%02X", reg_name(e.reg), e.value);
  std::printf("\n  %.1f Hz, DLPF_CFG %d, gyro %.4g LSB/(deg/s), accel %.0f LSB/g, temp raw/%.2f%+.2f C\n",
              d.config().sample_rate_hz(), s.dlpf_cfg, drv::gyro_lsb_per_dps(s.gyro_range),
              drv::accel_lsb_per_g(s.accel_range), info.temp_lsb_per_c, info.temp_offset_c);
  if (d.has_magnetometer()) {
    const auto& a = d.magnetometer_asa();
    std::printf("  AK8975 at 0x0C via bypass, ASA %u %u %u\n", a[0], a[1], a[2]);
  }
}

// Why a bus gave no sample: its transfer, or, when the transfer was fine, the
// driver (frozen data makes it reset the part; a part being brought up).
std::string no_sample_reason(const drv::MpuSample& s, const drv::MpuDriver* d, std::uint64_t& stuck) {
  if (s.status != drv::BusStatus::ok || !d) return drv::bus_status_name(s.status);
  if (d->counters().stuck != stuck) {
    stuck = d->counters().stuck;
    return "frozen data: the same 14 bytes " + std::to_string(d->settings().frozen_samples) +
           " times; the part is being reset";
  }
  return std::string("the sensor is not running: ") + drv::mpu_state_name(d->state());
}

void print_counters(std::size_t b, const drv::MpuCounters& c) {
  std::printf("  bus %zu:", b);
  for (const drv::MpuCounterField& f : drv::kMpuCounterFields) std::printf(" %s %" PRIu64, f.name, c.*f.member);
  std::printf("\n");
}

int run(const Options& o) {
  const auto model = drv::parse_mpu_model(o.model.c_str());
  if (!model) return fail(kCmd, "unknown --model " + codec::quote(o.model), kExitUsage);
  Backend be;
  if (auto f = open_backend(o, *model, be)) return fail(kCmd, f->message, f->status);
  std::vector<std::size_t> resets;
  if (auto f = inject_faults(o, be, resets)) return fail(kCmd, f->message, f->status);

  const std::size_t n = be.bus->bus_count();
  drv::MpuSettings settings;
  settings.sample_rate_hz = o.rate;
  settings.magnetometer = o.magnetometer;
  const auto specs = drv::one_sensor_per_bus(n, *model, settings);
  drv::SensorArray sensors(*be.bus, std::span(specs.data(), n));
  std::printf("backend: %s\n", be.description.c_str());
  sensors.bring_up(be);

  int missing = 0;
  for (std::size_t b = 0; b < n; ++b) {
    const auto& d = sensors.driver(b);
    if (d.running()) {
      print_sensor(b, be, d);
    } else {
      ++missing;
      std::fprintf(stderr, "imufuse probe: bus %zu [%s]: %s\n", b, be.bus_names[b].c_str(), failure_text(sensors.driver(b)).c_str());
    }
  }
  for (std::size_t b : resets) sim_mpu(be, b)->silent_reset();

  const drv::BitBangStats before = be.bitbang_stats() ? *be.bitbang_stats() : drv::BitBangStats{};
  const std::uint64_t calls_before = be.port_calls();
  const auto period = static_cast<std::uint64_t>(1e9 / o.rate);
  std::vector<drv::MpuSample> out(n);
  std::vector<std::uint64_t> stuck(n);  // each driver's stuck count, to tell when it changes
  for (std::size_t b = 0; b < n; ++b) stuck[b] = sensors.counters(b).stuck;
  std::uint64_t next = be.now();
  const std::size_t int_lines = be.gpio_port ? be.gpio_port->data_ready_count() : 0;
  std::vector<std::uint64_t> int_stamps(int_lines);
  for (int i = 0; i < o.samples && sensors.running_mask(); ++i) {
    if (int_lines) {
      // Data-ready edges time the sample when INT lines are wired; the kernel stamps them.
      const int fired = be.gpio_port->wait_data_ready(2 * period, int_stamps);
      if (fired < 0) return fail(kCmd, std::string("waiting for INT: ") + std::strerror(-fired), kExitNoInput);
      std::printf("data ready: mask 0x%x", static_cast<unsigned>(fired));
      for (std::size_t k = 0; k < int_lines; ++k) {
        if (fired >> k & 1) std::printf("  int%zu %.6f s", k, int_stamps[k] / 1e9);
      }
      std::printf("\n");
    }
    const std::uint32_t valid = sensors.read(out);
    std::printf("sample %d: skew %" PRIu64 " ns over %d sensors\n", i, sensors.last_skew_ns(),
                __builtin_popcount(valid));
    for (std::size_t b = 0; b < n; ++b) {
      const auto& s = out[b];
      if (s.status == drv::BusStatus::inactive) continue;
      if (!s.valid) {
        std::printf("  bus %zu: no sample (%s)\n", b, no_sample_reason(s, &sensors.driver(b), stuck[b]).c_str());
        continue;
      }
      std::printf("  bus %zu: t %" PRIu64 ".%09" PRIu64 " s +%.1f us  gyro %+.5f %+.5f %+.5f rad/s  accel %+.4f %+.4f %+.4f m/s^2  %.2f C\n",
                  b, s.t_start_ns / std::uint64_t{1000000000}, s.t_start_ns % std::uint64_t{1000000000}, (s.t_end_ns - s.t_start_ns) / 1e3,
                  s.gyro[0], s.gyro[1], s.gyro[2], s.accel[0], s.accel[1], s.accel[2], s.temp_c);
    }
    // Sensors that fell out (a silent reset found by the re-check) come back up.
    sensors.recover(be.now());
    next += period;
    if (!int_lines) be.sleep_until(next);
  }
  if (const auto* st = be.bitbang_stats()) {
    const std::uint64_t bits = st->bits - before.bits;
    const std::uint64_t ns = st->bit_time_ns - before.bit_time_ns;
    std::printf("bit-bang: %.1f kHz achieved (target %u kHz), %.2f port calls per bit, %" PRIu64 " stretches, %" PRIu64
                " recoveries\n",
                ns ? bits * 1e6 / ns : 0.0, o.clock_hz / 1000,
                bits ? static_cast<double>(be.port_calls() - calls_before) / bits : 0.0, st->stretches - before.stretches,
                st->recoveries);
  }
  if (be.i2c) std::printf("i2c: worst start skew between adapters %.1f us\n", be.i2c->max_skew_ns() / 1e3);
  std::printf("counters:\n");
  for (std::size_t b = 0; b < n; ++b) print_counters(b, sensors.counters(b));
  if (be.trace) {
    be.wire->port().set_trace(nullptr);
    be.trace->close();
  }
  if (missing) {
    return fail(kCmd, std::to_string(missing) + " of " + std::to_string(n) + " sensors did not come up", kExitNoInput);
  }
  return kExitOk;
}

}  // namespace

int cmd_probe(int argc, char** argv) {
  Options o;
  po::options_description desc("options");
  desc.add_options()
      ("backend,b", po::value(&o.backend)->required(), "gpio:..., i2c:..., sim[:N] or sim-wire[:N][:shared-scl]")
      ("trace-vcd", po::value(&o.trace), "sim-wire: write the bus lines as VCD (sigrok-cli -I vcd)")
      ("samples,n", po::value(&o.samples)->default_value(5), "lockstep samples to read and print")
      ("rate", po::value(&o.rate)->default_value(200), "sample rate, Hz (SMPLRT_DIV)")
      ("clock", po::value(&o.clock_hz)->default_value(400000), "bit-bang SCL target, Hz (100000 or 400000)")
      ("model", po::value(&o.model)->default_value("mpu9150"),
       "expected part, picks among the WHO_AM_I 0x68 parts; the simulators' part")
      ("magnetometer", po::bool_switch(&o.magnetometer),
       "MPU-9150: find the AK8975 through the I2C bypass and read its sensitivity adjustment (ASA); "
       "the field itself is not read yet")
      ("sim-fault", po::value(&o.faults)->composing(), "BUS:KIND fault for a simulated bus (see above)");
  po::variables_map vm;
  if (auto status = parse_options(argc, argv, kSynopsis, desc, vm)) return *status;
  if (o.samples < 0 || o.rate < 4 || o.rate > 1000) return fail(kCmd, "--samples >= 0 and --rate 4..1000 Hz", kExitUsage);
  if (!o.trace.empty() && o.backend.rfind("sim-wire", 0) != 0) {
    return fail(kCmd, "--trace-vcd needs the sim-wire backend", kExitUsage);
  }
  return run(o);
}

}  // namespace imufuse::tools
