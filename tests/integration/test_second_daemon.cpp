// What one daemon owns, a second one started by mistake must leave alone
// (issue 12, "a second daemon"): the mirror directory and the socket it bound
// are each claimed with a lock, and the second daemon exits 78 naming the path
// and the first one's pid. And a mirror whose files are removed under the
// daemon is put back, with one line in the log.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>

#include "daemon_process.hpp"
#include "temp_dir.hpp"

using imufuse::test::DaemonProcess;
using imufuse::test::TempDir;
using imufuse::test::TestClient;
using json = nlohmann::json;
using namespace std::chrono_literals;
namespace fs = std::filesystem;

namespace {

bool eventually(const std::function<bool()>& ok, std::chrono::seconds within = 20s) {
  const auto end = std::chrono::steady_clock::now() + within;
  while (std::chrono::steady_clock::now() < end) {
    if (ok()) return true;
    std::this_thread::sleep_for(20ms);
  }
  return ok();
}

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

std::size_t count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (auto at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

ino_t inode(const std::string& path) {
  struct stat st{};
  return ::stat(path.c_str(), &st) == 0 ? st.st_ino : 0;
}

// Someone accepts on `socket` (connect and hang up).
bool answers(const std::string& socket) {
  try {
    TestClient c(socket);
    return true;
  } catch (const std::exception&) {
    return false;
  }
}

// The first daemon, with a complete mirror.
std::unique_ptr<DaemonProcess> start_first(const TempDir& d) {
  auto p = std::make_unique<DaemonProcess>(IMUFUSED_BIN, std::vector<std::string>{"--simulate"}, d.dir().string());
  const std::string raw = p->mirror_path() + "/iio:device4/in_accel_z_raw";
  if (!eventually([&] { return fs::exists(raw); })) throw std::runtime_error("no mirror: " + p->log());
  return p;
}

// The second daemon, on the given paths; its log goes to `d`.
DaemonProcess start_second(const TempDir& d, const std::string& socket, const std::string& mirror) {
  return DaemonProcess(IMUFUSED_BIN, {"--simulate", "--socket", socket, "--mirror", mirror}, d.dir().string(), {},
                       false, false);
}

}  // namespace

TEST(SecondDaemon, OnTheSameMirrorExits78AndLeavesTheFirstOnesAlone) {
  TempDir a, b;
  auto first = start_first(a);
  const std::string mirror = first->mirror_path(), other_socket = b.path("b.sock");
  DaemonProcess second = start_second(b, other_socket, mirror);
  const auto status = second.wait(20s);
  if (!status) {  // what it did before the lock: it ran, and on exit took the first one's mirror with it
    second.signal(SIGTERM);
    second.wait(10s);
  }
  EXPECT_EQ(status, 78) << second.log();
  const std::string log = second.log();
  EXPECT_NE(log.find(mirror), std::string::npos) << log;
  EXPECT_NE(log.find("pid " + std::to_string(first->pid())), std::string::npos) << log;
  EXPECT_EQ(count(log, "\n"), 1u) << "one line: " << log;
  EXPECT_FALSE(fs::exists(other_socket)) << "the second daemon left its socket behind";
  // The first one's mirror is whole and still updated.
  for (int dev = 0; dev <= 4; ++dev) EXPECT_TRUE(fs::exists(mirror + "/iio:device" + std::to_string(dev) + "/name"));
  const std::string raw = mirror + "/iio:device0/in_anglvel_x_raw";
  const std::string before = slurp(raw);
  EXPECT_TRUE(eventually([&] { return slurp(raw) != before && !slurp(raw).empty(); }));
  std::this_thread::sleep_for(500ms);
  EXPECT_EQ(first->log().find("rejected"), std::string::npos) << first->log();
  EXPECT_EQ(first->log().find("<4>mirror"), std::string::npos) << first->log();
}

TEST(SecondDaemon, OnTheSameSocketExits78AndLeavesTheFirstOnesAlone) {
  TempDir a, b;
  auto first = start_first(a);
  const std::string socket = first->socket_path(), other_mirror = b.path("iio");
  const ino_t socket_inode = inode(socket);
  DaemonProcess second = start_second(b, socket, other_mirror);
  const auto status = second.wait(20s);
  EXPECT_EQ(status, 78) << second.log();
  const std::string log = second.log();
  EXPECT_NE(log.find(socket), std::string::npos) << log;
  EXPECT_NE(log.find("pid " + std::to_string(first->pid())), std::string::npos) << log;
  EXPECT_FALSE(fs::exists(other_mirror)) << "the second daemon made a mirror before it gave up";
  EXPECT_EQ(inode(socket), socket_inode) << "the first one's socket was replaced";
  TestClient c(socket);
  c.send("{\"cmd\":\"status\"}\n");
  const auto s = c.line_of("STATUS");
  ASSERT_TRUE(s) << first->log();
  EXPECT_EQ(json::parse(*s)["clients"], 1) << "the second daemon's probe is still connected";
}

TEST(SecondDaemon, AfterTheFirstStopsCleanlyASecondOneStartsOnTheSamePaths) {
  TempDir a, b;
  auto first = start_first(a);
  const std::string socket = first->socket_path(), mirror = first->mirror_path();
  first->signal(SIGTERM);
  ASSERT_EQ(first->wait(10s), 0) << first->log();
  DaemonProcess second = start_second(b, socket, mirror);
  ASSERT_TRUE(eventually([&] { return answers(socket); })) << second.log();
  EXPECT_TRUE(eventually([&] { return fs::exists(mirror + "/iio:device4/in_accel_z_raw"); })) << second.log();
  second.signal(SIGTERM);
  EXPECT_EQ(second.wait(10s), 0) << second.log();
  EXPECT_FALSE(fs::exists(mirror));
  EXPECT_FALSE(fs::exists(socket));
  for (const auto& e : fs::directory_iterator(a.dir()))
    EXPECT_NE(e.path().extension(), ".lock") << "left behind: " << e.path();
}

TEST(SecondDaemon, AfterTheFirstIsKilledASecondOneTakesOver) {
  TempDir a, b;
  auto first = start_first(a);
  const std::string socket = first->socket_path(), mirror = first->mirror_path();
  first->signal(SIGKILL);
  ASSERT_EQ(first->wait(10s), -SIGKILL);
  DaemonProcess second = start_second(b, socket, mirror);
  ASSERT_TRUE(eventually([&] { return answers(socket); })) << second.log();
  TestClient c(socket);
  EXPECT_TRUE(c.line_of("VERSION")) << second.log();
  EXPECT_TRUE(eventually([&] { return fs::exists(mirror + "/iio:device4/in_accel_z_raw"); })) << second.log();
}

TEST(SecondDaemon, TheMirrorRepairsItselfWhenItsFilesAreRemoved) {
  TempDir a;
  auto p = start_first(a);
  const std::string m = p->mirror_path();
  const auto repairs = [&] { return count(p->log(), "mirror: repaired"); };
  // A whole device.
  fs::remove_all(m + "/iio:device1");
  EXPECT_TRUE(eventually([&] {
    return slurp(m + "/iio:device1/name") == "mpu9150\n" && fs::exists(m + "/iio:device1/in_temp_offset") &&
           fs::exists(m + "/iio:device1/in_anglvel_x_raw");
  })) << p->log();
  // At least one repair per removal: a removal the daemon sees in two polls
  // (the test thread descheduled between two calls) may take two.
  EXPECT_TRUE(eventually([&] { return repairs() >= 1; })) << p->log();
  const std::size_t after_device = repairs();
  // Single files, constant and writable ones.
  fs::remove(m + "/iio:device0/in_anglvel_scale");
  fs::remove(m + "/iio:device0/in_anglvel_filter_low_pass_3db_frequency");
  EXPECT_TRUE(eventually([&] {
    return slurp(m + "/iio:device0/in_anglvel_scale") == "0.000001000\n" &&
           slurp(m + "/iio:device0/in_anglvel_filter_low_pass_3db_frequency") == "10.000000\n";
  })) << p->log();
  EXPECT_TRUE(eventually([&] { return repairs() > after_device; })) << p->log();
  const std::size_t after_files = repairs();
  // The whole tree (the daemon may be putting it back as it goes: no throw).
  std::error_code ec;
  fs::remove_all(m, ec);
  EXPECT_TRUE(eventually([&] {
    return slurp(m + "/iio:device0/name") == "imufuse\n" && slurp(m + "/iio:device4/name") == "mpu9150\n" &&
           fs::exists(m + "/iio:device4/in_accel_z_raw");
  })) << p->log();
  EXPECT_TRUE(eventually([&] { return repairs() > after_files; })) << p->log();
  // Written again and again afterwards, without another word in the log.
  const std::string raw = m + "/iio:device2/in_anglvel_y_raw";
  const std::string before = slurp(raw);
  EXPECT_TRUE(eventually([&] { return slurp(raw) != before && !slurp(raw).empty(); }));
  const std::size_t settled = repairs();
  std::this_thread::sleep_for(1s);
  const std::string log = p->log();
  EXPECT_EQ(repairs(), settled) << log;
  EXPECT_EQ(log.find("rejected"), std::string::npos) << log;
  EXPECT_EQ(count(log, "<4>mirror"), settled) << "no warning but the repairs: " << log;
  // A write to the repaired bandwidth file is still applied.
  { std::ofstream(m + "/iio:device0/in_anglvel_filter_low_pass_3db_frequency") << "7\n"; }
  EXPECT_TRUE(eventually([&] {
    TestClient c(p->socket_path());
    c.send("{\"cmd\":\"status\"}\n");
    const auto s = c.line_of("STATUS");
    return s && json::parse(*s)["gyro_bandwidth"] == 7.0;
  })) << p->log();
}
