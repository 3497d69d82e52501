// imufused.conf (SPEC §4): the TOML file as a typed struct. Every error names
// file:line:column and the key; unknown keys are errors. The daemon exits 78
// (EX_CONFIG) on any of them; `imufuse fuse --config` reads the same file.
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "imufuse/fusion/array_simulator.hpp"
#include "imufuse/fusion/pipeline.hpp"

namespace imufuse::config {

inline constexpr const char* kDefaultPath = "/etc/imufuse/imufused.conf";

struct ConfigError : std::runtime_error {
  using std::runtime_error::runtime_error;  // what(): "FILE:LINE:COL: KEY: message"
};

enum class Backend { Gpio, I2cDev, Sim, SimWire, Serial };

struct GpioConfig {
  std::string chip = "gpiochip0";
  std::vector<unsigned> scl;       // one shared line, or one per bus
  std::vector<unsigned> sda;       // one per bus
  std::vector<unsigned> int_lines; // optional data-ready lines, one per sensor
  bool bias_pull_up = true;
  double clock_hz = 400000;
  double stretch_timeout_s = 0.001;  // longest a device may hold SCL low
};

// [acquisition.serial]: the LPC1768 firmware's UART (SPEC §7).
struct SerialConfig {
  std::string device = "/dev/ttyUSB0";
  unsigned baud = 921600;  // 921600 or 460800
  // Whose fusion the daemon publishes: its own, on the raw samples (with the
  // config's noise, calibration and health model), or the firmware's
  // on-chip one (datasheet noise, no calibration), passed through; the
  // daemon's pipeline then still runs on the raw samples for health, raw
  // clients and the mirror.
  enum class Fusion : std::uint8_t { Daemon, Firmware } fusion = Fusion::Daemon;
};

// [acquisition.sim]: the simulated array's motion and faults (and a stall, to
// test what a wedged bus does to the watchdog).
struct SimConfig {
  std::uint64_t seed = 1;
  double stall_after_s = 0;        // 0 = never; else the bus hangs after this long
  fusion::MotionProfile profile{};
  std::vector<fusion::Fault> faults;
};

struct SensorConfig {
  int bus = 0;                     // index into the backend's buses
  unsigned address = 0x68;
  std::string model = "auto";      // auto | mpu6000 | mpu6050 | mpu9150 | mpu6500 | mpu9250 | mpu9255
  double gyro_range_dps = 2000;    // 250 | 500 | 1000 | 2000
  double accel_range_g = 4;        // 2 | 4 | 8 | 16
  int dlpf = 3;                    // DLPF_CFG 1..6
  bool magnetometer = false;
  fusion::Mat3 mount_matrix = fusion::kIdentity3;
  fusion::Mat3 gyro_misalignment = fusion::kIdentity3;
  fusion::Mat3 accel_misalignment = fusion::kIdentity3;
  fusion::Vec3 position{};         // m
  bool has_position = false;
  fusion::Vec3 gyro_noise_density{};   // rad/s/sqrt(Hz); zero = not given
  fusion::Vec3 accel_noise_density{};  // m/s^2/sqrt(Hz)
  fusion::Vec3 gyro_bias{};
  fusion::Vec3 accel_bias{};
  fusion::Vec3 gyro_scale{1, 1, 1};
  fusion::Vec3 accel_scale{1, 1, 1};
};

struct FusionConfig {
  fusion::Method method = fusion::Method::Kf;
  fusion::Discretization discretization = fusion::Discretization::Exact;
  fusion::FilterTuning gyro{fusion::FilterTuning::By::Bandwidth, 10.0};
  fusion::FilterTuning accel{fusion::FilterTuning::By::Bandwidth, 10.0};
  double correlation = 0;          // common white-noise correlation between sensors
  // The sensor health model's thresholds (fusion/sensor_health.hpp); the
  // full scales come from the sensors' ranges, not from here.
  fusion::SensorHealthConfig health{};
  double angular_accel_cutoff_hz = 20;
};

// Unset optionals are the automatic defaults. Both threads share one CPU by
// default: the hand-off of every sample is then a wake-up on the same CPU,
// not a cross-CPU interrupt, which is most of the daemon's own latency tail
// and of its CPU time on a virtual machine (docs/benchmarks.md).
struct RealtimeConfig {
  int priority = 50;               // SCHED_FIFO priority, 0 = normal scheduling
  std::optional<int> cpu;          // unset: the highest CPU we may run on (if SCHED_FIFO); -1: none
  bool lock_memory = true;
  std::optional<int> io_priority;  // unset: priority - 10 (normal when that is < 1); 0: normal
  std::optional<int> io_cpu;       // unset: the acquisition thread's CPU; -1: no affinity

  int acquisition_cpu() const;     // the default's CPU, -1 for nothing (the I/O thread follows
                                   // the CPU the acquisition thread really got: Daemon)
  int io_thread_priority() const;  // 0 = normal scheduling
};

// Who may hold a connection, and for how long (docs/protocol.md,
// "Connections"): the socket is usually open to every local user, so no one
// of them may take every slot, and admins always find one.
struct SocketConfig {
  std::string path = "/run/imufuse/imufused.sock";
  unsigned mode = 0660;
  std::string group;               // empty: the daemon's own group
  std::string admin_group = "imufuse-admin";
  int max_clients = 64;
  int max_clients_per_uid = 16;    // connections one non-admin uid may hold
  std::optional<int> reserved_admin_slots;  // unset: 4, at most max_clients - 1
  double idle_timeout_s = 60;      // closes a connection not watching and silent this long; 0 = never
  int queue_depth = 256;           // samples per client before the oldest is dropped
  int decimate = 1;                // publish every Nth fused sample to every client

  // Of max_clients, how many only admins (uid 0, admin_group) may take.
  int admin_slots() const { return reserved_admin_slots ? *reserved_admin_slots : std::min(4, max_clients - 1); }
};

struct MirrorConfig {
  bool enabled = true;
  std::string path = "/run/imufuse/iio";
  double rate_hz = 10;
};

// [dds]: the optional ROS 2 publisher (README, "ROS 2"). Topics are
// rt/<topic_prefix>/imu and so on, which ROS 2 shows as /<topic_prefix>/imu.
enum class DdsStream : unsigned { Imu = 1, Sensors = 2, Mag = 4, Temperature = 8, Diagnostics = 16 };
struct DdsConfig {
  bool enabled = false;
  int domain_id = 0;  // 0..232: where the RTPS port formula ends
  std::string topic_prefix = "imufuse";
  std::string frame_id = "imu_link";
  unsigned streams = 1 | 4 | 16;  // DdsStream bits: imu, mag, diagnostics
  bool reliable = false;          // false: ROS 2's sensor-data QoS (best effort)
  int depth = 5;                  // keep last
  bool has(DdsStream s) const { return streams & static_cast<unsigned>(s); }
  bool operator==(const DdsConfig&) const = default;
};

// ROS 2's rule for a topic name (nullptr, or why not, to follow the key's
// name), and a [dds] streams name as its DdsStream bit (none: not one).
const char* ros_name_error(const std::string& name);
std::optional<unsigned> dds_stream_bit(const std::string& name);

// [daemon]: the process itself. `user` is the account a daemon started as
// root becomes once its devices are open (imufused --allow-root keeps root).
struct ProcessConfig {
  std::string user = "imufuse";
};

struct DaemonConfig {
  std::string source = "(built-in defaults)";
  // "FILE:LINE:COLUMN" of the keys that check_on_host() looks at, when given.
  std::map<std::string, std::string> positions;
  Backend backend = Backend::Sim;
  double rate_hz = 200;
  std::string data_ready = "timer";  // timer | int
  int frozen_samples = 4;            // identical 14-byte samples in a row that reset a part, 0 = off
  GpioConfig gpio;
  std::vector<std::string> i2c_buses;
  SerialConfig serial;
  SimConfig sim;
  std::vector<SensorConfig> sensors;
  FusionConfig fusion;
  RealtimeConfig realtime;
  SocketConfig socket;
  MirrorConfig mirror;
  DdsConfig dds;
  ProcessConfig daemon;
};

// Parses a file / a string (name used in messages). Throws ConfigError.
DaemonConfig load_config_file(const std::string& path);

// The acquisition section's checks across keys (each backend's settings, the
// sensors against its buses, the simulated faults against the sensors). The
// loader runs them; so must whatever builds a DaemonConfig in code. Throws
// ConfigError "WHERE: KEY: message", WHERE the key's FILE:LINE:COLUMN when
// the config came from a file, else `source`.
void check_acquisition(const DaemonConfig& c);

// The checks of a loaded config against the machine it is on: the groups it
// names. Throws ConfigError (FILE:LINE:COLUMN: KEY: ...) for what the daemon
// would refuse; returns warnings for what it would run with. imufused runs it
// before --check-config answers and before it starts, so the two agree.
std::vector<std::string> check_on_host(const DaemonConfig& c);

// to_pipeline_config(), then what fusion::Pipeline::configure() refuses (a
// bandwidth at the Nyquist of a --rate given on the command line, a lever-arm
// cutoff): throws ConfigError, so that --check-config refuses it too.
void check_pipeline(const DaemonConfig& c);
DaemonConfig parse_config(const std::string& text, const std::string& name);

// The embedded default: the simulated array with the paper's Table 1 noise at 200 Hz.
DaemonConfig simulated_default();

const char* backend_name(Backend b);

// `imufuse probe --backend SPEC` as a config: the backend and one sensor a bus
//   gpio:CHIP:scl=A[,B..]:sda=C,D,..[:int=G,H,..][:pullup]
//   i2c:/dev/i2c-1,/dev/i2c-2,...
//   sim[:N]  sim-wire[:N][:shared-scl]
// (source "--backend SPEC"). Throws ConfigError "--backend: why" for a
// malformed one; check_acquisition() judges the rest.
struct BackendSpec {
  DaemonConfig config;
  bool shared_scl = false;  // sim-wire: one simulated SCL line for every bus
};
BackendSpec parse_backend_spec(const std::string& spec);

// The fusion pipeline's configuration. Sensors without noise densities take
// `fallback_density` (per sensor, channel_index order), if given.
// Throws ConfigError naming the first sensor lacking a noise density.
fusion::PipelineConfig to_pipeline_config(
    const DaemonConfig& c,
    const std::optional<std::vector<std::array<double, fusion::kChannels>>>& fallback_density = std::nullopt);

}  // namespace imufuse::config
