// The client's reading of STATUS: what the daemon encodes comes back whole,
// and a report from an older daemon says which figures it lacks instead of
// reading its absence as zeros.
#include <gtest/gtest.h>

#include <string>

#include "client_messages.hpp"
#include "protocol_codec.hpp"

using namespace imufuse;

namespace {

// The fields every protocol-1.x STATUS has; `extra` goes before the end.
std::string status_line(const std::string& extra) {
  return R"({"class":"STATUS","rate":200.0,"samples":4000,"overruns":1,)"
         R"("jitter_ns":{"p50":1200,"p99":45000,"max":250000},"clients":1,"dropped":0,"uptime_s":20.5,)"
         R"("gyro_bandwidth":10.0,"accel_bandwidth":10.0,"decimate":1,"backend":"sim","sensors":[])" +
         extra + "}";
}

}  // namespace

TEST(ClientStatus, ReadsBackWhatTheDaemonEncodes) {
  codec::StatusReport r;
  r.rate_hz = 1000;
  r.samples = 123456;
  r.jitter_p50_ns = 3000;
  r.jitter_p99_ns = 80000;
  r.jitter_max_ns = 7'000'000;
  r.latency_p50_ns = 40000;
  r.latency_p99_ns = 210000;
  r.latency_max_ns = 3'000'000;
  r.recent_jitter = {9998, 2000, 30000, 95000, 9.25};
  r.recent_latency = {9990, 41000, 120000, 260000, 9.0};
  r.backend = "sim";
  codec::SensorStatus s0;
  s0.model = "mpu9150";
  s0.in_use = true;
  s0.counters = {{"nack", 2}};
  s0.health = "excluded";
  s0.reason = "inconsistent";
  s0.health_counters = {{"excluded", 1}, {"missing", 0}};
  r.sensors.push_back(s0);
  std::string line;
  codec::encode_status(r, line);
  line.pop_back();  // the newline

  codec::StatusReport back;
  std::string err;
  ASSERT_TRUE(tools::parse_status(line, back, err)) << err;
  EXPECT_TRUE(back.latency_known);
  EXPECT_EQ(back.latency_p99_ns, 210000);
  ASSERT_TRUE(back.recent_known);
  EXPECT_EQ(back.recent_jitter.count, 9998u);
  EXPECT_EQ(back.recent_jitter.p50_ns, 2000);
  EXPECT_EQ(back.recent_jitter.p99_ns, 30000);
  EXPECT_EQ(back.recent_jitter.max_ns, 95000);
  EXPECT_DOUBLE_EQ(back.recent_jitter.seconds, 9.25);
  EXPECT_DOUBLE_EQ(back.recent_latency.seconds, 9.0);
  EXPECT_EQ(back.recent_latency.count, 9990u);
  EXPECT_EQ(back.recent_latency.p99_ns, 120000);
  EXPECT_EQ(back.recent_latency.max_ns, 260000);
  ASSERT_EQ(back.sensors.size(), 1u);
  EXPECT_EQ(back.sensors[0].counters.at("nack"), 2u);
  EXPECT_TRUE(back.sensors[0].health_known);
  EXPECT_EQ(back.sensors[0].health, "excluded");
  EXPECT_EQ(back.sensors[0].reason, "inconsistent");
  EXPECT_EQ(back.sensors[0].health_counters, s0.health_counters);
}

TEST(ClientStatus, AProtocol12DaemonReportsNoHealth) {
  std::string line = status_line("");
  const std::string empty = R"("sensors":[])";
  line.replace(line.find(empty), empty.size(),
               R"("sensors":[{"index":0,"model":"mpu9150","in_use":true,"counters":{"nack":0}}])");
  codec::StatusReport r;
  std::string err;
  ASSERT_TRUE(tools::parse_status(line, r, err)) << err;
  ASSERT_EQ(r.sensors.size(), 1u);
  EXPECT_FALSE(r.sensors[0].health_known);
  EXPECT_TRUE(r.sensors[0].health_counters.empty());
}

TEST(ClientStatus, AProtocol11DaemonHasLatencyButNoRecentFigures) {
  codec::StatusReport r;
  std::string err;
  ASSERT_TRUE(tools::parse_status(status_line(R"(,"latency_ns":{"p50":1,"p99":2,"max":3})"), r, err)) << err;
  EXPECT_TRUE(r.latency_known);
  EXPECT_EQ(r.latency_max_ns, 3);
  EXPECT_FALSE(r.recent_known);
}

TEST(ClientStatus, AProtocol10DaemonHasNeither) {
  codec::StatusReport r;
  std::string err;
  ASSERT_TRUE(tools::parse_status(status_line(""), r, err)) << err;
  EXPECT_FALSE(r.latency_known);
  EXPECT_FALSE(r.recent_known);
  EXPECT_EQ(r.jitter_p99_ns, 45000);
}

TEST(ClientStatus, AMalformedRecentBlockIsAnError) {
  codec::StatusReport r;
  std::string err;
  EXPECT_FALSE(tools::parse_status(status_line(R"(,"recent":{"jitter_ns":{"p50":1},"latency_ns":{}})"), r, err));
  EXPECT_NE(err.find("STATUS"), std::string::npos) << err;
}
