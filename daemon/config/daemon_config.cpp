#include "daemon_config.hpp"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iomanip>
#include <set>
#include <sstream>
#include <toml++/toml.h>
#include <sched.h>

#include "fault_spec.hpp"
#include "imufuse/fusion/array_simulator.hpp"
#include "quote.hpp"

namespace imufuse::config {
namespace {

// Walks one TOML table: typed getters that remember which keys were read, so
// every key left over is reported as unknown, with its position.
class Section {
 public:
  Section(const toml::table& t, std::string prefix, const std::string& file)
      : t_(t), prefix_(std::move(prefix)), file_(file) {}

  [[noreturn]] void fail(const toml::source_region& where, const std::string& key,
                         const std::string& msg) const {
    std::ostringstream s;
    s << file_ << ":" << where.begin.line << ":" << where.begin.column << ": " << prefix_ << key
      << ": " << msg;
    throw ConfigError(s.str());
  }
  [[noreturn]] void fail(const std::string& key, const std::string& msg) const {
    const toml::node* n = t_.get(key);
    fail(n ? n->source() : t_.source(), key, msg);
  }

  const toml::node* node(const std::string& key) {
    seen_.insert(key);
    return t_.get(key);
  }

  bool has(const std::string& key) const { return t_.contains(key); }

  // "FILE:LINE:COLUMN" of the key's value, or of the table without it.
  std::string where(const std::string& key) const {
    const toml::node* n = t_.get(key);
    const toml::source_region& r = n ? n->source() : t_.source();
    return file_ + ":" + std::to_string(r.begin.line) + ":" + std::to_string(r.begin.column);
  }

  template <typename T>
  void number(const std::string& key, T& out, double lo, double hi) {
    const toml::node* n = node(key);
    if (!n) return;
    std::optional<double> v = n->value<double>();
    if (!n->is_number() || !v) fail(key, "expected a number");
    if (!(*v >= lo && *v <= hi)) {
      std::ostringstream s;
      if (n->is_integer())
        s << "value " << *n->value<std::int64_t>();  // as written, not 2.09715e+06
      else
        s << std::setprecision(17) << "value " << *v << std::setprecision(6);
      s << " outside [" << lo << ", " << hi << "]";
      fail(key, s.str());
    }
    if constexpr (std::is_integral_v<T>) {
      if (!n->is_integer()) fail(key, "expected an integer");
      out = static_cast<T>(*n->value<std::int64_t>());
    } else {
      out = static_cast<T>(*v);
    }
  }

  // A file mode: a TOML integer (0o660), its errors in octal.
  void mode(const std::string& key, unsigned& out) {
    const toml::node* n = node(key);
    if (!n) return;
    std::optional<std::int64_t> v = n->value<std::int64_t>();
    if (!n->is_integer() || !v) fail(key, "expected a file mode, a TOML octal integer such as 0o660");
    if (*v < 0 || *v > 0777) {
      std::ostringstream s;
      if (*v < 0) s << *v;
      else s << "0o" << std::oct << *v;
      s << " is not a file mode (0o0 to 0o777, such as 0o660)";
      fail(key, s.str());
    }
    out = static_cast<unsigned>(*v);
  }

  void boolean(const std::string& key, bool& out) {
    const toml::node* n = node(key);
    if (!n) return;
    if (!n->is_boolean()) fail(key, "expected true or false");
    out = *n->value<bool>();
  }

  void string(const std::string& key, std::string& out) {
    const toml::node* n = node(key);
    if (!n) return;
    if (!n->is_string()) fail(key, "expected a string");
    out = *n->value<std::string>();
  }

  template <typename E, std::size_t N>
  void choice(const std::string& key, E& out, const std::pair<const char*, E> (&options)[N]) {
    std::string s;
    string(key, s);
    if (!has(key)) return;
    std::string list;
    for (const auto& [name, value] : options) {
      if (s == name) {
        out = value;
        return;
      }
      list += list.empty() ? name : std::string(", ") + name;
    }
    fail(key, "'" + s + "' is not one of: " + list);
  }

  // A scalar (same on all three axes) or a 3-element array.
  void vec3(const std::string& key, fusion::Vec3& out, double lo, double hi) {
    const toml::node* n = node(key);
    if (!n) return;
    if (n->is_number()) {
      double v = *n->value<double>();
      if (!(v >= lo && v <= hi)) fail(key, "value outside the allowed range");
      out = {v, v, v};
      return;
    }
    const toml::array* a = n->as_array();
    if (!a || a->size() != 3) fail(key, "expected a number or an array of 3 numbers");
    for (std::size_t i = 0; i < 3; ++i) {
      std::optional<double> v = (*a)[i].value<double>();
      if (!(*a)[i].is_number() || !v) fail((*a)[i].source(), key, "expected a number");
      if (!(*v >= lo && *v <= hi)) fail((*a)[i].source(), key, "value outside the allowed range");
      out[i] = *v;
    }
  }

  // [[r0], [r1], [r2]], printed like IIO's mount matrix rows.
  void mat3(const std::string& key, fusion::Mat3& out) {
    const toml::node* n = node(key);
    if (!n) return;
    const toml::array* rows = n->as_array();
    if (!rows || rows->size() != 3) fail(key, "expected 3 rows of 3 numbers");
    for (std::size_t r = 0; r < 3; ++r) {
      const toml::array* row = (*rows)[r].as_array();
      if (!row || row->size() != 3) fail((*rows)[r].source(), key, "expected a row of 3 numbers");
      for (std::size_t c = 0; c < 3; ++c) {
        std::optional<double> v = (*row)[c].value<double>();
        if (!(*row)[c].is_number() || !v) fail((*row)[c].source(), key, "expected a number");
        out[r * 3 + c] = *v;
      }
    }
  }

  void lines(const std::string& key, std::vector<unsigned>& out) {
    const toml::node* n = node(key);
    if (!n) return;
    const toml::array* a = n->as_array();
    if (!a) fail(key, "expected an array of line offsets");
    out.clear();
    for (const auto& e : *a) {
      if (!e.is_integer() || *e.value<std::int64_t>() < 0 || *e.value<std::int64_t>() > 4095)
        fail(e.source(), key, "expected a line offset 0..4095");
      out.push_back(static_cast<unsigned>(*e.value<std::int64_t>()));
    }
  }

  void strings(const std::string& key, std::vector<std::string>& out) {
    const toml::node* n = node(key);
    if (!n) return;
    const toml::array* a = n->as_array();
    if (!a) fail(key, "expected an array of strings");
    out.clear();
    for (const auto& e : *a) {
      if (!e.is_string()) fail(e.source(), key, "expected a string");
      out.push_back(*e.value<std::string>());
    }
  }

  const toml::table* table(const std::string& key) {
    const toml::node* n = node(key);
    if (!n) return nullptr;
    if (!n->is_table()) fail(key, "expected a table [" + prefix_ + key + "]");
    return n->as_table();
  }

  // Every key that no getter asked for is a mistake (a typo, or a key of
  // another version): say so rather than silently ignore it.
  void finish() const {
    for (auto&& [k, v] : t_) {
      if (!seen_.count(std::string(k.str()))) fail(k.source(), std::string(k.str()), "unknown key");
    }
  }

 private:
  const toml::table& t_;
  std::string prefix_;
  const std::string& file_;
  std::set<std::string> seen_;
};

std::string format_number(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

void tuning(Section& s, const std::string& type, double rate_hz, fusion::FilterTuning& out) {
  const std::string bw = type + "_bandwidth", q = type + "_process_noise";
  if (s.has(bw) && s.has(q)) s.fail(q, "set either " + bw + " or " + q + ", not both");
  if (s.has(bw)) {
    out.by = fusion::FilterTuning::By::Bandwidth;
    s.number(bw, out.value, -1e300, 1e300);
    if (const char* why = fusion::bandwidth_error(out.value, rate_hz))
      s.fail(bw, std::string(why) + " (acquisition.rate " + format_number(rate_hz) + " Hz)");
  } else {
    s.node(bw);
  }
  if (s.has(q)) {
    out.by = fusion::FilterTuning::By::ProcessNoise;
    s.number(q, out.value, 1e-30, 1e30);
  } else {
    s.node(q);
  }
}

void read_sensor(const toml::table& t, SensorConfig& s, const std::string& prefix, const std::string& file,
                 std::map<std::string, std::string>& positions) {
  Section sec(t, prefix, file);
  positions[prefix + "bus"] = sec.where("bus");
  positions[prefix + "address"] = sec.where("address");
  positions[prefix + "magnetometer"] = sec.where("magnetometer");
  sec.number("bus", s.bus, 0, 63);
  sec.number("address", s.address, 0x08, 0x77);
  sec.string("model", s.model);
  static const char* models[] = {"auto", "mpu6000", "mpu6050", "mpu9150", "mpu6500", "mpu9250", "mpu9255"};
  bool known = false;
  for (const char* m : models) known |= s.model == m;
  if (!known) sec.fail("model", "'" + s.model + "' is not one of auto, mpu6000, mpu6050, mpu9150, mpu6500, mpu9250, mpu9255");
  sec.number("gyro_range_dps", s.gyro_range_dps, 250, 2000);
  if (s.gyro_range_dps != 250 && s.gyro_range_dps != 500 && s.gyro_range_dps != 1000 && s.gyro_range_dps != 2000)
    sec.fail("gyro_range_dps", "must be 250, 500, 1000 or 2000");
  sec.number("accel_range_g", s.accel_range_g, 2, 16);
  if (s.accel_range_g != 2 && s.accel_range_g != 4 && s.accel_range_g != 8 && s.accel_range_g != 16)
    sec.fail("accel_range_g", "must be 2, 4, 8 or 16");
  sec.number("dlpf", s.dlpf, 1, 6);
  sec.boolean("magnetometer", s.magnetometer);
  sec.mat3("mount_matrix", s.mount_matrix);
  if (!fusion::mat3_is_rotation(s.mount_matrix, 1e-3))
    sec.fail("mount_matrix", "must be a rotation (orthonormal rows, determinant +1)");
  sec.mat3("gyro_misalignment", s.gyro_misalignment);
  sec.mat3("accel_misalignment", s.accel_misalignment);
  s.has_position = sec.has("position");
  sec.vec3("position", s.position, -10, 10);
  sec.vec3("gyroscope_noise_density", s.gyro_noise_density, 1e-12, 1);
  sec.vec3("accelerometer_noise_density", s.accel_noise_density, 1e-12, 10);
  sec.vec3("gyro_bias", s.gyro_bias, -100, 100);
  sec.vec3("accel_bias", s.accel_bias, -1000, 1000);
  sec.vec3("gyro_scale", s.gyro_scale, 0.5, 2);
  sec.vec3("accel_scale", s.accel_scale, 0.5, 2);
  sec.finish();
}

DaemonConfig from_table(const toml::table& root, const std::string& file) {
  DaemonConfig c;
  c.source = file;
  c.sensors.clear();
  Section top(root, "", file);

  if (const toml::table* t = top.table("acquisition")) {
    Section s(*t, "acquisition.", file);
    // Where the keys that check_acquisition() looks at stand.
    for (const char* key : {"rate", "data_ready"}) c.positions[std::string("acquisition.") + key] = s.where(key);
    s.choice("backend", c.backend, {std::pair{"gpio", Backend::Gpio}, std::pair{"i2cdev", Backend::I2cDev},
                                     std::pair{"sim", Backend::Sim}, std::pair{"sim-wire", Backend::SimWire},
                                     std::pair{"serial", Backend::Serial}});
    s.number("rate", c.rate_hz, 1, 8000);
    s.string("data_ready", c.data_ready);
    if (c.data_ready != "timer" && c.data_ready != "int") s.fail("data_ready", "must be \"timer\" or \"int\"");
    s.number("frozen_samples", c.frozen_samples, 0, 1000);
    if (c.frozen_samples == 1) s.fail("frozen_samples", "must be 0 (off) or 2..1000: a run of one sample is no run");
    if (const toml::table* g = s.table("gpio")) {
      Section gs(*g, "acquisition.gpio.", file);
      for (const char* key : {"scl", "sda", "int"}) c.positions[std::string("acquisition.gpio.") + key] = gs.where(key);
      gs.string("chip", c.gpio.chip);
      gs.lines("scl", c.gpio.scl);
      gs.lines("sda", c.gpio.sda);
      gs.lines("int", c.gpio.int_lines);
      gs.boolean("bias_pull_up", c.gpio.bias_pull_up);
      gs.number("clock_hz", c.gpio.clock_hz, 1000, 400000);
      gs.number("stretch_timeout", c.gpio.stretch_timeout_s, 1e-5, 10);
      gs.finish();
    }
    if (const toml::table* m = s.table("sim")) {
      Section ss(*m, "acquisition.sim.", file);
      ss.number("seed", c.sim.seed, 0, 9.2e18);
      ss.number("stall_after", c.sim.stall_after_s, 0, 1e9);
      if (const toml::node* n = ss.node("faults")) {
        const toml::array* a = n->as_array();
        if (!a) ss.fail("faults", "expected an array of strings such as \"1:dead@5\"");
        for (const auto& e : *a) {
          if (!e.is_string()) ss.fail(e.source(), "faults", "expected a string such as \"1:dead@5\"");
          std::string why;
          const std::string text = *e.value<std::string>();
          std::optional<fusion::Fault> f = codec::parse_fault(text, fusion::kMaxSensors, &why);
          if (!f) ss.fail(e.source(), "faults", codec::quote(text) + ": " + why);
          c.positions["acquisition.sim.faults[" + std::to_string(c.sim.faults.size()) + "]"] =
              file + ":" + std::to_string(e.source().begin.line) + ":" + std::to_string(e.source().begin.column);
          c.sim.faults.push_back(*f);
        }
      }
      ss.finish();
    }
    if (const toml::table* t2 = s.table("serial")) {
      Section ss(*t2, "acquisition.serial.", file);
      c.positions["acquisition.serial.baud"] = ss.where("baud");
      ss.string("device", c.serial.device);
      ss.number("baud", c.serial.baud, 9600, 4000000);
      c.positions["acquisition.serial.fusion"] = ss.where("fusion");
      ss.choice("fusion", c.serial.fusion,
                {std::pair{"daemon", SerialConfig::Fusion::Daemon}, std::pair{"firmware", SerialConfig::Fusion::Firmware}});
      ss.finish();
    }
    if (const toml::table* i = s.table("i2cdev")) {
      Section is(*i, "acquisition.i2cdev.", file);
      c.positions["acquisition.i2cdev.buses"] = is.where("buses");
      is.strings("buses", c.i2c_buses);
      is.finish();
    }
    s.finish();
  }

  if (const toml::node* n = top.node("sensor")) {
    const toml::array* a = n->as_array();
    if (!a || !a->is_array_of_tables()) top.fail("sensor", "expected [[sensor]] tables");
    if (a->size() > static_cast<std::size_t>(fusion::kMaxSensors))
      top.fail("sensor", "at most " + std::to_string(fusion::kMaxSensors) + " sensors");
    for (std::size_t i = 0; i < a->size(); ++i) {
      SensorConfig s;
      s.bus = static_cast<int>(i);
      read_sensor(*(*a)[i].as_table(), s, "sensor[" + std::to_string(i) + "].", file, c.positions);
      c.sensors.push_back(s);
    }
  }

  if (const toml::table* t = top.table("fusion")) {
    Section s(*t, "fusion.", file);
    s.choice("method", c.fusion.method,
             {std::pair{"kf", fusion::Method::Kf}, std::pair{"average", fusion::Method::Average},
              std::pair{"average-lowpass", fusion::Method::AverageLowpass}});
    s.choice("discretization", c.fusion.discretization,
             {std::pair{"exact", fusion::Discretization::Exact}, std::pair{"paper", fusion::Discretization::Paper}});
    tuning(s, "gyro", c.rate_hz, c.fusion.gyro);
    tuning(s, "accel", c.rate_hz, c.fusion.accel);
    s.number("correlation", c.fusion.correlation, -0.99, 0.99);
    fusion::SensorHealthConfig& h = c.fusion.health;
    s.number("stuck_samples", h.stuck_samples, 0, 1000000);
    s.number("missing_samples", h.missing_samples, 1, 1000000);
    s.number("saturated_samples", h.saturated_samples, 1, 1000000);
    s.number("inconsistency_sigma", h.inconsistency_sigma, 0, 1e6);
    s.number("suspect_samples", h.suspect_samples, 1, 1000000);
    s.number("recover_samples", h.recover_samples, 0, 100000000);
    s.number("outlier_sigma", h.outlier_sigma, 0, 1e6);
    s.number("offset_tau", h.offset_tau_s, 0.01, 1e6);
    s.number("scale_tolerance", h.scale_tolerance, 0, 1);
    s.boolean("adaptive_noise", h.adaptive_noise);
    s.number("adaptive_tau", h.adaptive_tau_s, 0.01, 1e6);
    s.number("angular_accel_cutoff", c.fusion.angular_accel_cutoff_hz, 0.01, 1e4);
    s.finish();
  }

  if (const toml::table* t = top.table("realtime")) {
    Section s(*t, "realtime.", file);
    s.number("priority", c.realtime.priority, 0, 99);
    s.boolean("lock_memory", c.realtime.lock_memory);
    auto optional_int = [&](const char* key, std::optional<int>& out, int lo, int hi) {
      if (!s.has(key)) return;
      int v = 0;
      s.number(key, v, lo, hi);
      out = v;
    };
    optional_int("cpu", c.realtime.cpu, -1, 1023);
    optional_int("io_priority", c.realtime.io_priority, 0, 98);
    optional_int("io_cpu", c.realtime.io_cpu, -1, 1023);
    // The I/O thread must never preempt the cycle it serves.
    if (c.realtime.io_priority.value_or(0) > 0 && *c.realtime.io_priority >= std::max(c.realtime.priority, 1))
      s.fail("io_priority", "must be below realtime.priority (" + std::to_string(c.realtime.priority) +
                                "), so the I/O thread never preempts the acquisition thread");
    s.finish();
  }

  if (const toml::table* t = top.table("socket")) {
    Section s(*t, "socket.", file);
    s.string("path", c.socket.path);
    // sockaddr_un holds 108 bytes, the terminating NUL included.
    if (s.has("path") && (c.socket.path.empty() || c.socket.path.size() > 107))
      s.fail("path", c.socket.path.empty() ? "must name a file (it is empty)"
                                           : "longer than the 107 bytes a Unix socket path may have");
    s.mode("mode", c.socket.mode);
    s.string("group", c.socket.group);
    s.string("admin_group", c.socket.admin_group);
    if (s.has("group")) c.positions["socket.group"] = s.where("group");
    if (s.has("admin_group")) c.positions["socket.admin_group"] = s.where("admin_group");
    s.number("max_clients", c.socket.max_clients, 1, 4096);
    s.number("max_clients_per_uid", c.socket.max_clients_per_uid, 1, 4096);
    if (s.has("reserved_admin_slots")) {
      int reserved = 0;
      s.number("reserved_admin_slots", reserved, 0, 4095);
      if (reserved >= c.socket.max_clients)
        s.fail("reserved_admin_slots", "must be below socket.max_clients (" + std::to_string(c.socket.max_clients) +
                                           "), or no one but an admin could connect");
      c.socket.reserved_admin_slots = reserved;
    }
    s.number("idle_timeout", c.socket.idle_timeout_s, 0, 86400);
    s.number("queue_depth", c.socket.queue_depth, 2, 1 << 20);
    s.number("decimate", c.socket.decimate, 1, 100000);
    s.finish();
  }

  if (const toml::table* t = top.table("mirror")) {
    Section s(*t, "mirror.", file);
    s.boolean("enabled", c.mirror.enabled);
    s.string("path", c.mirror.path);
    if (s.has("path") && c.mirror.path.empty()) s.fail("path", "must name a directory (it is empty)");
    s.number("rate", c.mirror.rate_hz, 0.1, 1000);
    s.finish();
  }

  if (const toml::table* t = top.table("dds")) {
    Section s(*t, "dds.", file);
    s.boolean("enabled", c.dds.enabled);
    s.number("domain_id", c.dds.domain_id, 0, 232);
    s.string("topic_prefix", c.dds.topic_prefix);
    if (!c.dds.topic_prefix.empty() && c.dds.topic_prefix[0] == '/') c.dds.topic_prefix.erase(0, 1);  // as ROS writes it
    if (const char* why = ros_name_error(c.dds.topic_prefix)) s.fail("topic_prefix", why);
    s.string("frame_id", c.dds.frame_id);
    if (s.has("streams")) {
      std::vector<std::string> names;
      s.strings("streams", names);
      c.dds.streams = 0;
      for (const std::string& n : names) {
        const auto bit = dds_stream_bit(n);
        if (!bit) s.fail("streams", "'" + n + "' is not one of: imu, sensors, mag, temperature, diagnostics");
        c.dds.streams |= *bit;
      }
    }
    s.choice("reliability", c.dds.reliable, {std::pair{"best_effort", false}, std::pair{"reliable", true}});
    s.number("depth", c.dds.depth, 1, 1000);
    s.finish();
  }

  if (const toml::table* t = top.table("daemon")) {
    Section s(*t, "daemon.", file);
    s.string("user", c.daemon.user);
    if (c.daemon.user.empty()) s.fail("user", "must name a user (the one a daemon started as root becomes)");
    s.finish();
  }
  top.finish();

  if (c.sensors.empty() && (c.backend == Backend::Sim || c.backend == Backend::SimWire))
    c.sensors = simulated_default().sensors;
  c.positions.emplace("sensor", file + ":1:1");
  check_acquisition(c);
  return c;
}

}  // namespace

const char* backend_name(Backend b) {
  switch (b) {
    case Backend::Gpio: return "gpio";
    case Backend::I2cDev: return "i2cdev";
    case Backend::Sim: return "sim";
    case Backend::SimWire: return "sim-wire";
    case Backend::Serial: return "serial";
  }
  return "?";
}

int RealtimeConfig::acquisition_cpu() const {
  if (cpu) return *cpu;
  // The highest CPU this process may run on (a cpuset or CPUAffinity= may
  // leave out the last online one); CPU 0 takes most of the housekeeping.
  cpu_set_t allowed;
  CPU_ZERO(&allowed);
  if (sched_getaffinity(0, sizeof allowed, &allowed) == 0)
    for (int c = CPU_SETSIZE - 1; c >= 0; --c)
      if (CPU_ISSET(c, &allowed)) return c;
  return -1;
}

int RealtimeConfig::io_thread_priority() const {
  if (io_priority) return *io_priority;
  return priority > 10 ? priority - 10 : 0;
}

DaemonConfig parse_config(const std::string& text, const std::string& name) {
  try {
    toml::table root = toml::parse(text, name);
    return from_table(root, name);
  } catch (const toml::parse_error& e) {
    std::ostringstream s;
    s << name << ":" << e.source().begin.line << ":" << e.source().begin.column << ": " << e.description();
    throw ConfigError(s.str());
  }
}

DaemonConfig load_config_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError(path + ": cannot open: " + std::strerror(errno));
  std::ostringstream text;
  text << in.rdbuf();
  return parse_config(text.str(), path);
}

DaemonConfig simulated_default() {
  DaemonConfig c;
  c.source = "(built-in simulated array)";
  c.backend = Backend::Sim;
  c.rate_hz = 200;
  std::vector<fusion::SensorModel> models = fusion::paper_table1_sensors();
  for (std::size_t i = 0; i < models.size(); ++i) {
    SensorConfig s;
    s.bus = static_cast<int>(i);
    s.model = "mpu9150";
    s.gyro_noise_density = models[i].gyro.noise_density;
    s.accel_noise_density = models[i].accel.noise_density;
    c.sensors.push_back(s);
  }
  return c;
}

fusion::PipelineConfig to_pipeline_config(
    const DaemonConfig& c, const std::optional<std::vector<std::array<double, fusion::kChannels>>>& fallback) {
  fusion::PipelineConfig p;
  p.n_sensors = static_cast<int>(c.sensors.size());
  p.rate_hz = c.rate_hz;
  p.method = c.fusion.method;
  p.discretization = c.fusion.discretization;
  p.gyro = c.fusion.gyro;
  p.accel = c.fusion.accel;
  p.angular_accel_cutoff_hz = c.fusion.angular_accel_cutoff_hz;
  p.gate = c.fusion.health;
  constexpr double kDegToRad = 3.14159265358979323846 / 180.0;
  for (std::size_t i = 0; i < c.sensors.size(); ++i) {
    const SensorConfig& s = c.sensors[i];
    for (int a = 0; a < 3; ++a) {
      double g = s.gyro_noise_density[a], acc = s.accel_noise_density[a];
      if (fallback && i < fallback->size()) {
        if (!(g > 0)) g = (*fallback)[i][a];
        if (!(acc > 0)) acc = (*fallback)[i][3 + a];
      }
      if (!(g > 0) || !(acc > 0))
        throw ConfigError(c.source + ": sensor[" + std::to_string(i) +
                          "]: gyroscope_noise_density and accelerometer_noise_density are required");
      p.noise_density[i][a] = g;
      p.noise_density[i][3 + a] = acc;
    }
    fusion::SensorCalibration& cal = p.calibration[i];
    cal.gyro = {s.gyro_scale, s.gyro_bias, fusion::mat3_multiply(s.mount_matrix, s.gyro_misalignment)};
    cal.accel = {s.accel_scale, s.accel_bias, fusion::mat3_multiply(s.mount_matrix, s.accel_misalignment)};
    cal.mag_mount = s.mount_matrix;  // the driver gives the field in the MPU's own axes
    cal.position = s.position;
    p.lever_arm |= s.has_position && (s.position[0] != 0 || s.position[1] != 0 || s.position[2] != 0);
  }
  // The rails of the configured ranges (all sensors share the gate's limit: the smallest).
  double gyro_fs = 1e300, accel_fs = 1e300;
  for (const SensorConfig& s : c.sensors) {
    gyro_fs = std::min(gyro_fs, s.gyro_range_dps * kDegToRad);
    accel_fs = std::min(accel_fs, s.accel_range_g * 9.80665);
  }
  p.gate.gyro_full_scale = gyro_fs;
  p.gate.accel_full_scale = accel_fs;
  if (c.fusion.correlation != 0) {
    const int n = p.n_sensors;
    for (int ch = 0; ch < fusion::kChannels; ++ch) {
      p.full_covariance[ch] = true;
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j)
          p.covariance[ch][i * n + j] =
              (i == j ? 1.0 : c.fusion.correlation) * p.noise_density[i][ch] * p.noise_density[j][ch];
    }
  }
  return p;
}

}  // namespace imufuse::config
