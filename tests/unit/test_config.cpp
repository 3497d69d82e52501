#include <gtest/gtest.h>

#include <sched.h>

#include "daemon_config.hpp"

using namespace imufuse::config;
namespace fusion = imufuse::fusion;

namespace {

std::string error_of(const std::string& text) {
  try {
    parse_config(text, "test.conf");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(Config, DefaultsAreTheSimulatedPaperArray) {
  DaemonConfig c = parse_config("", "empty.conf");
  EXPECT_EQ(c.backend, Backend::Sim);
  EXPECT_EQ(c.rate_hz, 200);
  ASSERT_EQ(c.sensors.size(), 4u);
  // Table 1, Gx1: 0.0108 deg/sqrt(s) = 1.885e-4 rad/s/sqrt(Hz).
  EXPECT_NEAR(c.sensors[0].gyro_noise_density[0], 1.885e-4, 1e-7);
  EXPECT_NEAR(c.sensors[0].accel_noise_density[2], 0.0048, 1e-12);
  auto p = to_pipeline_config(c);
  EXPECT_EQ(p.n_sensors, 4);
  EXPECT_FALSE(p.lever_arm);
}

TEST(Config, ReadsEverySection) {
  DaemonConfig c = parse_config(R"(
[acquisition]
backend = "gpio"
rate = 400
[acquisition.gpio]
chip = "gpiochip1"
scl = [2]
sda = [3, 4, 5, 6]
[[sensor]]
address = 0x69
model = "mpu6500"
gyroscope_noise_density = [1e-4, 2e-4, 3e-4]
accelerometer_noise_density = 4e-3
mount_matrix = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]
position = [0.02, 0, 0]
gyro_bias = [0.01, 0, 0]
[fusion]
method = "average-lowpass"
gyro_process_noise = 0.5
accel_bandwidth = 20
[realtime]
priority = 80
cpu = 1
io_priority = 40
io_cpu = 0
[socket]
path = "/tmp/x.sock"
mode = 0o600
[mirror]
rate = 5
)", "full.conf");
  EXPECT_EQ(c.backend, Backend::Gpio);
  EXPECT_EQ(c.rate_hz, 400);
  EXPECT_EQ(c.gpio.chip, "gpiochip1");
  EXPECT_EQ(c.gpio.sda.size(), 4u);
  ASSERT_EQ(c.sensors.size(), 1u);
  EXPECT_EQ(c.sensors[0].address, 0x69u);
  EXPECT_EQ(c.sensors[0].gyro_noise_density[2], 3e-4);
  EXPECT_EQ(c.fusion.gyro.by, imufuse::fusion::FilterTuning::By::ProcessNoise);
  EXPECT_EQ(c.fusion.accel.value, 20);
  EXPECT_EQ(c.realtime.priority, 80);
  EXPECT_EQ(c.realtime.cpu, 1);
  EXPECT_EQ(c.realtime.io_priority, 40);
  EXPECT_EQ(c.realtime.io_cpu, 0);
  EXPECT_EQ(c.socket.mode, 0600u);
  auto p = to_pipeline_config(c);
  EXPECT_TRUE(p.lever_arm);
  EXPECT_EQ(p.method, imufuse::fusion::Method::AverageLowpass);
  EXPECT_EQ(p.calibration[0].gyro.matrix[1], -1);
  EXPECT_EQ(p.calibration[0].gyro.bias[0], 0.01);
  EXPECT_NEAR(p.gate.gyro_full_scale, 2000 * 3.141592653589793 / 180, 1e-9);
}

TEST(Config, ErrorsNameFileLineColumnAndKey) {
  EXPECT_EQ(error_of("[fusion]\nmethod = \"kf\"\ngyro_bandwith = 5\n"), "test.conf:3:1: fusion.gyro_bandwith: unknown key");
  EXPECT_EQ(error_of("[acquisition]\nrate = \"fast\"\n"), "test.conf:2:8: acquisition.rate: expected a number");
  EXPECT_EQ(error_of("[[sensor]]\nmodel = \"mpu1234\"\n").rfind("test.conf:2:9: sensor[0].model:", 0), 0u);
  EXPECT_EQ(error_of("bogus = 1\n"), "test.conf:1:1: bogus: unknown key");
  EXPECT_EQ(error_of("[fusion\n").rfind("test.conf:1:", 0), 0u);  // TOML syntax error
}

TEST(Config, RejectsBadValues) {
  EXPECT_NE(error_of("[fusion]\ngyro_bandwidth = 5\ngyro_process_noise = 1\n"), "");
  EXPECT_NE(error_of("[fusion]\ngyro_bandwidth = 150\n"), "");  // above Nyquist at 200 Hz
  EXPECT_NE(error_of("[[sensor]]\ngyro_range_dps = 300\n"), "");
  EXPECT_NE(error_of("[[sensor]]\nmount_matrix = [[2, 0, 0], [0, 1, 0], [0, 0, 1]]\n"), "");
  EXPECT_NE(error_of("[[sensor]]\nposition = [1, 2]\n"), "");
  EXPECT_NE(error_of("[acquisition]\nbackend = \"gpio\"\n"), "");  // hardware needs [[sensor]]
  EXPECT_NE(error_of("[realtime]\npriority = 1.5\n"), "");
  EXPECT_NE(error_of("[acquisition.gpio]\nscl = [1, 2]\nsda = [3, 4, 5]\n"), "");
}

TEST(Config, RealtimeDefaultsAreTheLastCpuAndTenBelowTheCycle) {
  cpu_set_t allowed;
  ASSERT_EQ(sched_getaffinity(0, sizeof allowed, &allowed), 0);
  int last = -1;
  for (int c = 0; c < CPU_SETSIZE; ++c)
    if (CPU_ISSET(c, &allowed)) last = c;
  const RealtimeConfig d = parse_config("", "empty.conf").realtime;
  EXPECT_EQ(d.acquisition_cpu(), last);
  EXPECT_EQ(d.io_thread_priority(), 40);  // 10 below the cycle's 50
  const RealtimeConfig pinned = parse_config("[realtime]\ncpu = 0\npriority = 30\n", "t.conf").realtime;
  EXPECT_EQ(pinned.io_thread_priority(), 20);
  const RealtimeConfig free = parse_config("[realtime]\ncpu = -1\npriority = 5\n", "t.conf").realtime;
  EXPECT_EQ(free.acquisition_cpu(), -1);
  EXPECT_EQ(free.io_thread_priority(), 0);  // no room below 5: normal scheduling
  const RealtimeConfig split = parse_config("[realtime]\ncpu = 1\nio_cpu = -1\nio_priority = 0\n", "t.conf").realtime;
  EXPECT_EQ(split.io_cpu, -1);
  EXPECT_EQ(split.io_thread_priority(), 0);
}

TEST(Config, IoPriorityMustStayBelowTheAcquisitionThread) {
  EXPECT_EQ(error_of("[realtime]\npriority = 50\nio_priority = 49\n"), "");
  EXPECT_EQ(error_of("[realtime]\npriority = 50\nio_priority = 50\n").rfind(
                "test.conf:3:15: realtime.io_priority: must be below realtime.priority (50)", 0),
            0u);
  // Normal scheduling for the cycle leaves no room below it.
  EXPECT_NE(error_of("[realtime]\npriority = 0\nio_priority = 10\n"), "");
  EXPECT_NE(error_of("[realtime]\nio_cpu = -2\n"), "");
}

TEST(Config, MissingNoiseDensityIsReported) {
  DaemonConfig c = parse_config("[[sensor]]\naddress = 0x68\n", "n.conf");
  EXPECT_THROW(to_pipeline_config(c), ConfigError);
  std::vector<std::array<double, 6>> fallback{{1e-4, 1e-4, 1e-4, 1e-3, 1e-3, 1e-3}};
  EXPECT_EQ(to_pipeline_config(c, fallback).noise_density[0][4], 1e-3);
}

TEST(Config, CorrelationBuildsAFullCovariance) {
  DaemonConfig c = parse_config("[fusion]\ncorrelation = 0.3\n", "r.conf");
  auto p = to_pipeline_config(c);
  ASSERT_TRUE(p.full_covariance[0]);
  const double n0 = p.noise_density[0][0], n1 = p.noise_density[1][0];
  EXPECT_DOUBLE_EQ(p.covariance[0][0 * 4 + 1], 0.3 * n0 * n1);
  EXPECT_DOUBLE_EQ(p.covariance[0][0], n0 * n0);
}

TEST(Config, StretchTimeoutIsSecondsWithinItsRange) {
  const std::string gpio = "[acquisition.gpio]\nscl = [1]\nsda = [2]\n";
  EXPECT_DOUBLE_EQ(parse_config(gpio, "t.conf").gpio.stretch_timeout_s, 0.001) << "the default";
  EXPECT_DOUBLE_EQ(parse_config(gpio + "stretch_timeout = 2.5\n", "t.conf").gpio.stretch_timeout_s, 2.5);
  EXPECT_EQ(error_of(gpio + "stretch_timeout = 0\n").rfind("test.conf:4:19: acquisition.gpio.stretch_timeout:", 0), 0u)
      << error_of(gpio + "stretch_timeout = 0\n");
  EXPECT_NE(error_of(gpio + "stretch_timeout = 11\n"), "");
}

TEST(Config, HealthThresholdsReachThePipeline) {
  const DaemonConfig c = parse_config(
      "[fusion]\nmissing_samples = 2\nsaturated_samples = 3\nstuck_samples = 40\ninconsistency_sigma = 9\n"
      "suspect_samples = 4\nrecover_samples = 50\noutlier_sigma = 12\noffset_tau = 10\nscale_tolerance = 0.1\n"
      "adaptive_noise = false\nadaptive_tau = 5\n",
      "t.conf");
  const fusion::PipelineConfig p = to_pipeline_config(c);
  EXPECT_EQ(p.gate.missing_samples, 2);
  EXPECT_EQ(p.gate.saturated_samples, 3);
  EXPECT_EQ(p.gate.stuck_samples, 40);
  EXPECT_DOUBLE_EQ(p.gate.inconsistency_sigma, 9);
  EXPECT_EQ(p.gate.suspect_samples, 4);
  EXPECT_EQ(p.gate.recover_samples, 50);
  EXPECT_DOUBLE_EQ(p.gate.outlier_sigma, 12);
  EXPECT_DOUBLE_EQ(p.gate.offset_tau_s, 10);
  EXPECT_DOUBLE_EQ(p.gate.scale_tolerance, 0.1);
  EXPECT_FALSE(p.gate.adaptive_noise);
  EXPECT_DOUBLE_EQ(p.gate.adaptive_tau_s, 5);
  // The rails come from the sensors' ranges, not from the [fusion] table.
  EXPECT_NEAR(p.gate.gyro_full_scale, 2000 * 3.14159265358979 / 180, 1e-9);
  EXPECT_NEAR(p.gate.accel_full_scale, 4 * 9.80665, 1e-9);
  // Every default is one the model accepts.
  EXPECT_EQ(fusion::SensorHealthModel::config_error(to_pipeline_config(parse_config("", "t.conf")).gate), nullptr);
}

TEST(Config, HealthThresholdsOutOfRangeNameTheirKey) {
  for (const char* bad : {"missing_samples = 0", "saturated_samples = 0", "stuck_samples = -1",
                          "inconsistency_sigma = -1", "suspect_samples = 0", "recover_samples = -1",
                          "offset_tau = 0", "scale_tolerance = 1.5", "adaptive_tau = 0", "adaptive_noise = 1"}) {
    const std::string key = std::string(bad).substr(0, std::string(bad).find(' '));
    const std::string err = error_of(std::string("[fusion]\n") + bad + "\n");
    EXPECT_EQ(err.rfind("test.conf:2:", 0), 0u) << bad << ": " << err;
    EXPECT_NE(err.find("fusion." + key + ":"), std::string::npos) << bad << ": " << err;
  }
}

TEST(Config, FrozenSamplesIsZeroOrARun) {
  EXPECT_EQ(parse_config("", "t.conf").frozen_samples, 4) << "the default";
  EXPECT_EQ(parse_config("[acquisition]\nfrozen_samples = 0\n", "t.conf").frozen_samples, 0);
  EXPECT_EQ(parse_config("[acquisition]\nfrozen_samples = 10\n", "t.conf").frozen_samples, 10);
  EXPECT_NE(error_of("[acquisition]\nfrozen_samples = 1\n").find("acquisition.frozen_samples: must be 0 (off) or 2..1000"),
            std::string::npos);
  EXPECT_NE(error_of("[acquisition]\nfrozen_samples = 1001\n"), "");
}

TEST(Config, SimFaultsUseTheSimulateSyntax) {
  const DaemonConfig c = parse_config(
      "[acquisition.sim]\nfaults = [\"1:dead@2\", \"2:step:0.05:gyro_y@3\", \"3:ramp:0.1@4\", \"0:noise:3.4@5\"]\n",
      "t.conf");
  ASSERT_EQ(c.sim.faults.size(), 4u);
  EXPECT_EQ(c.sim.faults[0].sensor, 1);
  EXPECT_EQ(c.sim.faults[0].kind, fusion::Fault::Kind::Dead);
  EXPECT_DOUBLE_EQ(c.sim.faults[0].t_s, 2);
  EXPECT_EQ(c.sim.faults[1].kind, fusion::Fault::Kind::Step);
  EXPECT_EQ(c.sim.faults[1].channel, 1);
  EXPECT_DOUBLE_EQ(c.sim.faults[1].value, 0.05);
  EXPECT_EQ(c.sim.faults[2].kind, fusion::Fault::Kind::Ramp);
  EXPECT_EQ(c.sim.faults[2].channel, -1);
  EXPECT_EQ(c.sim.faults[3].kind, fusion::Fault::Kind::Noise);
  EXPECT_DOUBLE_EQ(c.sim.faults[3].value, 3.4);
  EXPECT_NE(error_of("[acquisition]\nbackend = \"i2cdev\"\n[acquisition.i2cdev]\nbuses = [\"/dev/i2c-1\"]\n"
                     "[acquisition.sim]\nfaults = [\"0:dead@1\"]\n[[sensor]]\nbus = 0\n"
                     "gyroscope_noise_density = 1e-4\naccelerometer_noise_density = 1e-3\n")
                .find("test.conf:6:11: acquisition.sim.faults: only the sim and sim-wire backends simulate faults"),
            std::string::npos);
}

TEST(Config, AnEmptyOrTooLongPathIsRefusedWhereItStands) {
  EXPECT_EQ(error_of("[socket]\npath = \"\"\n"), "test.conf:2:8: socket.path: must name a file (it is empty)");
  EXPECT_EQ(error_of("[socket]\npath = \"/" + std::string(107, 'a') + "\"\n"),
            "test.conf:2:8: socket.path: longer than the 107 bytes a Unix socket path may have");
  EXPECT_EQ(parse_config("[socket]\npath = \"/" + std::string(106, 'a') + "\"\n", "t.conf").socket.path.size(), 107u);
  EXPECT_EQ(error_of("[mirror]\npath = \"\"\n"), "test.conf:2:8: mirror.path: must name a directory (it is empty)");
}

TEST(Config, ASensorOnABusTheBackendLacksIsRefusedAtItsBusKey) {
  const std::string noise = "gyroscope_noise_density = 1e-4\naccelerometer_noise_density = 1e-3\n";
  const std::string gpio = "[acquisition]\nbackend = \"gpio\"\n[acquisition.gpio]\nscl = [1]\nsda = [2, 3, 4, 5]\n";
  EXPECT_EQ(error_of(gpio + "[[sensor]]\nbus = 9\n" + noise),
            "test.conf:7:7: sensor[0].bus: 9, but acquisition.gpio.sda has 4 lines (buses 0..3)");
  EXPECT_EQ(error_of(gpio + "[[sensor]]\nbus = 3\n" + noise + "[[sensor]]\nbus = 3\n" + noise),
            "test.conf:11:7: sensor[1].bus: 3 with address 0x68 is also sensor[0]'s");
  EXPECT_NO_THROW(parse_config(gpio + "[[sensor]]\nbus = 3\n" + noise + "[[sensor]]\nbus = 3\naddress = 0x69\n" + noise,
                               "t.conf"));
  EXPECT_EQ(error_of("[acquisition]\nbackend = \"gpio\"\n[[sensor]]\nbus = 0\n" + noise),
            "test.conf:4:7: sensor[0].bus: 0, but acquisition.gpio.sda has 0 lines: give one per bus");
  EXPECT_EQ(error_of("[acquisition]\nbackend = \"i2cdev\"\n[acquisition.i2cdev]\nbuses = [\"/dev/i2c-1\"]\n"
                     "[[sensor]]\nbus = 1\n" + noise),
            "test.conf:6:7: sensor[0].bus: 1, but acquisition.i2cdev.buses lists 1 (buses 0..0)");
}

// What check_acquisition() refuses, on a config built in code as probe's
// --backend and the tests build them: the message starts at its source.
TEST(Config, AcquisitionRulesHoldForAConfigBuiltInCode) {
  auto wire = [] {
    DaemonConfig c;
    c.source = "code";
    c.backend = Backend::SimWire;
    c.sensors.resize(2);
    c.sensors[1].bus = 1;
    return c;
  };
  auto error = [](const DaemonConfig& c) {
    try {
      check_acquisition(c);
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_EQ(error(wire()), "");
  DaemonConfig c = wire();
  c.sensors[1].bus = 0;
  EXPECT_EQ(error(c), "code: sensor[1].bus: 0 with address 0x68 is also sensor[0]'s");
  c = wire();
  c.sensors[1].bus = 8;
  EXPECT_EQ(error(c), "code: sensor[1].bus: 8, but the sim-wire backend has 8 buses (buses 0..7)");
  c = wire();
  c.sensors[0].address = 0x05;
  EXPECT_EQ(error(c), "code: sensor[0].address: 0x05 is not a 7-bit device address");
  c = wire();
  c.sensors.clear();
  EXPECT_EQ(error(c), "code: sensor: no [[sensor]] tables: the sim-wire backend needs at least one");
  c = wire();
  c.rate_hz = 2000;
  EXPECT_EQ(error(c), "code: acquisition.rate: 2000 Hz; the MPU outputs at most 1000 Hz");
  c.backend = Backend::Sim;
  EXPECT_EQ(error(c), "") << "the register-free simulator has no MPU limit";
  c = wire();
  c.data_ready = "int";
  EXPECT_EQ(error(c), "code: acquisition.data_ready: \"int\" is not available with the sim-wire backend (no INT "
                      "lines); use \"timer\"");
  c.backend = Backend::Gpio;
  c.gpio.scl = {2};
  c.gpio.sda = {3, 4};
  EXPECT_EQ(error(c), "code: acquisition.gpio.int: data_ready = \"int\" needs one INT line per sensor (2 sensors, 0 lines)");
  c.sensors.resize(1);
  c.gpio.int_lines = {7, 8};
  EXPECT_EQ(error(c), "code: acquisition.gpio.int: data_ready = \"int\" needs one INT line per sensor (1 sensor, 2 lines)");
  c.gpio.int_lines = {7};
  EXPECT_EQ(error(c), "");
  c.gpio.scl = {1, 2, 3};
  EXPECT_EQ(error(c), "code: acquisition.gpio.scl: give one shared SCL line or one per SDA line (2)");
  c = wire();
  c.backend = Backend::I2cDev;
  c.i2c_buses.assign(9, "/dev/i2c-1");
  EXPECT_EQ(error(c), "code: acquisition.i2cdev.buses: 9 adapters, at most 8");
  c = wire();
  fusion::Fault bias;
  bias.kind = fusion::Fault::Kind::Bias;
  c.sim.faults.push_back(bias);
  EXPECT_EQ(error(c), "code: acquisition.sim.faults: the sim-wire backend simulates dead and stuck sensors on the "
                      "wire; bias, step, ramp and noise need the sim backend");
  c.sim.faults[0].sensor = 2;
  EXPECT_EQ(error(c), "code: acquisition.sim.faults: sensor 2 does not exist (sensors 0..1)");
}

TEST(Config, TheSerialBackendTakesWhatTheFirmwareRuns) {
  const std::string head = "[acquisition]\nbackend = \"serial\"\n[acquisition.serial]\ndevice = \"/dev/ttyACM0\"\n";
  const std::string sensor = "[[sensor]]\nbus = 0\n";
  const DaemonConfig c = parse_config(head + sensor, "t.conf");
  EXPECT_EQ(c.backend, Backend::Serial);
  EXPECT_EQ(c.serial.device, "/dev/ttyACM0");
  EXPECT_EQ(c.serial.baud, 921600U);
  EXPECT_EQ(error_of(head + "baud = 115200\n" + sensor),
            "test.conf:5:8: acquisition.serial.baud: 115200: the firmware runs at 921600 or 460800");
  EXPECT_EQ(error_of("[acquisition]\nbackend = \"serial\"\nrate = 1000\n" + sensor),
            "test.conf:3:8: acquisition.rate: 1000 Hz; the firmware samples at 1000/k Hz from 4 to 500 (4, 5, 8, 10, "
            "20, 25, 40, 50, 100, 125, 200, 250, 500)");
  EXPECT_NE(error_of("[acquisition]\nbackend = \"serial\"\nrate = 300\n" + sensor).find("1000/k Hz"), std::string::npos);
  EXPECT_EQ(error_of("[acquisition]\nbackend = \"serial\"\nrate = 500\n[acquisition.serial]\nbaud = 460800\n" + sensor),
            "test.conf:3:8: acquisition.rate: 500 Hz is more than 460800 baud carries (at most 253 Hz)");
  EXPECT_NE(error_of(head + sensor + "gyro_range_dps = 500\n").find("sensor[0].gyro_range_dps: the firmware configures"),
            std::string::npos);
  EXPECT_NE(error_of(head + "[[sensor]]\nbus = 4\n").find("sensor[0].bus: 4, but the firmware reads 4 buses (buses 0..3)"),
            std::string::npos);
}

TEST(Config, AcquisitionRulesNameTheLineInAFile) {
  EXPECT_EQ(error_of("[acquisition]\nbackend = \"sim-wire\"\nrate = 2000\n"),
            "test.conf:3:8: acquisition.rate: 2000 Hz; the MPU outputs at most 1000 Hz");
  EXPECT_EQ(error_of("[acquisition]\nbackend = \"sim-wire\"\ndata_ready = \"int\"\n"),
            "test.conf:3:14: acquisition.data_ready: \"int\" is not available with the sim-wire backend (no INT "
            "lines); use \"timer\"");
  EXPECT_EQ(error_of("[acquisition]\nbackend = \"gpio\"\n[acquisition.gpio]\nscl = [1, 2, 3]\nsda = [2, 3]\n"
                     "[[sensor]]\nbus = 0\n"),
            "test.conf:4:7: acquisition.gpio.scl: give one shared SCL line or one per SDA line (2)");
}

TEST(Config, TheHostCheckRefusesAMissingSocketGroupAndWarnsOfAMissingAdminGroup) {
  const DaemonConfig missing =
      parse_config("[socket]\ngroup = \"imufuse-no-such-group\"\nadmin_group = \"root\"\n", "t.conf");
  try {
    check_on_host(missing);
    ADD_FAILURE() << "accepted a socket.group that does not exist";
  } catch (const ConfigError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("t.conf:2:9: socket.group: no group 'imufuse-no-such-group'", 0), 0u)
        << e.what();
  }
  const DaemonConfig admin = parse_config("[socket]\ngroup = \"root\"\nadmin_group = \"imufuse-no-such-group\"\n", "t.conf");
  const std::vector<std::string> w = check_on_host(admin);
  ASSERT_EQ(w.size(), 1u);
  EXPECT_EQ(w[0], "t.conf:3:15: socket.admin_group: no group 'imufuse-no-such-group' on this system: only root may use `set`");
  EXPECT_TRUE(check_on_host(parse_config("[socket]\ngroup = \"root\"\nadmin_group = \"root\"\n", "t.conf")).empty());
}

TEST(Config, DdsIsOffByDefaultAndReadsEveryKey) {
  EXPECT_FALSE(parse_config("", "test.conf").dds.enabled);
  const DaemonConfig c = parse_config(R"([dds]
enabled = true
domain_id = 42
topic_prefix = "/robot/imu_array"
frame_id = "base_imu"
streams = ["imu", "sensors", "temperature"]
reliability = "reliable"
depth = 20
)", "test.conf");
  EXPECT_TRUE(c.dds.enabled);
  EXPECT_EQ(c.dds.domain_id, 42);
  EXPECT_EQ(c.dds.topic_prefix, "robot/imu_array");  // ROS's leading slash dropped
  EXPECT_EQ(c.dds.frame_id, "base_imu");
  EXPECT_TRUE(c.dds.has(DdsStream::Imu));
  EXPECT_TRUE(c.dds.has(DdsStream::Sensors));
  EXPECT_TRUE(c.dds.has(DdsStream::Temperature));
  EXPECT_FALSE(c.dds.has(DdsStream::Mag));
  EXPECT_FALSE(c.dds.has(DdsStream::Diagnostics));
  EXPECT_TRUE(c.dds.reliable);
  EXPECT_EQ(c.dds.depth, 20);
}

TEST(Config, DdsRefusesWhatRos2CouldNotName) {
  EXPECT_EQ(error_of("[dds]\ndomain_id = 233\n"), "test.conf:2:13: dds.domain_id: value 233 outside [0, 232]");
  EXPECT_EQ(error_of("[dds]\ntopic_prefix = \"imu/\"\n"),
            "test.conf:2:16: dds.topic_prefix: must not start or end with '/' or hold '//'");
  EXPECT_EQ(error_of("[dds]\ntopic_prefix = \"a//b\"\n"),
            "test.conf:2:16: dds.topic_prefix: must not start or end with '/' or hold '//'");
  EXPECT_EQ(error_of("[dds]\ntopic_prefix = \"9lives\"\n"),
            "test.conf:2:16: dds.topic_prefix: a token must not start with a digit");
  EXPECT_EQ(error_of("[dds]\ntopic_prefix = \"my-imu\"\n"),
            "test.conf:2:16: dds.topic_prefix: may hold only letters, digits, '_' and '/' (a ROS 2 topic name)");
  EXPECT_EQ(error_of("[dds]\nstreams = [\"imu\", \"gps\"]\n"),
            "test.conf:2:11: dds.streams: 'gps' is not one of: imu, sensors, mag, temperature, diagnostics");
  EXPECT_EQ(error_of("[dds]\nreliability = \"sometimes\"\n"),
            "test.conf:2:15: dds.reliability: 'sometimes' is not one of: best_effort, reliable");
  EXPECT_EQ(error_of("[dds]\nqos = 1\n"), "test.conf:2:1: dds.qos: unknown key");
  EXPECT_EQ(error_of("[dds]\ntopic_prefix = \"" + std::string(201, 'a') + "\"\n"),
            "test.conf:2:16: dds.topic_prefix: longer than 200 characters");
  EXPECT_EQ(ros_name_error("robot_1/imu_array"), nullptr);
  EXPECT_EQ(dds_stream_bit("diagnostics"), static_cast<unsigned>(DdsStream::Diagnostics));
  EXPECT_FALSE(dds_stream_bit("Imu"));  // names are exact
}
