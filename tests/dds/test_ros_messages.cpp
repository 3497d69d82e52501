// The ROS 2 messages field by field, without a network: REP 145's covariance
// conventions, the stamps, the diagnostics' levels and keys.
#include <gtest/gtest.h>
#include <time.h>

#include <cmath>
#include <cstring>

#include "realtime_stamp.hpp"
#include "ros_messages.hpp"

using namespace imufuse;
using namespace imufuse::daemon::dds;

namespace {

fusion::FusedSample fused_sample() {
  fusion::FusedSample s;
  s.t_ns = 5'000'000'123;
  s.gyro = {0.1, -0.2, 0.3};
  s.accel = {0.01, 0.02, 9.8};
  s.valid = fusion::kAllChannels & ~0x20u;  // accel z had no sensor
  s.variance = {1e-8, 2e-8, 3e-8, 1e-4, 2e-4, fusion::kNaN};
  return s;
}

}  // namespace

TEST(RosMessages, TimeSplitsIntoSecondsAndNanosecondsFlooringNegatives) {
  const auto t = ros_time(1'700'000'000'123'456'789);
  EXPECT_EQ(t.sec, 1'700'000'000);
  EXPECT_EQ(t.nanosec, 123'456'789u);
  const auto n = ros_time(-1);  // 1 ns before the epoch
  EXPECT_EQ(n.sec, -1);
  EXPECT_EQ(n.nanosec, 999'999'999u);
}

TEST(RosMessages, FusedImuCarriesThePosteriorVarianceOnTheDiagonalAndNoOrientation) {
  ImuMsg m{};
  const fusion::FusedSample s = fused_sample();
  fill_imu(m, s, 1'700'000'000'000'000'042, "base_imu");
  EXPECT_STREQ(m.header.frame_id, "base_imu");
  EXPECT_EQ(m.header.stamp.sec, 1'700'000'000);
  EXPECT_EQ(m.header.stamp.nanosec, 42u);
  EXPECT_EQ(m.orientation_covariance[0], -1);  // Imu.msg: no orientation estimate
  EXPECT_EQ(m.angular_velocity.x, 0.1);
  EXPECT_EQ(m.angular_velocity.z, 0.3);
  EXPECT_EQ(m.linear_acceleration.y, 0.02);
  EXPECT_TRUE(std::isnan(m.linear_acceleration.z));  // no output: NaN, as the socket's null
  const double* g = m.angular_velocity_covariance;
  const double* a = m.linear_acceleration_covariance;
  EXPECT_EQ(g[0], 1e-8);
  EXPECT_EQ(g[4], 2e-8);
  EXPECT_EQ(g[8], 3e-8);
  EXPECT_EQ(a[0], 1e-4);
  EXPECT_EQ(a[4], 2e-4);
  EXPECT_TRUE(std::isnan(a[8]));
  for (int k : {1, 2, 3, 5, 6, 7}) {
    EXPECT_EQ(g[k], 0) << k;  // the axes' errors are independent
    EXPECT_EQ(a[k], 0) << k;
  }
}

TEST(RosMessages, APhysicalSensorCarriesItsOwnNoiseVariance) {
  fusion::SensorSample s;
  s.gyro = {1, 2, 3};
  s.accel = {4, 5, 6};
  s.valid = fusion::kGyroChannels;
  const std::array<double, 6> r{1e-6, 2e-6, 3e-6, 4e-3, 5e-3, 6e-3};
  ImuMsg m{};
  fill_sensor_imu(m, s, r, 0, "imu_link");
  EXPECT_EQ(m.angular_velocity.y, 2);
  EXPECT_EQ(m.angular_velocity_covariance[4], 2e-6);
  EXPECT_TRUE(std::isnan(m.linear_acceleration.x));  // its accelerometer gave nothing
  EXPECT_TRUE(std::isnan(m.linear_acceleration_covariance[0]));
}

TEST(RosMessages, MagneticFieldAndTemperatureSayUnknownCovarianceWithZeros) {
  MagneticFieldMsg m{};
  fill_magnetic_field(m, {2e-5, -4e-6, -4.2e-5}, 0, "imu_link");
  EXPECT_EQ(m.magnetic_field.z, -4.2e-5);
  for (double c : m.magnetic_field_covariance) EXPECT_EQ(c, 0);
  TemperatureMsg t{};
  fill_temperature(t, 31.5, 0, "imu_link");
  EXPECT_EQ(t.temperature, 31.5);
  EXPECT_EQ(t.variance, 0);
}

TEST(RosMessages, DiagnosticsHaveTheFusedImuAndEverySensorWithLevelsFromHealth) {
  codec::StatusReport r;
  r.samples = 1000;
  r.rate_hz = 200;
  r.dropped = 3;
  r.backend = "sim";
  const char* states[] = {"ok", "suspect", "excluded", "recovering"};
  for (int i = 0; i < 4; ++i) {
    codec::SensorStatus s;
    s.index = i;
    s.model = "mpu9150";
    s.in_use = i != 2;
    s.health = states[i];
    s.reason = i == 2 ? "stuck" : "none";
    s.counters["nack"] = static_cast<std::uint64_t>(i);
    r.sensors.push_back(s);
  }
  std::vector<daemon::SensorInfo> info(4);
  info[1].bus = "/dev/i2c-2";
  DiagnosticsMessage d;
  const DiagnosticArrayMsg& m = d.build(r, info, {{"written", 7}}, "imufuse", 0, "imu_link");
  ASSERT_EQ(m.status._length, 5u);
  const auto& fused = m.status._buffer[0];
  EXPECT_STREQ(fused.name, "imufuse: fused IMU");
  EXPECT_EQ(fused.level, kDiagWarn);  // 3 of 4 in use
  EXPECT_STREQ(fused.message, "3 of 4 sensors in use");
  bool saw_dropped = false, saw_written = false;
  for (std::uint32_t k = 0; k < fused.values._length; ++k) {
    const auto& kv = fused.values._buffer[k];
    if (std::strcmp(kv.key, "dropped") == 0) saw_dropped = std::strcmp(kv.value, "3") == 0;
    if (std::strcmp(kv.key, "dds_written") == 0) saw_written = std::strcmp(kv.value, "7") == 0;
  }
  EXPECT_TRUE(saw_dropped);
  EXPECT_TRUE(saw_written);
  const std::uint8_t want[] = {kDiagOk, kDiagWarn, kDiagError, kDiagWarn};
  for (int i = 0; i < 4; ++i) EXPECT_EQ(m.status._buffer[1 + i].level, want[i]) << i;
  EXPECT_STREQ(m.status._buffer[3].message, "excluded: stuck");
  EXPECT_STREQ(m.status._buffer[2].hardware_id, "mpu9150 at 0x68 on /dev/i2c-2");
  EXPECT_EQ(diagnostic_level("unknown"), kDiagStale);

  r.samples = 0;  // a rebuild replaces everything
  const DiagnosticArrayMsg& again = d.build(r, info, {}, "imufuse", 0, "imu_link");
  EXPECT_EQ(again.status._buffer[0].level, kDiagStale);
}

TEST(RealtimeStamp, TheOffsetIsTheSystemClocksAndStaysPutWithoutAStep) {
  RealtimeStamp s;
  timespec m{}, r{};
  clock_gettime(CLOCK_MONOTONIC, &m);
  clock_gettime(CLOCK_REALTIME, &r);
  const std::int64_t mono = m.tv_sec * 1'000'000'000LL + m.tv_nsec, real = r.tv_sec * 1'000'000'000LL + r.tv_nsec;
  EXPECT_NEAR(static_cast<double>(s.to_realtime(mono) - real), 0, 1e6);  // within 1 ms
  const std::int64_t before = s.offset_ns();
  EXPECT_FALSE(s.recheck());
  EXPECT_EQ(s.offset_ns(), before);  // every stamp keeps the same offset
  EXPECT_EQ(s.steps(), 0u);
}
