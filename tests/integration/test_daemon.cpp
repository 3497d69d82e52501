// imufused end to end: the real binary on a private socket and mirror.
#include <gtest/gtest.h>
#include <imufuse/protocol.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <set>
#include <thread>
#include <grp.h>
#include <cstring>

#include "daemon_process.hpp"
#include "notify_listener.hpp"
#include "temp_dir.hpp"

using imufuse::test::DaemonProcess;
using imufuse::test::NotifyListener;
using imufuse::test::TempDir;
using imufuse::test::TestClient;
using json = nlohmann::json;
using namespace std::chrono_literals;
namespace fs = std::filesystem;

namespace {

std::unique_ptr<DaemonProcess> start(const TempDir& d, std::vector<std::string> args = {"--simulate"},
                                     std::map<std::string, std::string> env = {}) {
  return std::make_unique<DaemonProcess>(IMUFUSED_BIN, std::move(args), d.dir().string(), std::move(env));
}

std::string write_config(const TempDir& d, const std::string& text) {
  const std::string path = d.path("imufused.conf");
  imufuse::test::write_file(path, text);
  return path;
}

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::string s((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return s;
}

}  // namespace

TEST(Daemon, StreamsJsonSamplesAtTheRate) {
  TempDir d;
  auto p = start(d);
  TestClient c(p->socket_path());
  auto v = json::parse(*c.line());
  EXPECT_EQ(v["class"], "VERSION");
  EXPECT_EQ(v["proto_major"], 1);
  c.send("{\"cmd\":\"watch\",\"format\":\"json\"}\n");
  ASSERT_TRUE(c.line_of("WATCH"));
  auto first = json::parse(*c.line_of("IMU"));
  const auto t0 = std::chrono::steady_clock::now();
  json last;
  int n = 0;
  while (std::chrono::steady_clock::now() - t0 < 2s) {
    auto l = c.line_of("IMU");
    ASSERT_TRUE(l);
    last = json::parse(*l);
    ++n;
  }
  const double secs = static_cast<double>(last["t_ns"].get<std::int64_t>() - first["t_ns"].get<std::int64_t>()) * 1e-9;
  EXPECT_NEAR(n / secs, 200.0, 10.0);
  EXPECT_EQ(last["seq"].get<std::uint64_t>() - first["seq"].get<std::uint64_t>(), static_cast<std::uint64_t>(n));
  EXPECT_EQ(last["used"], 15);
  EXPECT_EQ(last["gyro"].size(), 3u);
  EXPECT_NEAR(last["accel"][2].get<double>(), 9.80665, 0.1);  // gravity on +z, filtered
  EXPECT_TRUE(last["temp"].is_number());
  // CLOCK_MONOTONIC stamps: close to our own clock.
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  const std::int64_t now = ts.tv_sec * 1000000000LL + ts.tv_nsec;
  EXPECT_LT(std::abs(now - last["t_ns"].get<std::int64_t>()), 200000000LL);
}

TEST(Daemon, BinaryFramesDecodeThroughThePublicHeader) {
  TempDir d;
  auto p = start(d);
  TestClient c(p->socket_path());
  ASSERT_TRUE(c.line_of("VERSION"));
  c.send("{\"cmd\":\"watch\",\"format\":\"binary\"}\n");
  ASSERT_TRUE(c.line_of("WATCH"));  // the ack comes before the switch
  std::uint64_t prev = 0;
  for (int k = 0; k < 50; ++k) {
    std::string f = c.bytes(sizeof(imufuse_imu_frame));
    ASSERT_EQ(f.size(), sizeof(imufuse_imu_frame));
    ASSERT_EQ(imufuse_frame_check(f.data(), f.size()), 0) << k;
    imufuse_imu_frame frame;
    std::memcpy(&frame, f.data(), sizeof frame);
    EXPECT_EQ(frame.header.type, IMUFUSE_FRAME_IMU);
    if (k) {
      EXPECT_EQ(frame.seq, prev + 1);
    }
    prev = frame.seq;
    EXPECT_NEAR(frame.accel[2], 9.80665, 0.1);
    EXPECT_EQ(frame.used, 15u);
    // A flipped byte fails the CRC.
    f[20] ^= 0x40;
    EXPECT_EQ(imufuse_frame_check(f.data(), f.size()), IMUFUSE_ERR_CRC);
  }
}

TEST(Daemon, RawAddsEachSensorAndDecimateThins) {
  TempDir d;
  auto p = start(d);
  TestClient c(p->socket_path());
  c.send("{\"cmd\":\"watch\",\"format\":\"json\",\"raw\":true,\"decimate\":20}\n");
  ASSERT_TRUE(c.line_of("WATCH"));
  auto a = json::parse(*c.line_of("IMU"));
  auto b = json::parse(*c.line_of("IMU"));
  EXPECT_EQ(b["seq"].get<int>() - a["seq"].get<int>(), 20);
  ASSERT_EQ(b["raw"].size(), 4u);
  double mean = 0;
  for (const auto& s : b["raw"]) mean += s["accel"][2].get<double>() / 4;
  EXPECT_NEAR(mean, 9.80665, 0.2);  // each sensor's own calibrated sample
  EXPECT_EQ(b["raw"][3]["sensor"], 3);
}

TEST(Daemon, StalledClientIsToldWhatItMissedAndFastClientLosesNothing) {
  TempDir d;
  const std::string conf = write_config(d, "[acquisition]\nbackend = \"sim\"\nrate = 500\n");
  auto p = start(d, {"--config", conf});
  TestClient fast(p->socket_path()), slow(p->socket_path());
  int small = 4096;
  setsockopt(slow.fd(), SOL_SOCKET, SO_RCVBUF, &small, sizeof small);
  fast.send("{\"cmd\":\"watch\"}\n");
  slow.send("{\"cmd\":\"watch\"}\n");
  ASSERT_TRUE(fast.line_of("WATCH"));
  // The fast client reads for 3 s while the slow one reads nothing.
  std::int64_t prev = -1, gaps = 0, fast_n = 0;
  const auto t0 = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() - t0 < 3s) {
    auto l = fast.line_of("IMU");
    ASSERT_TRUE(l) << p->log();
    // No JSON parse here: this client must keep up even on a loaded machine.
    const auto at = l->find("\"seq\":");
    ASSERT_NE(at, std::string::npos);
    const auto seq = std::stoll(l->substr(at + 6));
    if (prev >= 0 && seq != prev + 1) ++gaps;
    prev = seq;
    ++fast_n;
  }
  EXPECT_EQ(gaps, 0);
  EXPECT_GT(fast_n, 1000);
  // Now the slow one drains: every missing seq must be accounted for by DROPPED.
  std::int64_t last = -1, missing = 0, reported = 0;
  const auto t1 = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() - t1 < 2s) {
    auto l = slow.line(500ms);
    if (!l) break;
    auto m = json::parse(*l);
    if (m["class"] == "DROPPED") reported += m["count"].get<std::int64_t>();
    if (m["class"] != "IMU") continue;
    const auto seq = m["seq"].get<std::int64_t>();
    if (last >= 0) missing += seq - last - 1;
    last = seq;
  }
  EXPECT_GT(reported, 100);
  EXPECT_EQ(missing, reported);
  TestClient st(p->socket_path());
  st.send("{\"cmd\":\"status\"}\n");
  auto s = json::parse(*st.line_of("STATUS"));
  EXPECT_GE(s["dropped"].get<std::int64_t>(), reported);
}

TEST(Daemon, StatusReportsTheDaemonsShareOfTheLatency) {
  TempDir d;
  auto p = start(d);
  TestClient c(p->socket_path());
  c.send("{\"cmd\":\"watch\",\"format\":\"json\"}\n");
  for (int i = 0; i < 200; ++i) ASSERT_TRUE(c.line_of("IMU")) << p->log();
  TestClient st(p->socket_path());
  st.send("{\"cmd\":\"status\"}\n");
  const json status = json::parse(*st.line_of("STATUS"));
  const json lat = status["latency_ns"];
  const auto p50 = lat["p50"].get<std::int64_t>(), p99 = lat["p99"].get<std::int64_t>(),
             max = lat["max"].get<std::int64_t>();
  EXPECT_GT(p50, 0);
  EXPECT_LE(p50, p99);
  EXPECT_LE(p99, max + 64000);  // percentiles are bin upper edges (1 us, 64 us past 1 ms)
  // The median of a sample's trip through the daemon is far below a period
  // (5 ms at 200 Hz) even on a loaded machine: 100 ms means it is not
  // measuring from the sample's own t_ns.
  EXPECT_LT(p50, 100000000);
  // The daemon is younger than 8 s, the least the recent window holds, so
  // that holds every sample sent so far: at least the 200 this client read,
  // and the same percentiles (both are kept by the I/O thread, which also
  // answers this status).
  ASSERT_LT(status["uptime_s"].get<double>(), 8.0) << "the test itself took too long to get here";
  const json recent = status["recent"]["latency_ns"];
  EXPECT_GE(recent["count"].get<std::int64_t>(), 200);
  EXPECT_EQ(recent["max"], lat["max"]);
  EXPECT_EQ(recent["p50"], lat["p50"]);
}

TEST(Daemon, MalformedUnknownAndOversizedInput) {
  TempDir d;
  auto p = start(d);
  TestClient c(p->socket_path());
  ASSERT_TRUE(c.line_of("VERSION"));
  c.send("{not json\n");
  EXPECT_TRUE(c.line_of("ERROR"));
  c.send("{\"cmd\":\"dance\"}\n");
  auto e = c.line_of("ERROR");
  ASSERT_TRUE(e);
  EXPECT_NE(e->find("dance"), std::string::npos);
  c.send("{\"cmd\":\"status\"}\n");  // the connection stayed
  EXPECT_TRUE(c.line_of("STATUS"));
  c.send(std::string(5000, 'x') + "\n");
  EXPECT_TRUE(c.line_of("ERROR"));
  EXPECT_TRUE(c.closed_by_peer(2s));
}

TEST(Daemon, WithoutSchedFifoNeitherThreadIsPinnedOrRaised) {
  // As uid 65534 (no RLIMIT_RTPRIO) the cycle is refused SCHED_FIFO; the I/O
  // thread must then not ask for it (with a limit between the two priorities
  // it would get it and preempt the cycle; root here cannot raise the limit to
  // show that), and the one-CPU default, meant for a real-time pair, must not
  // apply either.
  TempDir d;
  fs::permissions(d.dir(), fs::perms::all);
  DaemonProcess p("/usr/bin/setpriv", {"--reuid=65534", "--regid=65534", "--clear-groups", IMUFUSED_BIN, "--simulate"},
                  d.dir().string());
  TestClient c(p.socket_path());
  ASSERT_TRUE(c.line_of("VERSION")) << p.log();
  const std::string log = p.log();
  EXPECT_NE(log.find("SCHED_FIFO not permitted"), std::string::npos) << log;
  EXPECT_NE(log.find("acquisition thread CPU -1, SCHED_FIFO 0; I/O thread CPU -1, SCHED_FIFO 0"), std::string::npos)
      << log;
  EXPECT_EQ(log.find("io_priority"), std::string::npos) << "no warning for a default the user did not set\n" << log;
}

TEST(Daemon, SetNeedsRootOrTheAdminGroup) {
  TempDir d;
  const std::string conf = write_config(d, "[socket]\nmode = 0o666\n");
  auto p = start(d, {"--simulate", "--config", conf});
  fs::permissions(d.dir(), fs::perms::all);  // let the unprivileged child reach the socket
  // Root may.
  {
    TestClient c(p->socket_path());
    c.send("{\"cmd\":\"set\",\"gyro_bandwidth\":4}\n");
    auto ack = c.line_of("SET");
    ASSERT_TRUE(ack);
    EXPECT_EQ(json::parse(*ack)["gyro_bandwidth"], 4.0);
  }
  // nobody may not.
  int pipefd[2];
  ASSERT_EQ(pipe(pipefd), 0);
  pid_t child = fork();
  if (child == 0) {
    close(pipefd[0]);
    if (setgroups(0, nullptr) != 0 || setgid(65534) != 0 || setuid(65534) != 0) _exit(2);
    try {
      TestClient c(p->socket_path());
      c.send("{\"cmd\":\"set\",\"gyro_bandwidth\":7}\n");
      auto l = c.line_of("ERROR");
      const std::string out = l ? *l : "none";
      [[maybe_unused]] auto n = write(pipefd[1], out.data(), out.size());
    } catch (...) {
      _exit(3);
    }
    _exit(0);
  }
  close(pipefd[1]);
  int status = 0;
  waitpid(child, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  ASSERT_EQ(WEXITSTATUS(status), 0);
  char buf[512] = {};
  [[maybe_unused]] auto n = read(pipefd[0], buf, sizeof buf - 1);
  close(pipefd[0]);
  EXPECT_NE(std::string(buf).find("permission denied"), std::string::npos) << buf;
  TestClient c(p->socket_path());
  c.send("{\"cmd\":\"status\"}\n");
  EXPECT_EQ(json::parse(*c.line_of("STATUS"))["gyro_bandwidth"], 4.0);  // unchanged by the refused set
}

TEST(Daemon, SocketActivation) {
  TempDir d;
  const std::string sock = d.path("activated.sock");
  DaemonProcess p("/usr/bin/systemd-socket-activate",
                  {"-l", sock, IMUFUSED_BIN, "--simulate", "--mirror", d.path("iio")}, d.dir().string(), {}, false,
                  false);
  // Generous waits: once, under the packaging tests' parallel build, 2 s for
  // the socket and 5 s for the daemon were not enough.
  for (int i = 0; i < 1500 && !fs::exists(sock); ++i) std::this_thread::sleep_for(10ms);
  ASSERT_TRUE(fs::exists(sock)) << p.log();
  TestClient c(sock);  // the first connection starts the daemon
  auto v = c.line_of("VERSION", 15000ms);
  ASSERT_TRUE(v) << p.log();
  c.send("{\"cmd\":\"watch\"}\n");
  EXPECT_TRUE(c.line_of("IMU"));
  p.signal(SIGTERM);
  EXPECT_EQ(p.wait(5s), 0);
}

namespace {

int count_with(const std::vector<std::string>& msgs, const std::string& what) {
  int n = 0;
  for (const auto& m : msgs) n += m.find(what) != std::string::npos;
  return n;
}

}  // namespace

TEST(Daemon, NotifiesReadyStatusWatchdogAndStopping) {
  TempDir d;
  NotifyListener n(d.path("notify"));
  auto p = start(d, {"--simulate"}, {{"NOTIFY_SOCKET", d.path("notify")}, {"WATCHDOG_USEC", "200000"}});
  auto msgs = n.collect(1500ms);
  EXPECT_EQ(count_with(msgs, "READY=1"), 1);
  EXPECT_GE(count_with(msgs, "STATUS=200"), 1);
  EXPECT_GE(count_with(msgs, "WATCHDOG=1"), 8);  // every 100 ms
  p->signal(SIGTERM);
  EXPECT_EQ(p->wait(5s), 0);
  EXPECT_EQ(count_with(n.collect(200ms), "STOPPING=1"), 1);
}

TEST(Daemon, WatchdogStopsWhenAcquisitionStalls) {
  TempDir d;
  NotifyListener n(d.path("notify"));
  const std::string conf = write_config(d, "[acquisition.sim]\nstall_after = 1.0\n");
  auto p = start(d, {"--simulate", "--config", conf}, {{"NOTIFY_SOCKET", d.path("notify")}, {"WATCHDOG_USEC", "200000"}});
  auto before = n.collect(800ms);
  EXPECT_GE(count_with(before, "WATCHDOG=1"), 4);
  n.collect(700ms);  // the bus hangs at 1 s
  auto after = n.collect(1000ms);
  EXPECT_EQ(count_with(after, "WATCHDOG=1"), 0);
  p->signal(SIGTERM);  // a wedged read must not stop a clean exit
  EXPECT_EQ(p->wait(5s), 0);
}

TEST(Daemon, SighupReloadsWithoutDroppingClients) {
  TempDir d;
  const std::string conf = write_config(d, "[acquisition]\nbackend = \"sim\"\n[fusion]\ngyro_bandwidth = 10\n");
  NotifyListener n(d.path("notify"));
  auto p = start(d, {"--config", conf}, {{"NOTIFY_SOCKET", d.path("notify")}});
  TestClient c(p->socket_path());
  c.send("{\"cmd\":\"watch\"}\n");
  ASSERT_TRUE(c.line_of("IMU"));
  write_config(d, "[acquisition]\nbackend = \"sim\"\n[fusion]\ngyro_bandwidth = 3.5\n[socket]\ndecimate = 2\n");
  p->signal(SIGHUP);
  auto msgs = n.collect(500ms);
  EXPECT_EQ(count_with(msgs, "RELOADING=1"), 1);
  EXPECT_GE(count_with(msgs, "READY=1"), 1);
  ASSERT_TRUE(c.line_of("IMU"));  // still streaming on the same connection
  std::int64_t a = json::parse(*c.line_of("IMU"))["seq"], b = json::parse(*c.line_of("IMU"))["seq"];
  EXPECT_EQ(b - a, 2);
  TestClient s(p->socket_path());
  s.send("{\"cmd\":\"status\"}\n");
  EXPECT_EQ(json::parse(*s.line_of("STATUS"))["gyro_bandwidth"], 3.5);
}

TEST(Daemon, SigtermExitsZeroAndLeavesNothingBehind) {
  TempDir d;
  auto p = start(d);
  TestClient c(p->socket_path());
  c.send("{\"cmd\":\"watch\"}\n");
  ASSERT_TRUE(c.line_of("IMU"));
  ASSERT_TRUE(fs::exists(p->mirror_path()));
  p->signal(SIGTERM);
  EXPECT_EQ(p->wait(5s), 0);
  EXPECT_FALSE(fs::exists(p->socket_path()));
  EXPECT_FALSE(fs::exists(p->mirror_path()));
  EXPECT_TRUE(c.closed_by_peer(1s));
}

TEST(Daemon, MirrorFollowsTheIioAbi) {
  TempDir d;
  auto p = start(d);
  std::this_thread::sleep_for(500ms);
  const std::string dev0 = p->mirror_path() + "/iio:device0", dev1 = p->mirror_path() + "/iio:device1";
  EXPECT_EQ(slurp(dev0 + "/name"), "imufuse\n");
  EXPECT_EQ(slurp(dev1 + "/name"), "mpu9150\n");
  EXPECT_TRUE(fs::exists(p->mirror_path() + "/iio:device4/name"));
  EXPECT_EQ(slurp(dev1 + "/in_anglvel_mount_matrix"), "1, 0, 0; 0, 1, 0; 0, 0, 1\n");
  EXPECT_EQ(slurp(dev0 + "/current_timestamp_clock"), "monotonic\n");
  EXPECT_EQ(slurp(dev0 + "/sampling_frequency"), "200\n");
  // +-2000 deg/s: 16.4 LSB per deg/s, exactly.
  EXPECT_NEAR(std::stod(slurp(dev1 + "/in_anglvel_scale")), 3.14159265358979 / 180 / 16.4, 1e-9);
  EXPECT_NEAR(std::stod(slurp(dev1 + "/in_accel_scale")), 9.80665 / 8192, 1e-9);
  // (raw + offset) * scale = m degC: the simulated die sits at 25 degC.
  const double mdeg = (std::stod(slurp(dev1 + "/in_temp_raw")) + std::stod(slurp(dev1 + "/in_temp_offset"))) *
                      std::stod(slurp(dev1 + "/in_temp_scale"));
  EXPECT_NEAR(mdeg, 25000, 100);
  // raw x scale of the fused device is a streamed value, within one LSB.
  TestClient c(p->socket_path());
  c.send("{\"cmd\":\"watch\"}\n");
  std::vector<double> streamed;
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<double> mirrored;
  // Not before 100 streamed samples (0.5 s): until the mirror has been
  // rewritten since the watch began it may hold a sample from before it.
  while (mirrored.size() < 5 && std::chrono::steady_clock::now() - t0 < 20s) {
    auto l = c.line_of("IMU");
    ASSERT_TRUE(l);
    streamed.push_back(json::parse(*l)["accel"][2].get<double>());
    if (streamed.size() >= 100 && streamed.size() % 40 == 20)
      mirrored.push_back(std::stod(slurp(dev0 + "/in_accel_z_raw")) * std::stod(slurp(dev0 + "/in_accel_scale")));
  }
  // The mirror may hold a sample the client has not read yet: read on a bit.
  for (int k = 0; k < 100; ++k)
    if (auto l = c.line_of("IMU")) streamed.push_back(json::parse(*l)["accel"][2].get<double>());
  ASSERT_GE(mirrored.size(), 4u);
  const double lsb = std::stod(slurp(dev0 + "/in_accel_scale"));
  int matched = 0;
  for (double m : mirrored) {
    bool found = false;
    for (double s : streamed) found |= std::abs(s - m) <= lsb;
    matched += found;
  }
  EXPECT_EQ(matched, static_cast<int>(mirrored.size()));
}

TEST(Daemon, MirrorFileModesAreTheAbisWhateverTheUmask) {
  TempDir d;
  const mode_t old = ::umask(077);  // the daemon inherits it
  auto p = start(d);
  ::umask(old);
  std::this_thread::sleep_for(500ms);  // a few mirror updates: the modes must survive the rewrites
  const auto mode = [](const std::string& f) {
    struct stat st{};
    EXPECT_EQ(::stat(f.c_str(), &st), 0) << f;
    return st.st_mode & 07777;
  };
  const std::string dev0 = p->mirror_path() + "/iio:device0", dev2 = p->mirror_path() + "/iio:device2";
  EXPECT_EQ(mode(dev0 + "/name"), 0444u);
  EXPECT_EQ(mode(dev0 + "/in_accel_z_raw"), 0444u);
  EXPECT_EQ(mode(dev2 + "/in_temp_raw"), 0444u);
  EXPECT_EQ(mode(dev0 + "/in_anglvel_filter_low_pass_3db_frequency"), 0664u);
  EXPECT_EQ(mode(dev0 + "/in_accel_filter_low_pass_3db_frequency"), 0664u);
}

TEST(Daemon, MirrorBandwidthWritesAreAppliedOrReverted) {
  TempDir d;
  auto p = start(d);
  const std::string f = p->mirror_path() + "/iio:device0/in_anglvel_filter_low_pass_3db_frequency";
  // The mirror is polled at its rate (10 Hz): wait for a condition, never a fixed time.
  auto eventually = [](const std::function<bool()>& ok) {
    for (int i = 0; i < 300; ++i) {
      if (ok()) return true;
      std::this_thread::sleep_for(10ms);
    }
    return ok();
  };
  auto status_bw = [&] {
    TestClient c(p->socket_path());
    c.send("{\"cmd\":\"status\"}\n");
    return json::parse(*c.line_of("STATUS"))["gyro_bandwidth"].get<double>();
  };
  ASSERT_TRUE(eventually([&] { return slurp(f) == "10.000000\n"; }));
  { std::ofstream(f) << "6.5\n"; }
  EXPECT_TRUE(eventually([&] { return status_bw() == 6.5; }));
  EXPECT_TRUE(eventually([&] { return slurp(f) == "6.500000\n"; }));
  { std::ofstream(f) << "fast\n"; }
  EXPECT_TRUE(eventually([&] { return slurp(f) == "6.500000\n"; }));  // reverted
  EXPECT_TRUE(eventually([&] { return p->log().find("rejected 'fast'") != std::string::npos; }));
  { std::ofstream(f) << "150\n"; }  // above Nyquist
  EXPECT_TRUE(eventually([&] { return p->log().find("rejected '150'") != std::string::npos; }));
  EXPECT_TRUE(eventually([&] { return slurp(f) == "6.500000\n"; }));
  EXPECT_EQ(status_bw(), 6.5);
  // Truncated and never written: given one poll to finish, then reverted.
  { std::ofstream{f}; }
  EXPECT_TRUE(eventually([&] { return p->log().find("rejected ''") != std::string::npos; }));
  EXPECT_TRUE(eventually([&] { return slurp(f) == "6.500000\n"; }));
  EXPECT_EQ(status_bw(), 6.5);
}

TEST(Daemon, ConfigErrorsExit78WithFileLineColumn) {
  TempDir d;
  const std::string conf = write_config(d, "[fusion]\ngyro_bandwith = 5\n");
  DaemonProcess bad(IMUFUSED_BIN, {"--check-config", "--config", conf}, d.dir().string(), {}, false, false);
  EXPECT_EQ(bad.wait(5s), 78);
  EXPECT_NE(bad.log().find(conf + ":2:1: fusion.gyro_bandwith: unknown key"), std::string::npos) << bad.log();
  const std::string good = write_config(d, "[fusion]\ngyro_bandwidth = 5\n");
  DaemonProcess ok(IMUFUSED_BIN, {"--check-config", "--config", good}, d.dir().string(), {}, false, false);
  EXPECT_EQ(ok.wait(5s), 0);
}

TEST(Daemon, RefusesClientsBeyondTheLimit) {
  TempDir d;
  const std::string conf = write_config(d, "[socket]\nmax_clients = 2\n");
  auto p = start(d, {"--simulate", "--config", conf});
  TestClient a(p->socket_path()), b(p->socket_path());
  ASSERT_TRUE(a.line_of("VERSION"));
  ASSERT_TRUE(b.line_of("VERSION"));
  TestClient c(p->socket_path());
  auto e = c.line_of("ERROR");
  ASSERT_TRUE(e);
  EXPECT_NE(e->find("too many clients"), std::string::npos);
  EXPECT_TRUE(c.closed_by_peer(2s));
  a.send("{\"cmd\":\"status\"}\n");  // the others are unaffected
  EXPECT_EQ(json::parse(*a.line_of("STATUS"))["clients"], 2);
}
