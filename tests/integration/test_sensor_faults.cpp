// imufused with sensor faults injected on its sim backend (acquisition.sim.faults):
// the health model takes the faulty sensors out in time, the stream goes on
// without a gap, and status and the mirror say which sensor is out and why.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "daemon_process.hpp"
#include "temp_dir.hpp"

using imufuse::test::DaemonProcess;
using imufuse::test::TempDir;
using imufuse::test::TestClient;
using json = nlohmann::json;
using namespace std::chrono_literals;

namespace {

// 200 Hz, so sample k is at simulated time k / 200 s. Sensor 1 dies at 3 s
// (time for a slow, sanitized start to connect first); sensor 2's gyro x
// steps by 0.05 rad/s (about 20 of its sigmas) at 6 s, well after the health
// model's 2 s of learning. How fast steps of 3 and 5 sigmas
// are caught is measured on the same pipeline by report_health.
constexpr const char* kConfig = R"([acquisition]
backend = "sim"
rate = 200
[acquisition.sim]
faults = ["1:dead@3", "2:step:0.05:gyro_x@6"]
[realtime]
priority = 0
)";
constexpr std::uint64_t kDeadAt = 600, kStepAt = 1200, kEnd = 1700;

std::string slurp(const std::string& path) { return imufuse::test::read_file(path); }

}  // namespace

TEST(SensorFaults, ADeadAndABiasedSensorLeaveTheFusionAndTheStreamGoesOn) {
  TempDir d;
  imufuse::test::write_file(d.path("imufused.conf"), kConfig);
  DaemonProcess p(IMUFUSED_BIN, {"--config", d.path("imufused.conf")}, d.dir().string());
  TestClient c(p.socket_path());
  c.send("{\"cmd\":\"watch\",\"format\":\"json\"}\n");
  ASSERT_TRUE(c.line_of("WATCH"));

  std::map<std::uint64_t, json> by_seq;
  std::uint64_t first = 0, last = 0;
  bool have_first = false;
  while (last < kEnd) {
    const auto l = c.line(5000ms);
    ASSERT_TRUE(l) << "the stream stopped at seq " << last << "\n" << p.log();
    const json m = json::parse(*l);
    ASSERT_NE(m["class"], "DROPPED") << *l;
    if (m["class"] != "IMU") continue;
    const auto seq = m["seq"].get<std::uint64_t>();
    if (have_first) {
      ASSERT_EQ(seq, last + 1) << "a gap in the stream";
    }
    if (!have_first) first = seq;
    have_first = true;
    last = seq;
    by_seq[seq] = m;
  }
  ASSERT_LT(first, kDeadAt) << "the client connected too late to see the faults";

  double gyro_x_sum = 0;
  int gyro_x_n = 0;
  for (const auto& [seq, m] : by_seq) {
    const unsigned used = m["used"].get<unsigned>();
    // Dead: out in the very sample it dies.
    if (seq >= kDeadAt) {
      ASSERT_EQ(used & 2u, 0u) << "sensor 1 still used at seq " << seq;
    }
    if (seq >= 50 && seq < kDeadAt) {
      ASSERT_NE(used & 2u, 0u) << "sensor 1 out before its fault, seq " << seq;
    }
    // A step on one axis takes sensor 2 out of that channel only: it still
    // contributes to the other five, so it stays in `used` (the channels'
    // union); status says it is excluded, and why.
    ASSERT_NE(used & 4u, 0u) << "sensor 2 lost from every channel at seq " << seq;
    ASSERT_NE(used & 9u, 0u) << "the healthy sensors 0 and 3 must stay, seq " << seq;
    if (seq >= kStepAt + 20) {
      gyro_x_sum += m["gyro"][0].get<double>();
      ++gyro_x_n;
    }
  }
  // The step, had it stayed in with a quarter of the weight, would pull the
  // fused gyro x by about 0.0125 rad/s (0.017 with three sensors left).
  ASSERT_GT(gyro_x_n, 100);
  EXPECT_LT(std::abs(gyro_x_sum / gyro_x_n), 0.003) << "the fused gyro x follows the faulty sensor";

  c.send("{\"cmd\":\"status\"}\n");
  const auto line = c.line_of("STATUS", 5000ms);
  ASSERT_TRUE(line);
  const json st = json::parse(*line);
  ASSERT_EQ(st["sensors"].size(), 4u);
  const json& s = st["sensors"];
  EXPECT_EQ(s[0]["health"]["state"], "ok") << s[0].dump();
  EXPECT_EQ(s[1]["health"]["state"], "excluded") << s[1].dump();
  EXPECT_EQ(s[1]["health"]["reason"], "missing") << s[1].dump();
  EXPECT_GE(s[1]["health"]["counters"]["missing"].get<std::uint64_t>(), 6u * (kEnd - kDeadAt));
  EXPECT_EQ(s[2]["health"]["state"], "excluded") << s[2].dump();
  EXPECT_EQ(s[2]["health"]["reason"], "inconsistent") << s[2].dump();
  EXPECT_GE(s[2]["health"]["counters"]["excluded"].get<std::uint64_t>(), 1u);
  EXPECT_EQ(s[3]["health"]["state"], "ok") << s[3].dump();
  EXPECT_FALSE(s[1]["in_use"].get<bool>());
  EXPECT_TRUE(s[0]["in_use"].get<bool>());
  EXPECT_TRUE(s[2]["in_use"].get<bool>()) << "out of gyro x only";

  // The mirror at its 10 Hz: wait for it rather than for a fixed time.
  // iio:device0 is the fused IMU, iio:device(i+1) sensor i.
  const std::string sensor1 = p.mirror_path() + "/iio:device2", sensor2 = p.mirror_path() + "/iio:device3";
  const auto t0 = std::chrono::steady_clock::now();
  while (slurp(sensor2 + "/health_state") != "excluded\n" && std::chrono::steady_clock::now() - t0 < 10s)
    std::this_thread::sleep_for(50ms);
  EXPECT_EQ(slurp(p.mirror_path() + "/iio:device1/health_state"), "ok\n");
  EXPECT_EQ(slurp(sensor1 + "/health_state"), "excluded\n");
  EXPECT_EQ(slurp(sensor1 + "/health_reason"), "missing\n");
  EXPECT_EQ(slurp(sensor2 + "/health_state"), "excluded\n");
  EXPECT_EQ(slurp(sensor2 + "/health_reason"), "inconsistent\n");
  const std::string counters = slurp(sensor2 + "/health_counters");
  EXPECT_NE(counters.find("\nexcluded "), std::string::npos) << counters;
  EXPECT_EQ(counters.find("\nexcluded 0\n"), std::string::npos) << counters;
  EXPECT_EQ(slurp(p.mirror_path() + "/iio:device0/health_state"), "") << "the fused device has no health files";
}

TEST(SensorFaults, AConfiguredFaultMustFitTheBackendAndTheSensors) {
  TempDir d;
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"[acquisition]\nbackend = \"sim\"\n[acquisition.sim]\nfaults = [\"4:dead@1\"]\n",
       ":4:11: acquisition.sim.faults: sensor 4 does not exist (sensors 0..3)"},
      {"[acquisition]\nbackend = \"sim\"\n[acquisition.sim]\nfaults = [\"1:melt@1\"]\n",
       ":4:11: acquisition.sim.faults: '1:melt@1': expected IDX:KIND@T_S"},
      {"[acquisition]\nbackend = \"sim-wire\"\n[acquisition.sim]\nfaults = [\"1:dead@1\", \"1:bias:1@2\"]\n",
       ":4:23: acquisition.sim.faults: the sim-wire backend simulates dead and stuck"},
      {"[acquisition]\nbackend = \"sim\"\n[acquisition.sim]\nfaults = \"1:dead@1\"\n",
       ":4:10: acquisition.sim.faults: expected an array of strings"},
  };
  for (const auto& [conf, want] : bad) {
    imufuse::test::write_file(d.path("bad.conf"), conf);
    DaemonProcess p(IMUFUSED_BIN, {"--config", d.path("bad.conf"), "--check-config"}, d.dir().string(), {}, false,
                    false);
    EXPECT_EQ(p.wait(10s), 78) << conf;
    EXPECT_NE(p.log().find(d.path("bad.conf") + want), std::string::npos) << conf << "\n" << p.log();
  }
}
