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
#include "array_backend.hpp"
#include "array_setup.hpp"
#include "daemon_config.hpp"
#include "imufuse/drivers/sensor_array.hpp"
#include "imufuse/drivers/sim/vcd_trace.hpp"
#include "quote.hpp"

namespace imufuse::tools {
namespace {

namespace drv = imufuse::drivers;

constexpr const char* kCmd = "probe";
constexpr const char* kSynopsis =
    "imufuse probe (--backend SPEC | --config FILE) [--trace-vcd FILE] [--samples N]\n"
    "         [--rate HZ] [--clock HZ] [--model MODEL] [--magnetometer]\n"
    "         [--sim-fault SENSOR:KIND ...]\n\n"
    "Finds the MPUs, brings them up with the daemon's engine and prints their model,\n"
    "WHO_AM_I, configuration and a few decoded samples with their CLOCK_MONOTONIC bus\n"
    "timestamps and the skew between the sensors. --config reads imufused.conf's\n"
    "[acquisition] and [[sensor]] tables as the daemon does; SPEC is the short form,\n"
    "one sensor a bus:\n"
    "  gpio:CHIP:scl=A[,B..]:sda=C,D,E,F[:int=G,H,..][:pullup]\n"
    "                      lockstep bit-banged I2C on libgpiod lines (one SCL shared,\n"
    "                      or one per bus; INT lines time the samples)\n"
    "  i2c:/dev/i2c-1,/dev/i2c-2,...   kernel adapters, read in parallel\n"
    "  sim[:N]             N (default 4) register-level simulated sensors\n"
    "  sim-wire[:N][:shared-scl]\n"
    "                      N simulated sensors on simulated wires, bit-banged in\n"
    "                      virtual time; --trace-vcd writes the lines for sigrok\n"
    "--sim-fault KIND: nack, whoami, stuck, busy, reset (after bring-up),\n"
    "  sda-low and stretch (sim-wire only); SENSOR is the bus with --backend.";

struct Options {
  std::string backend, config, trace;
  int samples = 5;
  unsigned rate = 200;
  unsigned clock_hz = 400000;
  std::string model = "mpu9150";
  bool magnetometer = false;
  std::vector<std::string> faults;
};

// The config probe runs, from --config or --backend, with probe's options in it.
struct Setup {
  config::DaemonConfig config;
  hardware::SimWireOptions sim;
  bool from_spec = false;
};

std::optional<Setup> make_setup(const Options& o, int& status) {
  Setup su;
  try {
    if (!o.config.empty()) {
      su.config = config::load_config_file(o.config);
    } else {
      config::BackendSpec spec = config::parse_backend_spec(o.backend);
      su.config = std::move(spec.config);
      su.sim.shared_scl = spec.shared_scl;
      su.from_spec = true;
      su.config.rate_hz = o.rate;
      su.config.gpio.clock_hz = o.clock_hz;
      for (auto& s : su.config.sensors) {
        s.model = o.model;
        s.magnetometer = o.magnetometer;
      }
    }
    config::check_acquisition(su.config);
  } catch (const config::ConfigError& e) {
    status = fail(kCmd, e.what(), o.config.empty() ? kExitUsage : kExitConfig);
    return std::nullopt;
  }
  su.sim.clock_hz = su.config.backend == config::Backend::Gpio ? su.config.gpio.clock_hz : o.clock_hz;
  su.sim.paced = false;  // virtual time: bring-up takes no real time
  return su;
}

// Faults before bring-up on sensor i's simulated part; "reset" is returned for after it.
int inject_faults(const Options& o, hardware::ArrayBackend& be, std::vector<std::size_t>& resets) {
  for (const auto& f : o.faults) {
    const auto colon = f.find(':');
    char* end = nullptr;
    const unsigned long i = std::strtoul(f.c_str(), &end, 10);
    if (colon == std::string::npos || end != f.c_str() + colon)
      return fail(kCmd, "bad --sim-fault " + codec::quote(f) + " (SENSOR:KIND)", kExitUsage);
    drv::sim::SimMpu* mpu = be.sim_mpu(i);
    if (!mpu) return fail(kCmd, "--sim-fault needs a simulated backend and an existing sensor", kExitUsage);
    const std::string kind = f.substr(colon + 1);
    drv::sim::SimWirePort* wire = be.wire_port();
    if (kind == "nack") mpu->faults().nack = true;
    else if (kind == "whoami") mpu->faults().who_am_i = 0x12;
    else if (kind == "stuck") mpu->faults().stuck_data = true;
    else if (kind == "busy") mpu->faults().bus_busy = true;
    else if (kind == "reset") resets.push_back(i);
    else if (kind == "stretch" && wire) mpu->faults().stretch_ns = 2000;
    else if (kind == "sda-low" && wire) wire->slave(i)->hold_sda_low(5);
    else return fail(kCmd, "unknown --sim-fault kind " + codec::quote(kind) + " for this backend", kExitUsage);
  }
  return kExitOk;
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

void print_sensor(const std::string& label, const drv::MpuDriver& d) {
  const auto& info = drv::mpu_model_info(d.model());
  const auto& s = d.settings();
  std::printf("%s: %s, WHO_AM_I 0x%02X, address 0x%02X\n", label.c_str(), info.name, d.who_am_i(), d.address());
  std::printf("  config (written, read back, verified):");
  const drv::MpuConfigTable table = d.config();
  for (const auto& e : table.entries()) std::printf(" %s=0x%02X", reg_name(e.reg), e.value);
  std::printf("\n  %.1f Hz, DLPF_CFG %d, gyro %.4g LSB/(deg/s), accel %.0f LSB/g, temp raw/%.2f%+.2f C\n",
              table.sample_rate_hz(), s.dlpf_cfg, drv::gyro_lsb_per_dps(s.gyro_range),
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

void print_counters(const char* what, std::size_t i, const drv::MpuCounters& c) {
  std::printf("  %s %zu:", what, i);
  for (const drv::MpuCounterField& f : drv::kMpuCounterFields) std::printf(" %s %" PRIu64, f.name, c.*f.member);
  std::printf("\n");
}

int run(const Options& o) {
  if (!drv::parse_mpu_model(o.model.c_str())) return fail(kCmd, "unknown --model " + codec::quote(o.model), kExitUsage);
  int status = kExitOk;
  std::optional<Setup> su = make_setup(o, status);
  if (!su) return status;
  const config::DaemonConfig& cfg = su->config;
  if (!o.trace.empty() && cfg.backend != config::Backend::SimWire)
    return fail(kCmd, "--trace-vcd needs the sim-wire backend", kExitUsage);
  std::unique_ptr<hardware::ArrayBackend> backend;
  try {
    backend = std::make_unique<hardware::ArrayBackend>(cfg, su->sim);
  } catch (const std::runtime_error& e) {
    return fail(kCmd, e.what(), kExitNoInput);
  }
  hardware::ArrayBackend& be = *backend;
  std::unique_ptr<drv::sim::VcdTrace> trace;
  if (!o.trace.empty()) {
    trace = std::make_unique<drv::sim::VcdTrace>();
    if (!trace->open(o.trace, be.bus_count())) return fail(kCmd, "cannot write " + o.trace + ": " + std::strerror(errno), kExitCantCreate);
    be.wire_port()->set_trace(trace.get());
  }
  std::vector<std::size_t> resets;
  if (const int st = inject_faults(o, be, resets)) return st;

  const std::size_t n = cfg.sensors.size();
  // With --backend sensor i is bus i, and is named so; with --config as the daemon names it.
  auto label = [&](std::size_t i) {
    const std::string& bus = be.bus_name(static_cast<std::size_t>(cfg.sensors[i].bus));
    if (su->from_spec) return "bus " + std::to_string(i) + " [" + bus + "]";
    return hardware::sensor_label(cfg.sensors[i], i, bus);
  };
  const char* unit = su->from_spec ? "bus" : "sensor";
  const auto specs = hardware::sensor_specs(cfg);
  drv::SensorArray sensors(be.bus(), std::span(specs.data(), n));
  std::printf("backend: %s\n", be.description().c_str());
  sensors.bring_up(be);

  int missing = 0;
  for (std::size_t i = 0; i < n; ++i) {
    // probe reports whatever part answers; --config also holds it to sensor[i].model.
    const std::string why = hardware::sensor_problem(sensors, i, su->from_spec ? "auto" : cfg.sensors[i].model);
    if (why.empty()) {
      print_sensor(label(i), sensors.driver(i));
    } else {
      ++missing;
      std::fprintf(stderr, "imufuse probe: %s: %s\n", label(i).c_str(), why.c_str());
    }
  }
  for (std::size_t i : resets) be.sim_mpu(i)->silent_reset();

  const drv::BitBangStats before = be.bitbang_stats() ? *be.bitbang_stats() : drv::BitBangStats{};
  const std::uint64_t calls_before = be.port_calls();
  const auto period = static_cast<std::uint64_t>(1e9 / cfg.rate_hz);
  std::vector<drv::MpuSample> out(n);
  std::vector<drv::MagSample> mag(n);
  std::vector<std::uint64_t> stuck(n);  // each driver's stuck count, to tell when it changes
  for (std::size_t i = 0; i < n; ++i) stuck[i] = sensors.counters(i).stuck;
  be.start_faults(be.now());
  std::uint64_t next = be.now();
  drv::GpiodLinePort* gpio = be.gpio_port();
  const std::size_t int_lines = gpio ? gpio->data_ready_count() : 0;
  std::vector<std::uint64_t> int_stamps(int_lines);
  for (int k = 0; k < o.samples && sensors.running_mask(); ++k) {
    if (int_lines) {
      // Data-ready edges time the sample when INT lines are wired; the kernel stamps them.
      const int fired = gpio->wait_data_ready(2 * period, int_stamps);
      if (fired < 0) return fail(kCmd, std::string("waiting for INT: ") + std::strerror(-fired), kExitNoInput);
      std::printf("data ready: mask 0x%x", static_cast<unsigned>(fired));
      for (std::size_t j = 0; j < int_lines; ++j) {
        if (fired >> j & 1) std::printf("  int%zu %.6f s", j, int_stamps[j] / 1e9);
      }
      std::printf("\n");
    }
    be.apply_faults(be.now());
    const std::uint32_t valid = sensors.read(out);
    const std::uint32_t fields = sensors.read_magnetometers(be.now(), mag);
    std::printf("sample %d: skew %" PRIu64 " ns over %d sensors\n", k, sensors.last_skew_ns(), __builtin_popcount(valid));
    for (std::size_t i = 0; i < n; ++i) {
      const auto& s = out[i];
      if (s.status == drv::BusStatus::inactive) continue;
      if (!s.valid) {
        std::printf("  %s %zu: no sample (%s)\n", unit, i, no_sample_reason(s, &sensors.driver(i), stuck[i]).c_str());
        continue;
      }
      std::printf("  %s %zu: t %" PRIu64 ".%09" PRIu64 " s +%.1f us  gyro %+.5f %+.5f %+.5f rad/s  accel %+.4f %+.4f %+.4f m/s^2  %.2f C\n",
                  unit, i, s.t_start_ns / std::uint64_t{1000000000}, s.t_start_ns % std::uint64_t{1000000000},
                  (s.t_end_ns - s.t_start_ns) / 1e3, s.gyro[0], s.gyro[1], s.gyro[2], s.accel[0], s.accel[1],
                  s.accel[2], s.temp_c);
      if (fields >> i & 1U)
        std::printf("  %s %zu: mag %+.2f %+.2f %+.2f uT\n", unit, i, mag[i].field[0] * 1e6, mag[i].field[1] * 1e6,
                    mag[i].field[2] * 1e6);
    }
    // Sensors that fell out (a silent reset found by the re-check) come back up.
    sensors.recover(be.now());
    next += period;
    if (!int_lines) be.sleep_until(next);
  }
  if (const auto* st = be.bitbang_stats()) {
    const std::uint64_t bits = st->bits - before.bits;
    const std::uint64_t ns = st->bit_time_ns - before.bit_time_ns;
    std::printf("bit-bang: %.1f kHz achieved (target %.0f kHz), %.2f port calls per bit, %" PRIu64 " stretches, %" PRIu64
                " recoveries\n",
                ns ? bits * 1e6 / ns : 0.0, su->sim.clock_hz / 1000,
                bits ? static_cast<double>(be.port_calls() - calls_before) / bits : 0.0, st->stretches - before.stretches,
                st->recoveries);
  }
  if (be.i2c()) std::printf("i2c: worst start skew between adapters %.1f us\n", be.i2c()->max_skew_ns() / 1e3);
  std::printf("counters:\n");
  for (std::size_t i = 0; i < n; ++i) print_counters(unit, i, sensors.counters(i));
  if (trace) {
    be.wire_port()->set_trace(nullptr);
    trace->close();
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
      ("backend,b", po::value(&o.backend), "gpio:..., i2c:..., sim[:N] or sim-wire[:N][:shared-scl]")
      ("config,c", po::value(&o.config), "an imufused.conf: its backend and [[sensor]] tables")
      ("trace-vcd", po::value(&o.trace), "sim-wire: write the bus lines as VCD (sigrok-cli -I vcd)")
      ("samples,n", po::value(&o.samples)->default_value(5), "lockstep samples to read and print")
      ("rate", po::value(&o.rate)->default_value(200), "sample rate, Hz (SMPLRT_DIV)")
      ("clock", po::value(&o.clock_hz)->default_value(400000), "bit-bang SCL target, Hz (100000 or 400000)")
      ("model", po::value(&o.model)->default_value("mpu9150"),
       "expected part, picks among the WHO_AM_I 0x68 parts; the simulators' part")
      ("magnetometer", po::bool_switch(&o.magnetometer),
       "MPU-9150: find the AK8975 through the I2C bypass, read its sensitivity adjustment (ASA), "
       "and print its field with the samples (uT, the MPU's axes)")
      ("sim-fault", po::value(&o.faults)->composing(), "SENSOR:KIND fault for a simulated sensor (see above)");
  po::variables_map vm;
  if (auto status = parse_options(argc, argv, kSynopsis, desc, vm)) return *status;
  if (o.samples < 0 || o.rate < 4 || o.rate > 1000) return fail(kCmd, "--samples >= 0 and --rate 4..1000 Hz", kExitUsage);
  if (o.backend.empty() == o.config.empty()) return fail(kCmd, "give one of --backend SPEC and --config FILE", kExitUsage);
  return run(o);
}

}  // namespace imufuse::tools
