#include <gtest/gtest.h>

#include <sched.h>

#include "daemon_config.hpp"

using namespace imufuse::config;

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
