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
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "daemon_process.hpp"
#include "listener_process.hpp"
#include "protocol_codec.hpp"
#include "temp_dir.hpp"

using imufuse::test::DaemonProcess;
using imufuse::test::ListenedImu;
using imufuse::test::ListenerProcess;
using imufuse::test::TempDir;
using imufuse::test::TestClient;
using json = nlohmann::json;
using namespace std::chrono_literals;

namespace {

// A domain of this test process's own: tests run side by side, and each
// domain has ports of its own.
int test_domain() { return 120 + static_cast<int>(::getpid() % 100); }

std::string config(int domain, double rate, bool reliable, const std::string& streams) {
  return "[acquisition]\nbackend = \"sim\"\nrate = " + std::to_string(rate) +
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
    thread_ = std::thread([this] { run(); });
  }
  ~SocketRecorder() { stop(); }
  void stop() {
    done_ = true;
    if (thread_.joinable()) thread_.join();
  }
  std::map<std::int64_t, imufuse::codec::DecodedSample> samples() {
    std::lock_guard<std::mutex> l(m_);
    return samples_;
  }
  std::uint64_t dropped() const { return dropped_; }

 private:
  void run() {
    while (!done_) {
      auto line = client_.line(200ms);
      if (!line) continue;
      imufuse::codec::DecodedSample s;
      std::string err;
      if (imufuse::codec::parse_sample_json(*line, s, err)) {
        std::lock_guard<std::mutex> l(m_);
        samples_[s.fused.t_ns] = s;
      } else if (imufuse::codec::message_class(*line) == "DROPPED") {
        ++dropped_;
      }
    }
  }
  TestClient client_;
  std::thread thread_;
  std::atomic<bool> done_{false};
  std::atomic<std::uint64_t> dropped_{0};
  std::mutex m_;
  std::map<std::int64_t, imufuse::codec::DecodedSample> samples_;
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

std::int64_t realtime_minus_monotonic() {
  timespec m{}, r{};
  clock_gettime(CLOCK_MONOTONIC, &m);
  clock_gettime(CLOCK_REALTIME, &r);
  return (r.tv_sec - m.tv_sec) * 1'000'000'000LL + (r.tv_nsec - m.tv_nsec);
}

void expect_same(double want, double got, const char* what, std::size_t k) {
  if (std::isnan(want))
    EXPECT_TRUE(std::isnan(got)) << what << " of sample " << k;
  else
    EXPECT_EQ(want, got) << what << " of sample " << k;  // to the bit: both print round-trip forms
}

// The first sample tells the offset of the stamps to t_ns: the socket sample
// nearest its stamp on this process's reading of the two clocks (samples are
// 5 ms apart, the reading is good to microseconds).
template <class Samples>
std::optional<std::int64_t> stamp_offset(const ListenedImu& first, const Samples& socket) {
  const std::int64_t guess = first.stamp_ns - realtime_minus_monotonic();
  auto it = socket.lower_bound(guess - 2'000'000);
  if (it == socket.end() || std::llabs(it->first - guess) > 2'000'000) {
    ADD_FAILURE() << "no socket sample within 2 ms of the first DDS stamp";
    return std::nullopt;
  }
  return first.stamp_ns - it->first;
}

// What both implementations must show: the DDS samples are the socket's,
// each stamp the sample's t_ns plus one constant (the system clock's offset),
// the values and variances to the bit, in order. Returns the socket seqs hit.
std::vector<std::uint64_t> check_against_socket(const std::vector<ListenedImu>& dds,
                                                const std::map<std::int64_t, imufuse::codec::DecodedSample>& socket) {
  std::vector<std::uint64_t> seqs;
  if (dds.empty() || socket.empty()) {
    ADD_FAILURE() << dds.size() << " DDS samples, " << socket.size() << " socket samples";
    return seqs;
  }
  const auto found = stamp_offset(dds.front(), socket);
  if (!found) return seqs;
  const std::int64_t offset = *found;
  EXPECT_NEAR(static_cast<double>(offset), static_cast<double>(realtime_minus_monotonic()), 1e6);
  for (std::size_t k = 0; k < dds.size(); ++k) {
    const ListenedImu& m = dds[k];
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
  return seqs;
}

void expect_consecutive(const std::vector<std::uint64_t>& seqs, std::size_t want) {
  ASSERT_EQ(seqs.size(), want);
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
  expect_consecutive(check_against_socket(got, socket.samples()), 400);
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
  ASSERT_EQ(seqs.size(), 400u);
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

// A subscriber that stops reading (SIGSTOP: its socket buffer fills, it
// acknowledges nothing) on a reliable topic at 1 kHz: acquisition and the
// socket go on at full rate, without a gap, and the subscriber gets samples
// again once it runs.
TEST(DdsTopics, AStalledReliableSubscriberCannotSlowAcquisition) {
  TempDir d;
  auto daemon = start_daemon(d, 1000, true);
  ListenerProcess l(CYCLONE_LISTENER_BIN, {"--domain", std::to_string(test_domain()), "--reliable", "--timeout", "30"});
  ASSERT_EQ(listen(l, 50, 15s).size(), 50u);
  TestClient status(daemon->socket_path());
  status.send(R"({"cmd":"status"})" "\n");
  const json before = json::parse(status.line_of("STATUS").value_or("{}"));
  SocketRecorder socket(daemon->socket_path());
  l.signal(SIGSTOP);
  std::this_thread::sleep_for(3s);
  const auto during = socket.samples();
  l.signal(SIGCONT);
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
  const double seconds = static_cast<double>(during.rbegin()->first - during.begin()->first) * 1e-9;
  EXPECT_GE(seconds, 2.5);
  // A writer that waited for the stalled reader would hold the I/O thread,
  // fill the cycle's queue and lose samples by the hundred: the socket would
  // show gaps. The rate and overruns are the host's as much as ours.
  EXPECT_NEAR(static_cast<double>(during.size() - 1) / seconds, 1000, 50) << "acquisition kept its rate";
  EXPECT_EQ(gaps, 0u);
  EXPECT_EQ(socket.dropped(), 0u);
  ASSERT_TRUE(after.contains("dds")) << after.dump();
  EXPECT_GE(after["dds"]["imu_subscribers"].get<int>(), 1);
  EXPECT_GE(after["dds"]["written"].get<std::uint64_t>() - before["dds"]["written"].get<std::uint64_t>(), 2900u);
  EXPECT_LE(after["overruns"].get<double>() - before["overruns"].get<double>(), 30)
      << "cycles missed their deadline while the subscriber stalled";
  // It reads again once it runs.
  EXPECT_GE(listen(l, 20, 10s).size(), 20u);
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
  const auto found = stamp_offset(got.front(), samples);
  ASSERT_TRUE(found);
  const std::int64_t offset = *found;
  std::size_t matched = 0;
  for (const ListenedImu& m : got) {
    const auto s = samples.find(m.stamp_ns - offset);
    if (s == samples.end() || !s->second.raw) continue;
    const imufuse::fusion::SensorSample& raw = s->second.raw->sensor[2];
    ++matched;
    for (int a = 0; a < 3; ++a) {
      EXPECT_EQ(m.gyro[a], raw.gyro[a]);
      EXPECT_EQ(m.accel[a], raw.accel[a]);
      EXPECT_GT(m.gyro_var[a], 0);
      EXPECT_GT(m.accel_var[a], m.gyro_var[a]);  // m/s^2 noise is larger than rad/s noise on the paper's parts
    }
  }
  EXPECT_EQ(matched, 100u);
}

TEST(DdsTopics, DiagnosticsComeOnceASecondWithEverySensor) {
  TempDir d;
  auto daemon = start_daemon(d, 200, false);
  TestClient c(daemon->socket_path());
  std::this_thread::sleep_for(2500ms);
  c.send(R"({"cmd":"status"})" "\n");
  const json s = json::parse(c.line_of("STATUS").value_or("{}"));
  ASSERT_TRUE(s.contains("dds")) << s.dump();
  const auto n = s["dds"]["diagnostics"].get<int>();
  EXPECT_GE(n, 2);
  EXPECT_LE(n, 3);
  EXPECT_EQ(s["dds"]["write_errors"], 0);
}
