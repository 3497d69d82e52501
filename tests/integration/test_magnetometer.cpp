// The MPU-9150's magnetometer end to end on sim-wire (issue 14): read through
// the engine, in the array frame on the socket (raw[i].mag, VERSION's mask),
// as in_magn_* files in the mirror the way the kernel's ak8975 driver writes
// them, and as mag{i}_* columns in a recording. Never fused.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "daemon_process.hpp"
#include "imufuse/protocol.h"
#include "temp_dir.hpp"

using imufuse::test::DaemonProcess;
using imufuse::test::TempDir;
using imufuse::test::TestClient;
using json = nlohmann::json;
using namespace std::chrono_literals;

namespace {

// Sensor 0: an MPU-9150 with its magnetometer on, mounted turned 90° about z;
// sensor 1: one without.
constexpr const char* kConf = R"([acquisition]
backend = "sim-wire"
[[sensor]]
bus = 0
model = "mpu9150"
magnetometer = true
mount_matrix = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]
gyroscope_noise_density = 1e-4
accelerometer_noise_density = 1e-3
[[sensor]]
bus = 1
model = "mpu9150"
gyroscope_noise_density = 1e-4
accelerometer_noise_density = 1e-3
)";

// The simulated AK8975's default field, µT, in its own axes, and in the MPU's
// (x = y_ak, y = x_ak, z = -z_ak).
constexpr double kFieldMpu[3] = {-5.0, 20.0, -42.0};

std::unique_ptr<DaemonProcess> start(const TempDir& d) {
  imufuse::test::write_file(d.path("imufused.conf"), kConf);
  return std::make_unique<DaemonProcess>(IMUFUSED_BIN, std::vector<std::string>{"--config", d.path("imufused.conf")},
                                         d.dir().string());
}

std::string slurp(const std::string& path) { return imufuse::test::read_file(path); }

TEST(Magnetometer, TheFieldReachesTheSocketInTheArrayFrameAndIsNeverFused) {
  TempDir d;
  auto p = start(d);
  TestClient c(p->socket_path());
  const auto v = c.line_of("VERSION");
  ASSERT_TRUE(v) << p->log();
  EXPECT_EQ(json::parse(*v)["magnetometers"], 1) << "sensor 0 only";
  c.send("{\"cmd\":\"watch\",\"raw\":true}\n");
  ASSERT_TRUE(c.line_of("WATCH"));
  int with_mag = 0, samples = 0;
  for (; samples < 100; ++samples) {
    const auto l = c.line_of("IMU");
    ASSERT_TRUE(l) << p->log();
    const json j = json::parse(*l);
    EXPECT_FALSE(j.contains("mag")) << "the fused sample has no field";
    EXPECT_FALSE(j["raw"][1].contains("mag")) << "sensor 1 has no magnetometer";
    if (!j["raw"][0].contains("mag")) continue;
    ++with_mag;
    // The mount matrix turns (x, y, z) into (-y, x, z).
    const double want[3] = {-kFieldMpu[1], kFieldMpu[0], kFieldMpu[2]};
    for (int a = 0; a < 3; ++a) EXPECT_NEAR(j["raw"][0]["mag"][a].get<double>() * 1e6, want[a], 0.4) << *l;
  }
  // 100 Hz at most from a 200 Hz stream: about every other sample.
  EXPECT_GE(with_mag, 35);
  EXPECT_LE(with_mag, 55);
}

TEST(Magnetometer, ABinaryRawWatchGetsTheFieldInTypeFourFrames) {
  TempDir d;
  auto p = start(d);
  TestClient c(p->socket_path());
  ASSERT_TRUE(c.line_of("VERSION")) << p->log();
  c.send("{\"cmd\":\"watch\",\"format\":\"binary\",\"raw\":true}\n");
  ASSERT_TRUE(c.line_of("WATCH"));
  // Per sample: type 1, then type 4 when sensor 0's AK8975 measured, then type 3.
  int samples = 0, with_mag = 0;
  std::uint8_t last = 0;
  std::uint64_t imu_seq = 0;
  bool mag_this_sample = false;
  while (samples < 100) {
    std::string f = c.bytes(IMUFUSE_HEADER_SIZE);
    ASSERT_EQ(f.size(), IMUFUSE_HEADER_SIZE) << p->log();
    const std::size_t len = imufuse_frame_length(f.data());
    ASSERT_GE(len, IMUFUSE_HEADER_SIZE + IMUFUSE_CRC_SIZE);
    f += c.bytes(len - IMUFUSE_HEADER_SIZE);
    ASSERT_EQ(imufuse_frame_check(f.data(), f.size()), IMUFUSE_FRAME_OK);
    const auto type = static_cast<std::uint8_t>(f[5]);
    const std::uint64_t seq = imufuse_le64(f.data() + 8);
    if (type == IMUFUSE_FRAME_IMU) {
      ASSERT_NE(last, IMUFUSE_FRAME_IMU) << "an IMU frame without its raw frame";
      imu_seq = seq;
      mag_this_sample = false;
    } else if (type == IMUFUSE_FRAME_MAG) {
      ASSERT_EQ(last, IMUFUSE_FRAME_IMU) << "type 4 comes between a sample's type 1 and type 3";
      EXPECT_EQ(seq, imu_seq);
      ASSERT_EQ(static_cast<std::uint8_t>(f[24]), 1) << "sensor 0 only has a magnetometer";
      ASSERT_EQ(len, IMUFUSE_MAG_FRAME_SIZE(1));
      imufuse_mag_sensor m;
      std::memcpy(&m, f.data() + IMUFUSE_RAW_HEAD_SIZE, sizeof m);
      EXPECT_EQ(m.index, 0);
      // As raw[0].mag in JSON: the mount matrix turns (x, y, z) into (-y, x, z).
      const double want[3] = {-kFieldMpu[1], kFieldMpu[0], kFieldMpu[2]};
      for (int a = 0; a < 3; ++a) EXPECT_NEAR(m.field[a] * 1e6, want[a], 0.4);
      mag_this_sample = true;
    } else if (type == IMUFUSE_FRAME_RAW) {
      EXPECT_EQ(seq, imu_seq);
      with_mag += mag_this_sample ? 1 : 0;
      ++samples;
    }
    last = type;
  }
  EXPECT_GE(with_mag, 35);
  EXPECT_LE(with_mag, 55);
}

TEST(Magnetometer, TheMirrorHasTheKernelsAk8975Files) {
  TempDir d;
  auto p = start(d);
  const std::string dev1 = p->mirror_path() + "/iio:device1", dev2 = p->mirror_path() + "/iio:device2";
  const auto t0 = std::chrono::steady_clock::now();
  while (slurp(dev1 + "/in_magn_z_raw").empty() && std::chrono::steady_clock::now() - t0 < 10s)
    std::this_thread::sleep_for(50ms);
  // The default fuse-ROM values of the simulated part, ASA 0xA0 0xA4 0x9E in
  // the AK8975's axes: gauss per count truncated to micro-gauss as the
  // kernel prints it, ((ASA + 128) * 3000) / 256, in the MPU's axes.
  EXPECT_EQ(slurp(dev1 + "/in_magn_x_scale"), "0.003421\n");
  EXPECT_EQ(slurp(dev1 + "/in_magn_y_scale"), "0.003375\n");
  EXPECT_EQ(slurp(dev1 + "/in_magn_z_scale"), "0.003351\n");
  EXPECT_EQ(slurp(dev1 + "/in_magn_mount_matrix"), "0, -1, 0; 1, 0, 0; 0, 0, 1\n");
  const char* axes[] = {"x", "y", "z"};
  for (int a = 0; a < 3; ++a) {
    const std::string raw = slurp(dev1 + "/in_magn_" + axes[a] + "_raw");
    ASSERT_FALSE(raw.empty()) << p->log();
    const double gauss = std::stod(raw) * std::stod(slurp(dev1 + "/in_magn_" + axes[a] + "_scale"));
    EXPECT_NEAR(gauss * 100, kFieldMpu[a], 0.4) << "raw x scale is the field in gauss (1 G = 100 uT), sensor frame";
  }
  EXPECT_EQ(slurp(dev2 + "/in_magn_x_raw"), "") << "no magnetometer, no file";
  EXPECT_EQ(slurp(dev2 + "/in_magn_x_scale"), "");
}

TEST(Magnetometer, ARecordingHasTheColumnsOfTheSensorsWithOne) {
  TempDir d;
  auto p = start(d);
  TestClient wait_for_it(p->socket_path());
  ASSERT_TRUE(wait_for_it.line_of("VERSION")) << p->log();
  const std::string csv = d.path("rec.csv");
  const std::string cmd = std::string(IMUFUSE_BIN) + " record --socket " + p->socket_path() + " --raw --seconds 0.5 -o " +
                          csv + " 2>" + d.path("rec.err");
  ASSERT_EQ(std::system(cmd.c_str()), 0) << slurp(d.path("rec.err"));
  std::istringstream in(slurp(csv));
  std::string header;
  std::getline(in, header);
  EXPECT_NE(header.find(",temp1,mag0_x,mag0_y,mag0_z"), std::string::npos) << header;
  EXPECT_EQ(header.find("mag1_"), std::string::npos) << header;
  int rows = 0, with_mag = 0;
  for (std::string row; std::getline(in, row); ++rows) with_mag += row.back() != ',';
  EXPECT_GE(rows, 50) << "half a second at 200 Hz";
  EXPECT_GE(with_mag, 10) << "rows with the last column, mag0_z, filled";
}

TEST(Magnetometer, TwoOnOneBusAreRefused) {
  TempDir d;
  imufuse::test::write_file(d.path("two.conf"),
                            "[acquisition]\nbackend = \"sim-wire\"\n[[sensor]]\nbus = 0\nmagnetometer = true\n"
                            "[[sensor]]\nbus = 0\naddress = 0x69\nmagnetometer = true\n");
  DaemonProcess p(IMUFUSED_BIN, {"--config", d.path("two.conf"), "--check-config"}, d.dir().string(), {}, false, false);
  EXPECT_EQ(p.wait(10s), 78);
  EXPECT_NE(p.log().find("two.conf:9:16: sensor[1].magnetometer: sensor[0] on bus 0 has its magnetometer on too"),
            std::string::npos)
      << p.log();
}

}  // namespace
