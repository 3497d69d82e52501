// --standby-on-error (issue 13): a daemon that cannot start stays up without
// sensors, tells systemd READY with the reason, answers every client with
// that reason and the fix, and starts for real on SIGHUP once the config is
// fixed, in place (same pid), also with systemd's socket.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>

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

// The shipped kind of config on a board without the chip it names.
const std::string kNoChip =
    "[acquisition]\nbackend = \"gpio\"\n[acquisition.gpio]\nchip = \"gpiochip-imufuse-absent\"\n"
    "scl = [1]\nsda = [2]\n[[sensor]]\nbus = 0\ngyroscope_noise_density = 1e-4\n"
    "accelerometer_noise_density = 1e-3\n";
const std::string kSim = "[acquisition]\nbackend = \"sim\"\n";

// `imufuse ARGS`: exit status and what it printed on stderr.
std::pair<int, std::string> run_client(const std::string& args) {
  const std::string cmd = std::string(IMUFUSE_BIN) + " " + args + " 2>&1 >/dev/null";
  std::FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  char buf[512];
  while (std::size_t n = std::fread(buf, 1, sizeof buf, p)) out.append(buf, n);
  const int st = pclose(p);
  return {WIFEXITED(st) ? WEXITSTATUS(st) : -1, out};
}

// Polls until a fresh connection gets a VERSION with rate > 0 (the daemon
// is running for real), or the time is up.
// Until the daemon answers VERSION (with a rate, when `running`): a daemon
// that fails its start removes its socket and binds it again in standby, so
// a connection in between finds no file.
bool wait_version(const std::string& sock, std::chrono::milliseconds limit, bool running) {
  const auto end = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < end) {
    if (fs::exists(sock)) {
      try {
        TestClient c(sock);
        if (auto v = c.line_of("VERSION", 1000ms); v && (!running || json::parse(*v)["rate"].get<double>() > 0))
          return true;
      } catch (const std::exception&) {
        // the socket went between the check and the connect
      }
    }
    std::this_thread::sleep_for(50ms);
  }
  return false;
}
bool wait_running(const std::string& sock, std::chrono::milliseconds limit) { return wait_version(sock, limit, true); }

}  // namespace

TEST(Standby, AnUnconfiguredBoardAnswersEveryClientWithTheKeyAndTheFix) {
  TempDir d;
  imufuse::test::write_file(d.path("t.conf"), kNoChip);
  NotifyListener n(d.path("notify"));
  DaemonProcess p(IMUFUSED_BIN, {"--config", d.path("t.conf"), "--standby-on-error"}, d.dir().string(),
                  {{"NOTIFY_SOCKET", d.path("notify")}, {"WATCHDOG_USEC", "400000"}});
  ASSERT_TRUE(wait_version(p.socket_path(), 15s, false)) << p.log();
  TestClient c(p.socket_path());
  auto v = c.line_of("VERSION");
  ASSERT_TRUE(v) << p.log();
  EXPECT_EQ(json::parse(*v)["rate"], 0.0);
  EXPECT_EQ(json::parse(*v)["sensors"], 1);
  for (const char* cmd : {"status", "get", "watch"}) {
    c.send(std::string("{\"cmd\":\"") + cmd + "\"}\n");
    auto e = c.line_of("ERROR");
    ASSERT_TRUE(e) << cmd;
    const std::string m = json::parse(*e)["message"];
    EXPECT_NE(m.find("acquisition.gpio.chip"), std::string::npos) << m;
    EXPECT_NE(m.find("gpiochip-imufuse-absent"), std::string::npos) << m;
    EXPECT_NE(m.find("systemctl reload imufused"), std::string::npos) << m;
  }
  c.send("{\"cmd\":\"version\"}\n");
  EXPECT_TRUE(c.line_of("VERSION"));
  const auto [status, err] = run_client("status --socket " + p.socket_path());
  EXPECT_EQ(status, 69) << err;
  EXPECT_NE(err.find("acquisition.gpio.chip"), std::string::npos) << err;
  // systemd is told it is up, why it reads nothing, and the watchdog is fed.
  const auto msgs = n.collect(1000ms);
  bool ready = false;
  int pets = 0;
  for (const auto& m : msgs) {
    ready |= m.find("READY=1") != std::string::npos && m.find("STATUS=not configured: ") != std::string::npos &&
             m.find("acquisition.gpio.chip") != std::string::npos;
    pets += m.find("WATCHDOG=1") != std::string::npos;
  }
  EXPECT_TRUE(ready);
  EXPECT_GE(pets, 3);  // 1 s at half of 400 ms
  EXPECT_FALSE(p.wait(0ms)) << "standby exited: " << p.log();
  p.signal(SIGTERM);
  EXPECT_EQ(p.wait(5s), 0);
}

TEST(Standby, AConfigThatDoesNotParseNamesItsLine) {
  TempDir d;
  imufuse::test::write_file(d.path("t.conf"), "[acquisition]\nrate = \"fast\"\n");
  DaemonProcess p(IMUFUSED_BIN, {"--config", d.path("t.conf"), "--standby-on-error"}, d.dir().string());
  ASSERT_TRUE(wait_version(p.socket_path(), 15s, false)) << p.log();
  TestClient c(p.socket_path());
  ASSERT_TRUE(c.line_of("VERSION")) << p.log();
  c.send("{\"cmd\":\"status\"}\n");
  auto e = c.line_of("ERROR");
  ASSERT_TRUE(e);
  const std::string m = json::parse(*e)["message"];
  EXPECT_NE(m.find("t.conf:2:"), std::string::npos) << m;
  EXPECT_NE(m.find("acquisition.rate"), std::string::npos) << m;
}

TEST(Standby, ReloadStartsTheFixedConfigInPlace) {
  TempDir d;
  imufuse::test::write_file(d.path("t.conf"), kNoChip);
  DaemonProcess p(IMUFUSED_BIN, {"--config", d.path("t.conf"), "--standby-on-error"}, d.dir().string());
  ASSERT_TRUE(wait_version(p.socket_path(), 15s, false)) << p.log();
  // Still broken: SIGHUP gives standby again, with the same pid.
  p.signal(SIGHUP);
  std::this_thread::sleep_for(500ms);
  EXPECT_FALSE(p.wait(0ms)) << p.log();
  imufuse::test::write_file(d.path("t.conf"), kSim);
  p.signal(SIGHUP);
  ASSERT_TRUE(wait_running(p.socket_path(), 15s)) << p.log();
  // The same process, under its own name (pidof imufused), not "exe".
  std::string comm;
  std::getline(std::ifstream("/proc/" + std::to_string(p.pid()) + "/comm"), comm);
  EXPECT_EQ(comm, "imufused");
  TestClient c(p.socket_path());
  c.send("{\"cmd\":\"watch\"}\n");
  EXPECT_TRUE(c.line_of("IMU")) << p.log();
  const auto [status, err] = run_client("status --socket " + p.socket_path());
  EXPECT_EQ(status, 0) << err;
  p.signal(SIGTERM);
  EXPECT_EQ(p.wait(5s), 0) << p.log();
}

TEST(Standby, ReloadKeepsSystemdsSocket) {
  TempDir d;
  const std::string sock = d.path("activated.sock");
  imufuse::test::write_file(d.path("t.conf"), kNoChip);
  DaemonProcess p("/usr/bin/systemd-socket-activate",
                  {"-l", sock, IMUFUSED_BIN, "--config", d.path("t.conf"), "--standby-on-error"}, d.dir().string(), {},
                  false, false);
  for (int i = 0; i < 1500 && !fs::exists(sock); ++i) std::this_thread::sleep_for(10ms);
  ASSERT_TRUE(fs::exists(sock)) << p.log();
  {
    TestClient c(sock);  // starts the daemon, which goes into standby
    auto v = c.line_of("VERSION", 15000ms);
    ASSERT_TRUE(v) << p.log();
    EXPECT_EQ(json::parse(*v)["rate"], 0.0);
  }
  imufuse::test::write_file(d.path("t.conf"), kSim);
  p.signal(SIGHUP);
  ASSERT_TRUE(wait_running(sock, 15s)) << p.log();
  EXPECT_TRUE(fs::exists(sock));  // systemd's socket file, never unlinked or rebound
  p.signal(SIGTERM);
  EXPECT_EQ(p.wait(5s), 0) << p.log();
}

TEST(Standby, WithoutTheOptionTheDaemonStillExits78) {
  TempDir d;
  imufuse::test::write_file(d.path("t.conf"), kNoChip);
  DaemonProcess p(IMUFUSED_BIN, {"--config", d.path("t.conf")}, d.dir().string(), {}, true, false);
  EXPECT_EQ(p.wait(20s), 78);
  EXPECT_NE(p.log().find("acquisition.gpio.chip"), std::string::npos) << p.log();
}
