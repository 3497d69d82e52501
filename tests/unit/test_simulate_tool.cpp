// `imufuse simulate` called in-process on temporary files.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "commands.hpp"
#include "csv.hpp"

namespace fs = std::filesystem;
using imufuse::tools::cmd_simulate;

namespace {

class SimulateTool : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("imufuse-simulate-" + std::to_string(getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string path(const std::string& name) const { return (dir_ / name).string(); }

  static int run(std::vector<std::string> args) {
    args.insert(args.begin(), "simulate");
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    return cmd_simulate(static_cast<int>(args.size()), argv.data());
  }

  struct Table {
    std::vector<std::string> header;
    std::vector<std::vector<double>> rows;
    std::vector<std::string> lines;  // the raw data lines
  };

  static Table read(const std::string& file) {
    Table t;
    std::ifstream in(file);
    std::string line;
    EXPECT_TRUE(std::getline(in, line));
    t.header = imufuse::codec::csv_parse_header(line);
    while (std::getline(in, line)) {
      std::vector<double> row(t.header.size());
      imufuse::codec::CsvError err;
      EXPECT_TRUE(imufuse::codec::csv_parse_row(line, row, err)) << line << ": " << err.message;
      t.rows.push_back(row);
      t.lines.push_back(line);
    }
    return t;
  }

  static std::string slurp(const std::string& file) {
    std::ifstream in(file, std::ios::binary);
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
  }

  void write(const std::string& name, const std::string& text) const {
    std::ofstream(path(name)) << text;
  }

  fs::path dir_;
};

}  // namespace

TEST_F(SimulateTool, HeaderColumns) {
  ASSERT_EQ(run({"-o", path("a.csv"), "--sensors", "2", "--seconds", "0.1"}), 0);
  const std::vector<std::string> expected = {
      "t",           "gyro0_x",     "gyro0_y",     "gyro0_z",      "accel0_x",     "accel0_y",
      "accel0_z",    "temp0",       "gyro1_x",     "gyro1_y",      "gyro1_z",      "accel1_x",
      "accel1_y",    "accel1_z",    "temp1",       "true_gyro_x",  "true_gyro_y",  "true_gyro_z",
      "true_accel_x", "true_accel_y", "true_accel_z"};
  EXPECT_EQ(read(path("a.csv")).header, expected);
}

TEST_F(SimulateTool, DefaultsAreFourSensorsAt200HzForAMinute) {
  ASSERT_EQ(run({"-o", path("a.csv")}), 0);
  const Table t = read(path("a.csv"));
  EXPECT_EQ(t.header.size(), 1u + 4 * 7 + 6);
  ASSERT_EQ(t.rows.size(), 12000u);
  EXPECT_DOUBLE_EQ(t.rows[1][0], 0.005);
  EXPECT_DOUBLE_EQ(t.rows.back()[0], 59.995);
  // Static: gravity on +z, no rotation.
  EXPECT_EQ(t.rows[7][t.header.size() - 1], 9.80665);
  EXPECT_EQ(t.rows[7][t.header.size() - 4], 0.0);
}

TEST_F(SimulateTool, RowCountIsRateTimesSeconds) {
  ASSERT_EQ(run({"-o", path("a.csv"), "--rate", "100", "--seconds", "1.5"}), 0);
  const Table t = read(path("a.csv"));
  ASSERT_EQ(t.rows.size(), 150u);
  EXPECT_DOUBLE_EQ(t.rows.back()[0], 1.49);
}

TEST_F(SimulateTool, DeadFaultLeavesEmptyCellsFromT) {
  ASSERT_EQ(run({"-o", path("a.csv"), "--rate", "100", "--seconds", "1", "--fault", "1:dead@0.5"}), 0);
  const Table t = read(path("a.csv"));
  ASSERT_EQ(t.rows.size(), 100u);
  for (std::size_t k = 0; k < t.rows.size(); ++k) {
    const bool dead = k >= 50;
    for (int col = 8; col <= 14; ++col)  // gyro1_x ... temp1
      ASSERT_EQ(std::isnan(t.rows[k][col]), dead) << "row " << k << " col " << col;
    for (int col : {1, 7, 15, 21}) ASSERT_FALSE(std::isnan(t.rows[k][col]));
  }
  // Empty cells, not "nan".
  EXPECT_NE(t.lines[60].find(",,,,,,,"), std::string::npos);
  EXPECT_EQ(t.lines[60].find("nan"), std::string::npos);
}

TEST_F(SimulateTool, FaultOptionRepeatsAndTakesSeveralValues) {
  ASSERT_EQ(run({"-o", path("a.csv"), "--seconds", "0.5", "--fault", "0:dead@0", "1:stuck@0", "--fault",
                 "3:bias:100@0"}),
            0);
  const Table t = read(path("a.csv"));
  EXPECT_TRUE(std::isnan(t.rows[10][1]));
  EXPECT_EQ(t.rows[10][8], t.rows[90][8]);  // stuck
  // gyro3_x: 100 rad/s of bias saturates the +-2000 deg/s range at count 32767.
  EXPECT_NEAR(t.rows[10][22], 2000 * std::numbers::pi / 180 * 32767 / 32768, 1e-9);
}

TEST_F(SimulateTool, StepAndRampFaultsMoveOneChannel) {
  // Noise off (a noise file of zeros is not allowed, so compare two runs with
  // the same seed): the faulted run minus the clean one is the fault itself.
  ASSERT_EQ(run({"-o", path("clean.csv"), "--rate", "100", "--seconds", "2"}), 0);
  ASSERT_EQ(run({"-o", path("faulted.csv"), "--rate", "100", "--seconds", "2", "--fault", "1:step:0.05:gyro_y@0.5",
                 "--fault", "2:ramp:0.2:accel_z@1", "--fault", "3:bias:0.03@1.5"}),
            0);
  const Table a = read(path("clean.csv")), b = read(path("faulted.csv"));
  ASSERT_EQ(a.rows.size(), 200u);
  ASSERT_EQ(b.rows.size(), 200u);
  const double lsb_gyro = 2000 * std::numbers::pi / 180 / 32768, lsb_accel = 4 * 9.80665 / 32768;
  for (std::size_t k = 0; k < a.rows.size(); ++k) {
    const double t = static_cast<double>(k) / 100;
    for (std::size_t col = 1; col < 1 + 4 * 7; ++col) {
      const int sensor = static_cast<int>((col - 1) / 7), ch = static_cast<int>((col - 1) % 7);
      double expected = 0;
      if (sensor == 1 && ch == 1 && t >= 0.5) expected = 0.05;              // gyro1_y only
      if (sensor == 2 && ch == 5 && t >= 1) expected = 0.2 * (t - 1);       // accel2_z only
      if (sensor == 3 && ch < 6 && t >= 1.5) expected = 0.03;               // every channel of 3
      const double lsb = ch < 3 ? lsb_gyro : lsb_accel;
      ASSERT_NEAR(b.rows[k][col] - a.rows[k][col], expected, 1.01 * lsb) << "row " << k << " col " << b.header[col];
    }
  }
}

TEST_F(SimulateTool, ProfileSetsTheTruth) {
  ASSERT_EQ(run({"-o", path("a.csv"), "--seconds", "0.1", "--profile", "constant:90:x"}), 0);
  Table t = read(path("a.csv"));
  const std::size_t w = t.header.size() - 6;
  EXPECT_DOUBLE_EQ(t.rows[3][w], std::numbers::pi / 2);
  EXPECT_EQ(t.rows[3][w + 2], 0.0);
  ASSERT_EQ(run({"-o", path("b.csv"), "--seconds", "2", "--profile", "oscillate:45:4:square"}), 0);
  t = read(path("b.csv"));
  EXPECT_DOUBLE_EQ(t.rows[100][w + 2], 45 * std::numbers::pi / 180);
  ASSERT_EQ(run({"-o", path("c.csv"), "--seconds", "2", "--profile", "oscillate:45:4"}), 0);
  t = read(path("c.csv"));
  EXPECT_NEAR(t.rows[200][w + 2], 45 * std::numbers::pi / 180, 1e-12);  // sine peak at t = 1 s
}

TEST_F(SimulateTool, SameSeedSameFileDifferentSeedDifferentFile) {
  ASSERT_EQ(run({"-o", path("a.csv"), "--seconds", "1", "--seed", "7"}), 0);
  ASSERT_EQ(run({"-o", path("b.csv"), "--seconds", "1", "--seed", "7"}), 0);
  ASSERT_EQ(run({"-o", path("c.csv"), "--seconds", "1", "--seed", "8"}), 0);
  EXPECT_EQ(slurp(path("a.csv")), slurp(path("b.csv")));
  EXPECT_NE(slurp(path("a.csv")), slurp(path("c.csv")));
}

TEST_F(SimulateTool, NoiseFileSetsSensorsAndNoise) {
  write("n.toml",
        "[[sensor]]\n"
        "gyroscope_noise_density = 0.0\n"
        "accelerometer_noise_density = [0.0, 0.0, 0.0]\n"
        "gyroscope_bias = [0.5, 0.0, 0.0]\n"
        "[[sensor]]\n"
        "position = [0.0, 0.0, 0.0]\n");
  ASSERT_EQ(run({"-o", path("a.csv"), "--seconds", "0.1", "--noise", path("n.toml")}), 0);
  const Table t = read(path("a.csv"));
  ASSERT_EQ(t.header.size(), 1u + 2 * 7 + 6);
  const double lsb = 2000 * std::numbers::pi / 180 / 32768;
  EXPECT_DOUBLE_EQ(t.rows[5][1], std::round(0.5 / lsb) * lsb);  // bias only, quantised
  EXPECT_EQ(t.rows[5][2], 0.0);
  // --sensors cycles the file's tables.
  ASSERT_EQ(run({"-o", path("b.csv"), "--seconds", "0.1", "--noise", path("n.toml"), "--sensors", "3"}), 0);
  const Table b = read(path("b.csv"));
  ASSERT_EQ(b.header.size(), 1u + 3 * 7 + 6);
  EXPECT_EQ(b.rows[5][15], t.rows[5][1]);  // sensor 2 is table 0
}

TEST_F(SimulateTool, NoiseFileErrorsExitWithConfigStatus) {
  write("typo.toml", "[[sensor]]\ngyroscope_noise_densty = 1e-3\n");
  EXPECT_EQ(run({"-o", path("a.csv"), "--noise", path("typo.toml")}), imufuse::tools::kExitConfig);
  write("neg.toml", "[[sensor]]\naccelerometer_random_walk = -1\n");
  EXPECT_EQ(run({"-o", path("a.csv"), "--noise", path("neg.toml")}), imufuse::tools::kExitConfig);
  write("cov.toml", "[[sensor]]\n[[sensor]]\n[covariance]\ngyro_x = [[1e-6, 0], [0, 1e-6]]\n");
  EXPECT_EQ(run({"-o", path("a.csv"), "--seconds", "0.1", "--noise", path("cov.toml")}), 0);
  EXPECT_EQ(run({"-o", path("a.csv"), "--noise", path("cov.toml"), "--sensors", "3"}),
            imufuse::tools::kExitUsage);
  EXPECT_EQ(run({"-o", path("a.csv"), "--noise", path("missing.toml")}), imufuse::tools::kExitNoInput);
}

TEST_F(SimulateTool, BadOptionsAreRejected) {
  const std::vector<std::vector<std::string>> bad = {
      {},  // no -o
      {"--profile", "spin"},
      {"--profile", "constant"},
      {"--profile", "constant:10:w"},
      {"--profile", "oscillate:45"},
      {"--profile", "oscillate:45:0"},
      {"--profile", "oscillate:45:4:triangle"},
      {"--fault", "4:dead@1"},
      {"--fault", "-1:dead@1"},
      {"--fault", "0:dead"},
      {"--fault", "0:melt@1"},
      {"--fault", "0:bias@1"},
      {"--fault", "0:noise:-2@1"},
      {"--fault", "0:dead@-1"},
      {"--fault", "0:step:0.1@1"},            // a step names its channel
      {"--fault", "0:step:0.1:gyro_w@1"},
      {"--fault", "0:ramp:0.1:gyro_x:y@1"},
      {"--fault", "0:dead:gyro_x@1"},
      {"--rate", "0"},
      {"--rate", "-200"},
      {"--rate", "abc"},
      {"--seconds", "0"},
      {"--seconds", "nan"},
      {"--sensors", "0"},
      {"--sensors", "9"},
      {"--seed", "-3"},
      {"--correlation", "1.5"},
      {"--correlation", "-0.5"},  // four sensors need rho >= -1/3
      {"--bogus"},
  };
  for (std::vector<std::string> args : bad) {
    std::string joined;
    for (const std::string& a : args) joined += a + " ";
    if (!args.empty()) args.insert(args.begin(), {"-o", path("bad.csv")});
    EXPECT_EQ(run(args), imufuse::tools::kExitUsage) << joined;
    EXPECT_FALSE(fs::exists(path("bad.csv"))) << joined;
  }
}

TEST_F(SimulateTool, UnwritableOutputIsAnError) {
  EXPECT_EQ(run({"-o", path("no/such/dir/a.csv"), "--seconds", "0.1"}), imufuse::tools::kExitCantCreate);
}

namespace {

std::string stderr_of(const std::vector<std::string>& args, int* status) {
  ::testing::internal::CaptureStderr();
  std::vector<std::string> full = {"simulate"};
  full.insert(full.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : full) argv.push_back(a.data());
  argv.push_back(nullptr);
  *status = cmd_simulate(static_cast<int>(full.size()), argv.data());
  return ::testing::internal::GetCapturedStderr();
}

}  // namespace

// --seconds 1e12 used to write until the disk was full.
TEST_F(SimulateTool, AnOutputAboveTenGiBIsRefusedWithItsEstimate) {
  int status = 0;
  std::string err = stderr_of({"-o", path("a.csv"), "--seconds", "1e12"}, &status);
  EXPECT_EQ(status, imufuse::tools::kExitUsage);
  EXPECT_EQ(err,
            "imufuse simulate: the output would be about 1.05e+08 GiB (200000000000000 samples); that is above "
            "the 10 GiB limit: check --seconds and --rate, or give --force to write it anyway\n");
  EXPECT_TRUE(fs::is_empty(dir_));
  // Just above the limit: 20 M rows of ~560 bytes.
  err = stderr_of({"-o", "-", "--seconds", "1e5"}, &status);
  EXPECT_EQ(status, imufuse::tools::kExitUsage);
  EXPECT_NE(err.find("about 10.4 GiB"), std::string::npos) << err;
}

TEST_F(SimulateTool, TheEstimateIsCloseToTheSizeWritten) {
  // Only a refusal prints the estimate: compare one with a minute written
  // for real (and --force, which changes nothing below the limit).
  ASSERT_EQ(run({"-o", path("a.csv"), "--seconds", "60", "--force"}), 0);
  int status = 0;
  const std::string err = stderr_of({"-o", path("b.csv"), "--seconds", "1.2e5"}, &status);
  ASSERT_EQ(status, imufuse::tools::kExitUsage);
  const double gib = std::stod(err.substr(err.find("about ") + 6));
  // 2000 times the rows of a.csv, each with up to 3 more digits of t.
  const double expect = 2000.0 * static_cast<double>(fs::file_size(path("a.csv"))) / (1ull << 30);
  EXPECT_NEAR(gib, expect, 0.02 * expect) << err;
}

TEST_F(SimulateTool, OptionsQuotedInMessagesAreEscaped) {
  int status = 0;
  const std::string err = stderr_of({"-o", path("a.csv"), "--profile", "\x1b[31mspin"}, &status);
  EXPECT_EQ(status, imufuse::tools::kExitUsage);
  EXPECT_EQ(err.rfind("imufuse simulate: bad --profile '\\x1b[31mspin': expected", 0), 0u) << err;
  EXPECT_EQ(stderr_of({"-o", path("a.csv"), "--fault", "0:\x1b[0m@1"}, &status).find('\x1b'), std::string::npos);
  EXPECT_EQ(stderr_of({"-o", path("a.csv"), "--\x1b[0m"}, &status).find('\x1b'), std::string::npos);
  EXPECT_TRUE(fs::is_empty(dir_));
}
