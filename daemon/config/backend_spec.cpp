// `imufuse probe --backend SPEC`: the short form of an [acquisition] section
// and its sensors, one a bus. It becomes a DaemonConfig like any file does,
// so probe opens, brings up and reports exactly as the daemon would.
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

#include "daemon_config.hpp"
#include "quote.hpp"

namespace imufuse::config {
namespace {

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  for (std::string item; std::getline(ss, item, sep);) out.push_back(item);
  return out;
}

[[noreturn]] void bad(const std::string& why) { throw ConfigError("--backend: " + why); }

std::vector<unsigned> offsets(const std::string& part, const std::string& list) {
  std::vector<unsigned> out;
  for (const auto& item : split(list, ',')) {
    char* end = nullptr;
    const unsigned long v = std::strtoul(item.c_str(), &end, 10);
    if (item.empty() || *end || v > 1023) bad("bad gpio backend part " + codec::quote(part));
    out.push_back(static_cast<unsigned>(v));
  }
  if (out.empty()) bad("bad gpio backend part " + codec::quote(part));
  return out;
}

void one_sensor_per_bus(DaemonConfig& c, std::size_t buses) {
  c.sensors.assign(buses, SensorConfig{});
  for (std::size_t b = 0; b < buses; ++b) c.sensors[b].bus = static_cast<int>(b);
}

}  // namespace

BackendSpec parse_backend_spec(const std::string& spec) {
  BackendSpec out;
  DaemonConfig& c = out.config;
  c.source = "--backend " + spec;
  c.sensors.clear();
  const auto parts = split(spec, ':');
  const std::string kind = parts.empty() ? "" : parts[0];
  if (kind == "gpio") {
    if (parts.size() < 2 || parts[1].empty()) bad("the gpio backend needs a chip: gpio:CHIP:scl=..:sda=..");
    c.backend = Backend::Gpio;
    c.gpio.chip = parts[1];
    c.gpio.bias_pull_up = false;
    for (std::size_t i = 2; i < parts.size(); ++i) {
      const auto& p = parts[i];
      if (p.rfind("scl=", 0) == 0) c.gpio.scl = offsets(p, p.substr(4));
      else if (p.rfind("sda=", 0) == 0) c.gpio.sda = offsets(p, p.substr(4));
      else if (p.rfind("int=", 0) == 0) c.gpio.int_lines = offsets(p, p.substr(4));
      else if (p == "pullup") c.gpio.bias_pull_up = true;
      else bad("bad gpio backend part " + codec::quote(p));
    }
    if (c.gpio.scl.empty() || c.gpio.sda.empty()) bad("the gpio backend needs scl= and sda= lines");
    if (!c.gpio.int_lines.empty()) c.data_ready = "int";
    one_sensor_per_bus(c, c.gpio.sda.size());
  } else if (kind == "i2c") {
    const std::string list = spec.size() > 4 ? spec.substr(4) : "";
    if (list.empty()) bad("the i2c backend needs adapters: i2c:/dev/i2c-1,...");
    c.backend = Backend::I2cDev;
    c.i2c_buses = split(list, ',');
    one_sensor_per_bus(c, c.i2c_buses.size());
  } else if (kind == "sim" || kind == "sim-wire") {
    c.backend = kind == "sim" ? Backend::Sim : Backend::SimWire;
    std::size_t n = 4;
    for (std::size_t i = 1; i < parts.size(); ++i) {
      if (parts[i] == "shared-scl" && kind == "sim-wire") {
        out.shared_scl = true;
        continue;
      }
      char* end = nullptr;
      n = std::strtoul(parts[i].c_str(), &end, 10);
      if (parts[i].empty() || *end || n < 1 || n > 8) bad("bad simulated bus count " + codec::quote(parts[i]));
    }
    one_sensor_per_bus(c, n);
  } else {
    bad("unknown backend " + codec::quote(spec));
  }
  return out;
}

}  // namespace imufuse::config
