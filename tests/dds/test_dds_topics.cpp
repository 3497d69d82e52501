// The daemon's ROS 2 topics as subscribers see them, on the loopback: a
// Cyclone DDS reader (the middleware the daemon uses) and an eProsima Fast
// DDS one (ROS 2's default, an independent implementation) each get the
// samples the socket gives, value for value, with the filter's variances.
#include <gtest/gtest.h>
#include <signal.h>
#include <time.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <map>
#include <mutex>
#include <optional>
#include <sstream>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "daemon_config.hpp"
#include "daemon_process.hpp"
#include "listener_process.hpp"
#include "protocol_codec.hpp"
#include "realtime_stamp.hpp"
#include "temp_dir.hpp"

using imufuse::test::DaemonProcess;
using imufuse::test::ListenedImu;
using imufuse::test::ListenerProcess;
using imufuse::test::TempDir;
using imufuse::test::TestClient;
using json = nlohmann::json;
using namespace std::chrono_literals;

namespace {

// A DDS domain of each test's own, as ctest runs them side by side and each
// domain has ports of its own. Below 102: domain d's ports are 7400 + 250 d
// and up, and above that they reach Linux's ephemeral ports (32768-60999),
// which any process may hold. (The benchmark takes 90-99.)
int test_domain() {
  static const char* const kTests[] = {
      "ACycloneSubscriberGetsEverySampleInOrderWithTheSocketsValuesAndVariances",
      "AFastDdsSubscriberReadsTheFusedImuWithTheSensorDataQos",
      "AStalledReliableSubscriberCannotSlowAcquisition",
      "EachSensorHasATopicWithItsCalibratedSample",
      "ASensorsMagnetometerHasATopicWithTheSocketsField",
      "DiagnosticsComeOnceASecondWithEverySensor",
  };
  const std::string name = ::testing::UnitTest::GetInstance()->current_test_info()->name();
  for (std::size_t i = 0; i < std::size(kTests); ++i)
    if (name == kTests[i]) return 70 + static_cast<int>(i);
  ADD_FAILURE() << name << " has no DDS domain of its own in test_domain()";
  return 69;
}

std::string config(int domain, double rate, bool reliable, const std::string& streams) {
  // A deep socket queue: the test's reader may be starved for seconds on a
  // loaded machine, and a sample the daemon drops for it is one it cannot
  // compare.
  return "[socket]\nqueue_depth = 16384\n[acquisition]\nbackend = \"sim\"\nrate = " + std::to_string(rate) +
         "\n[dds]\nenabled = true\ndomain_id = " + std::to_string(domain) + "\nframe_id = \"array_imu\"\n" +
         (reliable ? "reliability = \"reliable\"\n" : "") + (streams.empty() ? "" : "streams = " + streams + "\n");
}

std::unique_ptr<DaemonProcess> start_daemon(const TempDir& d, double rate, bool reliable,
                                            const std::string& streams = "") {
  imufuse::test::write_file(d.path("imufused.conf"), config(test_domain(), rate, reliable, streams));
  return std::make_unique<DaemonProcess>(
      IMUFUSED_BIN, std::vector<std::string>{"--config", d.path("imufused.conf")}, d.dir().string(),
      std::map<std::string, std::string>{{"CYCLONEDDS_URI", "file://" IMUFUSE_DDS_LOOPBACK_XML}});
}

// Every sample a JSON watcher gets, by t_ns, read on a thread of its own so
// that the daemon never has to drop one for it.
class SocketRecorder {
 public:
  explicit SocketRecorder(const std::string& socket, bool raw = false) : client_(socket) {
    client_.send(raw ? R"({"cmd":"watch","format":"json","raw":true})" "\n" : R"({"cmd":"watch","format":"json"})" "\n");
    // Watching once the daemon says so and a first sample is in: what DDS
    // delivers after this, the socket has too.
    EXPECT_TRUE(client_.line_of("WATCH", 5000ms)) << "the daemon did not acknowledge the watch";
    if (auto first = client_.line_of("IMU", 5000ms)) lines_.push_back(std::move(*first));
    thread_ = std::thread([this] { run(); });
  }
  ~SocketRecorder() { stop(); }
  void stop() {
    done_ = true;
    if (thread_.joinable()) thread_.join();
  }
  // What came so far, parsed here rather than on the reading thread, which
  // must keep up at 1 kHz under the sanitizers too.
  std::map<std::int64_t, imufuse::codec::DecodedSample> samples() {
    std::vector<std::string> lines;
    {
      std::lock_guard<std::mutex> l(m_);
      lines = lines_;
    }
    std::map<std::int64_t, imufuse::codec::DecodedSample> out;
    dropped_ = 0;
    for (const std::string& line : lines) {
      imufuse::codec::DecodedSample s;
      std::string err;
      if (imufuse::codec::parse_sample_json(line, s, err))
        out[s.fused.t_ns] = s;
      else if (imufuse::codec::message_class(line) == "DROPPED")
        ++dropped_;
    }
    return out;
  }
  std::uint64_t dropped() {
    samples();
    return dropped_;
  }

 private:
  void run() {
    while (!done_) {
      auto line = client_.line(200ms);
      if (!line) continue;
      std::lock_guard<std::mutex> l(m_);
      lines_.push_back(std::move(*line));
    }
  }
  TestClient client_;
  std::thread thread_;
  std::atomic<bool> done_{false};
  std::uint64_t dropped_ = 0;
  std::mutex m_;
  std::vector<std::string> lines_;
};

std::vector<ListenedImu> listen(ListenerProcess& l, std::size_t count, std::chrono::milliseconds timeout) {
  std::vector<ListenedImu> got;
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (got.size() < count && std::chrono::steady_clock::now() < deadline) {
    auto line = l.line(1000ms);
    if (!line) continue;
    if (auto m = imufuse::test::parse_listened(*line)) got.push_back(*m);
  }
  return got;
}

// The daemon's own estimate, the tightest of a few bracketing reads: two
// plain reads can be a preemption apart on a loaded machine.
std::int64_t realtime_minus_monotonic() { return imufuse::daemon::dds::RealtimeStamp::measure_offset(); }

void expect_same(double want, double got, const char* what, std::size_t k) {
  if (std::isnan(want))
    EXPECT_TRUE(std::isnan(got)) << what << " of sample " << k;
  else
    EXPECT_EQ(want, got) << what << " of sample " << k;  // to the bit: both print round-trip forms
}

// The offset of the stamps to t_ns, from the first DDS sample that can be
// told for sure: the socket sample within 3 ms of its stamp on this
// process's reading of the clocks whose gyro is the same to the bit. (The
// first DDS samples of a reliable reader can be the writer's kept history,
// from before the socket watched.) `gyro_of` picks what to compare.
template <class Samples, class GyroOf>
std::optional<std::int64_t> stamp_offset(const std::vector<ListenedImu>& dds, const Samples& socket, GyroOf gyro_of) {
  const std::int64_t clocks = realtime_minus_monotonic();
  for (const ListenedImu& m : dds) {
    const std::int64_t guess = m.stamp_ns - clocks;
    for (auto it = socket.lower_bound(guess - 3'000'000); it != socket.end() && it->first <= guess + 3'000'000; ++it) {
      const auto* g = gyro_of(it->second);
      if (g && (*g)[0] == m.gyro[0] && (*g)[1] == m.gyro[1] && (*g)[2] == m.gyro[2]) return m.stamp_ns - it->first;
    }
  }
  ADD_FAILURE() << "no DDS sample is a socket sample within 3 ms of its stamp (the socket has "
                << (socket.empty() ? std::string("none")
                                   : "t_ns " + std::to_string(socket.begin()->first) + " to " +
                                         std::to_string(socket.rbegin()->first))
                << "; the first stamp less the clocks' offset is " << dds.front().stamp_ns - clocks << ")";
  return std::nullopt;
}

const imufuse::fusion::Vec3* fused_gyro(const imufuse::codec::DecodedSample& s) { return &s.fused.gyro; }

// What both implementations must show: the DDS samples are the socket's,
// each stamp the sample's t_ns plus one constant (the system clock's offset),
// the values and variances to the bit, in order. Returns the socket seqs of
// the DDS samples from the socket's first on; at most a writer history's
// worth (5) may come from before it.
std::vector<std::uint64_t> check_against_socket(const std::vector<ListenedImu>& dds,
                                                const std::map<std::int64_t, imufuse::codec::DecodedSample>& socket) {
  std::vector<std::uint64_t> seqs;
  if (dds.empty() || socket.empty()) {
    ADD_FAILURE() << dds.size() << " DDS samples, " << socket.size() << " socket samples";
    return seqs;
  }
  const auto found = stamp_offset(dds, socket, fused_gyro);
  if (!found) return seqs;
  const std::int64_t offset = *found;
  EXPECT_NEAR(static_cast<double>(offset), static_cast<double>(realtime_minus_monotonic()), 1e6);
  std::size_t before = 0;
  for (std::size_t k = 0; k < dds.size(); ++k) {
    const ListenedImu& m = dds[k];
    if (m.stamp_ns - offset < socket.begin()->first) {
      ++before;
      continue;
    }
    const auto s = socket.find(m.stamp_ns - offset);
    if (s == socket.end()) {
      ADD_FAILURE() << "DDS sample " << k << ": no socket sample at t_ns = stamp - offset";
      continue;
    }
    const imufuse::fusion::FusedSample& f = s->second.fused;
    seqs.push_back(f.seq);
    EXPECT_EQ(m.frame_id, "array_imu");
    EXPECT_EQ(m.orientation_cov0, -1);
    for (int a = 0; a < 3; ++a) {
      expect_same(f.gyro[a], m.gyro[a], "gyro", k);
      expect_same(f.accel[a], m.accel[a], "accel", k);
      expect_same(f.variance[a], m.gyro_var[a], "gyro variance", k);
      expect_same(f.variance[3 + a], m.accel_var[a], "accel variance", k);
      EXPECT_GT(m.gyro_var[a], 0);
    }
  }
  EXPECT_LE(before, 5u) << "DDS samples from before the socket watched";
  return seqs;
}

void expect_consecutive(const std::vector<std::uint64_t>& seqs, std::size_t at_least) {
  ASSERT_GE(seqs.size(), at_least);
  std::size_t gaps = 0, backwards = 0;
  for (std::size_t k = 1; k < seqs.size(); ++k) {
    gaps += seqs[k] != seqs[k - 1] + 1;
    backwards += seqs[k] <= seqs[k - 1];
  }
  EXPECT_EQ(gaps, 0u) << "every published sample, in order";
  EXPECT_EQ(backwards, 0u);
}

}  // namespace

TEST(DdsTopics, ACycloneSubscriberGetsEverySampleInOrderWithTheSocketsValuesAndVariances) {
  TempDir d;
  auto daemon = start_daemon(d, 200, true);
  SocketRecorder socket(daemon->socket_path());
  ListenerProcess l(CYCLONE_LISTENER_BIN, {"--domain", std::to_string(test_domain()), "--topic", "rt/imufuse/imu",
                                           "--reliable", "--count", "400", "--timeout", "25"});
  const auto got = listen(l, 400, 27s);
  std::this_thread::sleep_for(100ms);  // the socket's copy of the last one
  socket.stop();
  EXPECT_EQ(l.wait(5s), 0);
  EXPECT_EQ(socket.dropped(), 0u);
  expect_consecutive(check_against_socket(got, socket.samples()), 395);
}

TEST(DdsTopics, AFastDdsSubscriberReadsTheFusedImuWithTheSensorDataQos) {
#ifndef FASTDDS_LISTENER_BIN
  GTEST_SKIP() << "built without Fast DDS (libfastrtps-dev, fastddsgen)";
#else
  TempDir d;
  auto daemon = start_daemon(d, 200, false);  // the default: best effort, as ROS 2's sensor data
  SocketRecorder socket(daemon->socket_path());
  ListenerProcess l(FASTDDS_LISTENER_BIN,
                    {"--domain", std::to_string(test_domain()), "--count", "400", "--timeout", "25"});
  const auto got = listen(l, 400, 27s);
  std::this_thread::sleep_for(100ms);
  socket.stop();
  EXPECT_EQ(l.wait(5s), 0);
  const auto seqs = check_against_socket(got, socket.samples());
  ASSERT_GE(seqs.size(), 395u);
  // Best effort on the loopback at 200 Hz loses nothing in practice; what
  // must hold whatever the load is order and no duplicates.
  std::size_t lost = 0;
  for (std::size_t k = 1; k < seqs.size(); ++k) {
    ASSERT_GT(seqs[k], seqs[k - 1]) << "in order, each once";
    lost += seqs[k] - seqs[k - 1] - 1;
  }
  EXPECT_LE(lost, 4u);
  RecordProperty("lost", static_cast<int>(lost));
#endif
}

// The samples a `--progress` listener says it has taken, by its latest `got`
// line within `timeout`; -1 when it said nothing.
long taken(ListenerProcess& l, std::chrono::milliseconds timeout) {
  long got = -1;
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    auto line = l.line(300ms);
    if (line && line->rfind("got ", 0) == 0) got = std::stol(line->substr(4));
    if (!line && got >= 0) break;  // it has said all it had
  }
  return got;
}

// Whether a `--progress` listener says it has taken `n` samples within `timeout`.
bool wait_for_taken(ListenerProcess& l, long n, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    auto line = l.line(300ms);
    if (line && line->rfind("got ", 0) == 0 && std::stol(line->substr(4)) >= n) return true;
  }
  return false;
}

// A subscriber that stops reading (SIGSTOP: its socket buffer fills, it
// acknowledges nothing) on a reliable topic at 1 kHz: acquisition and the
// socket go on without a gap, a second subscriber keeps getting samples all
// the while, and the stalled one gets them again once it runs.
TEST(DdsTopics, AStalledReliableSubscriberCannotSlowAcquisition) {
  TempDir d;
  auto daemon = start_daemon(d, 1000, true);
  const std::vector<std::string> common{"--domain", std::to_string(test_domain()), "--quiet", "--progress",
                                        "--timeout", "40"};
  std::vector<std::string> stalled_args = common, other_args = common;
  stalled_args.push_back("--reliable");
  ListenerProcess stalled(CYCLONE_LISTENER_BIN, stalled_args), other(CYCLONE_LISTENER_BIN, other_args);
  ASSERT_TRUE(wait_for_taken(stalled, 50, 15s)) << "the reliable subscriber never got going";
  ASSERT_TRUE(wait_for_taken(other, 50, 15s)) << "the best-effort subscriber never got going";
  TestClient status(daemon->socket_path());
  status.send(R"({"cmd":"status"})" "\n");
  const json before = json::parse(status.line_of("STATUS").value_or("{}"));
  SocketRecorder socket(daemon->socket_path());
  stalled.signal(SIGSTOP);
  const long other_before = taken(other, 500ms);
  std::this_thread::sleep_for(3s);
  const long other_after = taken(other, 500ms);
  const auto during = socket.samples();
  const long stalled_before = taken(stalled, 500ms);  // what it had said before the stop
  stalled.signal(SIGCONT);
  status.send(R"({"cmd":"status"})" "\n");
  const json after = json::parse(status.line_of("STATUS").value_or("{}"));
  socket.stop();

  ASSERT_GE(during.size(), 2u);
  std::uint64_t gaps = 0;
  std::uint64_t prev = during.begin()->second.fused.seq;
  for (auto it = std::next(during.begin()); it != during.end(); ++it) {
    gaps += it->second.fused.seq != prev + 1;
    prev = it->second.fused.seq;
  }
  // A writer that waited for the stalled reader would hold the I/O thread,
  // fill the cycle's queue and lose samples by the hundred: the socket would
  // show gaps. The rate and overruns are the host's as much as ours.
  const double seconds = static_cast<double>(during.rbegin()->first - during.begin()->first) * 1e-9;
  EXPECT_GE(seconds, 2.5);
  EXPECT_NEAR(static_cast<double>(during.size() - 1) / seconds, 1000, 50) << "acquisition kept its rate";
  EXPECT_EQ(gaps, 0u);
  EXPECT_EQ(socket.dropped(), 0u);
  EXPECT_GE(other_after - other_before, 2500) << "the other subscriber kept getting samples during the stall";
  ASSERT_TRUE(before.contains("dds") && after.contains("dds")) << after.dump();
  EXPECT_GE(after["dds"]["imu_subscribers"].get<int>(), 2);
  EXPECT_GE(after["dds"]["written"].get<std::uint64_t>() - before["dds"]["written"].get<std::uint64_t>(), 2900u);
  EXPECT_EQ(after["dds"]["write_errors"], before["dds"]["write_errors"]) << "no write refused";
  // Deadlines missed meanwhile: the host's load as much as ours, so recorded, not judged.
  RecordProperty("overruns_during_stall",
                 static_cast<int>(after["overruns"].get<double>() - before["overruns"].get<double>()));
  // It takes samples again once it runs: more than it had said before.
  EXPECT_TRUE(wait_for_taken(stalled, stalled_before + 500, 10s))
      << "the stalled subscriber had " << stalled_before << " and got no further";
}

// Each physical sensor on a topic of its own: its calibrated sample, as the
// socket's raw[i], with its own noise variance on the diagonal.
TEST(DdsTopics, EachSensorHasATopicWithItsCalibratedSample) {
  TempDir d;
  auto daemon = start_daemon(d, 200, true, R"(["sensors"])");
  SocketRecorder socket(daemon->socket_path(), true);
  ListenerProcess l(CYCLONE_LISTENER_BIN, {"--domain", std::to_string(test_domain()), "--topic",
                                           "rt/imufuse/sensor2/imu", "--reliable", "--count", "100", "--timeout", "20"});
  const auto got = listen(l, 100, 22s);
  std::this_thread::sleep_for(100ms);
  socket.stop();
  ASSERT_EQ(got.size(), 100u);
  const auto samples = socket.samples();
  const auto found = stamp_offset(got, samples, [](const imufuse::codec::DecodedSample& s) {
    return s.raw ? &s.raw->sensor[2].gyro : nullptr;
  });
  ASSERT_TRUE(found);
  const std::int64_t offset = *found;
  std::size_t matched = 0;
  const imufuse::config::DaemonConfig defaults = imufuse::config::simulated_default();
  const imufuse::config::SensorConfig& cfg = defaults.sensors[2];
  for (const ListenedImu& m : got) {
    const auto s = samples.find(m.stamp_ns - offset);
    if (s == samples.end() || !s->second.raw) continue;
    const imufuse::fusion::SensorSample& raw = s->second.raw->sensor[2];
    ++matched;
    for (int a = 0; a < 3; ++a) {
      EXPECT_EQ(m.gyro[a], raw.gyro[a]);
      EXPECT_EQ(m.accel[a], raw.accel[a]);
      // Its noise density squared times the rate: what the fusion weighs it by.
      EXPECT_DOUBLE_EQ(m.gyro_var[a], cfg.gyro_noise_density[a] * cfg.gyro_noise_density[a] * 200);
      EXPECT_DOUBLE_EQ(m.accel_var[a], cfg.accel_noise_density[a] * cfg.accel_noise_density[a] * 200);
    }
  }
  // All but what the writer kept from before the socket watched.
  EXPECT_GE(matched, 95u) << "DDS t_ns " << got.front().stamp_ns - offset << " to " << got.back().stamp_ns - offset
                          << ", the socket's " << samples.begin()->first << " to " << samples.rbegin()->first
                          << " (" << samples.size() << ")";
}

// The magnetometer of a sensor that has one, read over the sim-wire bus
// (the AK8975 behind the MPU-9150's bypass), on its own topic in tesla, the
// field the socket's raw[i].mag has for the same sample.
TEST(DdsTopics, ASensorsMagnetometerHasATopicWithTheSocketsField) {
  TempDir d;
  imufuse::test::write_file(d.path("imufused.conf"),
                            "[socket]\nqueue_depth = 16384\n[acquisition]\nbackend = \"sim-wire\"\n"
                            "[[sensor]]\nbus = 0\nmodel = \"mpu9150\"\nmagnetometer = true\n"
                            "gyroscope_noise_density = 1e-4\naccelerometer_noise_density = 1e-3\n"
                            "[[sensor]]\nbus = 1\nmodel = \"mpu9150\"\n"
                            "gyroscope_noise_density = 1e-4\naccelerometer_noise_density = 1e-3\n"
                            "[dds]\nenabled = true\nreliability = \"reliable\"\nframe_id = \"array_imu\"\n"
                            "domain_id = " + std::to_string(test_domain()) + "\n");
  DaemonProcess daemon(IMUFUSED_BIN, {"--config", d.path("imufused.conf")}, d.dir().string(),
                       {{"CYCLONEDDS_URI", "file://" IMUFUSE_DDS_LOOPBACK_XML}});
  SocketRecorder socket(daemon.socket_path(), true);
  ListenerProcess l(CYCLONE_LISTENER_BIN, {"--domain", std::to_string(test_domain()), "--type", "mag", "--topic",
                                           "rt/imufuse/sensor0/mag", "--reliable", "--count", "20", "--timeout", "20"});
  std::vector<std::string> lines;
  while (lines.size() < 20) {
    auto line = l.line(22s);
    if (!line) break;
    if (line->rfind("mag ", 0) == 0) lines.push_back(*line);
  }
  std::this_thread::sleep_for(100ms);
  socket.stop();
  ASSERT_EQ(lines.size(), 20u);
  const auto samples = socket.samples();
  ASSERT_FALSE(samples.empty());
  std::size_t matched = 0, before = 0;
  for (const std::string& line : lines) {
    std::istringstream in(line);
    std::string tag, frame;
    std::int64_t sec = 0, nsec = 0;
    double f[3], cov0 = -1;
    in >> tag >> sec >> nsec >> frame >> f[0] >> f[1] >> f[2] >> cov0;
    ASSERT_TRUE(in) << line;
    EXPECT_EQ(frame, "array_imu");
    EXPECT_EQ(cov0, 0) << "all zeros: unknown covariance";
    // Stamps map to t_ns by the same constant as the IMU's; find the sample
    // by the field instead of guessing that constant twice.
    const std::int64_t guess = sec * 1'000'000'000 + nsec - realtime_minus_monotonic();
    if (guess < samples.begin()->first - 3'000'000) {  // the writer's history, from before the socket watched
      ++before;
      continue;
    }
    for (auto it = samples.lower_bound(guess - 3'000'000); it != samples.end() && it->first <= guess + 3'000'000; ++it) {
      if (!it->second.raw || !it->second.raw->sensor[0].mag_valid) continue;
      const auto& m = it->second.raw->sensor[0].mag;
      if (m[0] == f[0] && m[1] == f[1] && m[2] == f[2]) {
        ++matched;
        break;
      }
    }
    EXPECT_GT(std::abs(f[2]), 1e-6) << "a field of tens of microtesla";
  }
  EXPECT_LE(before, 5u);
  EXPECT_EQ(matched + before, 20u) << "every field is the socket's raw[0].mag of a sample within 3 ms of its stamp";
}

// /diagnostics over the wire, once a second: the fused IMU's status and one a
// sensor, with levels from their health and the rates and drops as values.
TEST(DdsTopics, DiagnosticsComeOnceASecondWithEverySensor) {
  TempDir d;
  auto daemon = start_daemon(d, 200, false);
  ListenerProcess l(CYCLONE_LISTENER_BIN, {"--domain", std::to_string(test_domain()), "--type", "diagnostics",
                                           "--topic", "rt/diagnostics", "--reliable", "--count", "3", "--timeout",
                                           "20"});
  std::vector<std::vector<std::string>> arrays(1);
  std::vector<std::int64_t> stamps;
  while (stamps.size() < 3) {
    auto line = l.line(22s);
    if (!line) break;
    if (line->rfind("diag\t", 0) == 0) {
      arrays.back().push_back(*line);
    } else if (line->rfind("diag-end ", 0) == 0) {
      std::istringstream in(line->substr(9));
      std::int64_t sec = 0, nsec = 0;
      in >> sec >> nsec;
      stamps.push_back(sec * 1'000'000'000 + nsec);
      arrays.emplace_back();
    }
  }
  ASSERT_EQ(stamps.size(), 3u);
  for (std::size_t k = 1; k < stamps.size(); ++k)
    EXPECT_NEAR(static_cast<double>(stamps[k] - stamps[k - 1]) * 1e-9, 1.0, 0.2) << "1 Hz";
  const std::vector<std::string>& last = arrays[2];
  ASSERT_EQ(last.size(), 5u) << "the fused IMU and 4 sensors";
  EXPECT_EQ(last[0].rfind("diag\t0\timufuse: fused IMU\tall 4 sensors in use\t", 0), 0u) << last[0];
  EXPECT_NE(last[0].find("\trate_hz="), std::string::npos);
  EXPECT_NE(last[0].find("\tdropped=0"), std::string::npos);
  EXPECT_NE(last[0].find("\tdds_write_errors=0"), std::string::npos);
  for (int i = 0; i < 4; ++i) {
    const std::string want = "diag\t0\timufuse: sensor " + std::to_string(i) + "\tok\t";
    EXPECT_EQ(last[1 + i].rfind(want, 0), 0u) << last[1 + i];
    EXPECT_NE(last[1 + i].find("\thealth=ok"), std::string::npos);
  }
}
