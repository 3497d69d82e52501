// What a new user reads (issue 13): help texts, and error messages that say
// the real reason in the user's own terms.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <sstream>
#include <string>

#include "temp_dir.hpp"

using imufuse::test::TempDir;

namespace {

// Runs a shell command; exit status, and stdout and stderr together.
int run(const std::string& cmd, std::string& out) {
  FILE* p = popen((cmd + " 2>&1").c_str(), "r");
  if (!p) return -1;
  out.clear();
  char buf[4096];
  while (std::size_t n = fread(buf, 1, sizeof buf, p)) out.append(buf, n);
  const int status = pclose(p);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

const std::string kImufuse = IMUFUSE_BIN;
const std::string kImufused = IMUFUSED_BIN;

}  // namespace

TEST(Messages, SetHelpShowsNoInternalOptionAndANegativeValueIsAValue) {
  std::string out;
  ASSERT_EQ(run(kImufuse + " set --help", out), 0);
  EXPECT_EQ(out.find("--setting"), std::string::npos) << out;
  EXPECT_NE(out.find("gyro-bandwidth HZ"), std::string::npos) << out;
  // -1 reaches the daemon, which judges the range (here: there is none).
  EXPECT_EQ(run(kImufuse + " set gyro-bandwidth -1 --socket /nonexistent/imufused.sock", out), 69) << out;
  EXPECT_EQ(out.find("unrecognised"), std::string::npos) << out;
  EXPECT_NE(out.find("not running"), std::string::npos) << out;
  // An option that is not a number is still an unknown option.
  EXPECT_EQ(run(kImufuse + " set gyro-bandwidth 2 -x", out), 64) << out;
}

TEST(Messages, TopLevelHelpListsVersion) {
  std::string out;
  ASSERT_EQ(run(kImufuse + " --help", out), 0);
  EXPECT_NE(out.find("--version"), std::string::npos) << out;
  ASSERT_EQ(run(kImufuse + " --version", out), 0);
  EXPECT_EQ(out.rfind("imufuse ", 0), 0u) << out;
}

TEST(Messages, DaemonHelpFitsEightyColumns) {
  std::string out;
  ASSERT_EQ(run(kImufused + " --help", out), 0);
  std::istringstream in(out);
  for (std::string line; std::getline(in, line);) EXPECT_LE(line.size(), 80u) << line;
  EXPECT_NE(out.find("--standby-on-error"), std::string::npos);
}

TEST(Messages, ASocketModeIsShownInOctalAndIntegersAsWritten) {
  TempDir d;
  std::string out;
  imufuse::test::write_file(d.path("m.conf"), "[socket]\nmode = 2097152\n");
  EXPECT_EQ(run(kImufused + " --check-config --config " + d.path("m.conf"), out), 78);
  EXPECT_NE(out.find("socket.mode: 0o10000000 is not a file mode"), std::string::npos) << out;
  imufuse::test::write_file(d.path("m.conf"), "[socket]\nmax_clients = 2097152\n");
  EXPECT_EQ(run(kImufused + " --check-config --config " + d.path("m.conf"), out), 78);
  EXPECT_NE(out.find("value 2097152 outside"), std::string::npos) << out;
  EXPECT_EQ(out.find("e+06"), std::string::npos) << out;
}

TEST(Messages, OneSensorIsNotSensors) {
  TempDir d;
  std::string out;
  imufuse::test::write_file(d.path("one.conf"),
                            "[acquisition]\nbackend = \"sim\"\n[[sensor]]\nbus = 0\n"
                            "gyroscope_noise_density = 1e-4\naccelerometer_noise_density = 1e-3\n");
  ASSERT_EQ(run(kImufused + " --check-config --config " + d.path("one.conf"), out), 0) << out;
  EXPECT_NE(out.find("1 sensor,"), std::string::npos) << out;
}

TEST(Messages, ProbeSaysWhyAStuckSensorGaveNoSample) {
  std::string out;
  ASSERT_EQ(run(kImufuse + " probe --backend sim --sim-fault 1:stuck -n 6", out), 0) << out;
  EXPECT_EQ(out.find("no sample (ok)"), std::string::npos) << out;
  EXPECT_NE(out.find("bus 1: no sample (frozen data"), std::string::npos) << out;
}

TEST(Messages, ProbeReadsTheMagnetometerFieldItsHelpPromises) {
  std::string out;
  ASSERT_EQ(run(kImufuse + " probe --help", out), 0);
  EXPECT_NE(out.find("its field with the samples"), std::string::npos) << out;
  ASSERT_EQ(run(kImufuse + " probe --backend sim-wire:1 --magnetometer --samples 4", out), 0) << out;
  // The simulated AK8975's field, (20, -5, 42) uT in its axes, in the MPU's.
  EXPECT_NE(out.find("bus 0: mag -5.1"), std::string::npos) << out;
  EXPECT_NE(out.find(" +19.9"), std::string::npos) << out;  // within a count (0.34 uT)
}

TEST(Messages, ReproducesTable3RateHasItsUnit) {
  std::string out;
  ASSERT_EQ(run(kImufuse + " reproduce --quick --only rate", out), 0);
  EXPECT_NE(out.find("rate deg/s"), std::string::npos) << out;
}
