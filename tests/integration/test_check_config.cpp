// One validation: whatever imufused refuses to start with, --check-config
// refuses first, with the same FILE:LINE:COLUMN message and exit 78.
#include <gtest/gtest.h>

#include <chrono>
#include <string>
#include <utility>
#include <vector>

#include "daemon_process.hpp"
#include "temp_dir.hpp"

using imufuse::test::DaemonProcess;
using imufuse::test::TempDir;
using namespace std::chrono_literals;

namespace {

const std::string kNoise = "gyroscope_noise_density = 1e-4\naccelerometer_noise_density = 1e-3\n";

// Runs imufused on `conf` (with or without --check-config); exit status and log.
std::pair<std::optional<int>, std::string> run(const TempDir& d, const std::string& conf, bool check) {
  imufuse::test::write_file(d.path("t.conf"), conf);
  std::vector<std::string> args{"--config", d.path("t.conf"), "--socket", d.path("s.sock"), "--mirror", d.path("iio")};
  if (check) args.push_back("--check-config");
  DaemonProcess p(IMUFUSED_BIN, args, d.dir().string(), {}, false, false);
  const std::optional<int> status = p.wait(20s);
  return {status, p.log()};
}

}  // namespace

TEST(CheckConfig, RefusesFirstWhatTheDaemonWouldRefuse) {
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"[socket]\npath = \"\"\n", ":2:8: socket.path: must name a file"},
      {"[acquisition]\nbackend = \"gpio\"\n[acquisition.gpio]\nscl = [1]\nsda = [2, 3, 4, 5]\n[[sensor]]\nbus = 9\n" +
           kNoise,
       ":7:7: sensor[0].bus: 9, but acquisition.gpio.sda has 4 lines (buses 0..3)"},
      {"[socket]\ngroup = \"imufuse-no-such-group\"\n", ":2:9: socket.group: no group 'imufuse-no-such-group'"},
      {"[acquisition.sim]\nfaults = [\"7:dead@1\"]\n", ":2:11: acquisition.sim.faults: sensor 7 does not exist"},
  };
  for (const auto& [conf, want] : bad) {
    TempDir d;
    const auto [checked, check_log] = run(d, conf, true);
    EXPECT_EQ(checked, 78) << conf << check_log;
    EXPECT_NE(check_log.find(d.path("t.conf") + want), std::string::npos) << conf << check_log;
    const auto [started, start_log] = run(d, conf, false);
    EXPECT_EQ(started, 78) << conf << start_log;
    EXPECT_NE(start_log.find(d.path("t.conf") + want), std::string::npos) << conf << start_log;
  }
}

TEST(CheckConfig, AMissingAdminGroupIsTheSameWarningInBoth) {
  TempDir d;
  const std::string conf = "[socket]\nadmin_group = \"imufuse-no-such-group\"\n";
  const std::string want = d.path("t.conf") +
                           ":2:15: socket.admin_group: no group 'imufuse-no-such-group' on this system: only root "
                           "may use `set`";
  const auto [checked, log] = run(d, conf, true);
  EXPECT_EQ(checked, 0) << log;
  EXPECT_NE(log.find("<4>imufused: " + want), std::string::npos) << log;
}

TEST(CheckConfig, ARateOnTheCommandLineIsCheckedAgainstTheBandwidths) {
  TempDir d;
  imufuse::test::write_file(d.path("t.conf"), "[fusion]\ngyro_bandwidth = 10\n");
  for (const bool check : {true, false}) {
    std::vector<std::string> args{"--config", d.path("t.conf"), "--rate", "15", "--socket", d.path("s.sock"),
                                  "--mirror", d.path("iio")};
    if (check) args.push_back("--check-config");
    DaemonProcess p(IMUFUSED_BIN, args, d.dir().string(), {}, false, false);
    EXPECT_EQ(p.wait(20s), 78) << check << p.log();
    EXPECT_NE(p.log().find(d.path("t.conf") + ": fusion: filter bandwidth"), std::string::npos) << p.log();
    EXPECT_NE(p.log().find("(acquisition.rate 15 Hz)"), std::string::npos) << p.log();
  }
}
