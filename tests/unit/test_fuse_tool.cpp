#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "commands.hpp"
#include "csv.hpp"
#include "temp_dir.hpp"

using imufuse::test::run_command;
using imufuse::test::TempDir;
using imufuse::tools::cmd_fuse;

namespace {

// A static 4-sensor recording: gyro around 0.1 rad/s, accel around g on z.
std::string make_raw(int rows, bool with_accel, unsigned seed = 3) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g;
  std::ostringstream s;
  s.precision(17);
  s << "t";
  for (int i = 0; i < 4; ++i) {
    s << ",gyro" << i << "_x,gyro" << i << "_y,gyro" << i << "_z";
    if (with_accel) s << ",accel" << i << "_x,accel" << i << "_y,accel" << i << "_z";
  }
  s << ",true_gyro_x\n";
  for (int k = 0; k < rows; ++k) {
    s << k / 200.0;
    for (int i = 0; i < 4; ++i) {
      const double sg = 2.7e-3 * (1 + i);
      s << "," << 0.1 + sg * g(rng) << "," << sg * g(rng) << "," << sg * g(rng);
      if (with_accel) s << "," << 0.07 * g(rng) << "," << 0.07 * g(rng) << "," << 9.8 + 0.07 * g(rng);
    }
    s << ",0.1\n";
  }
  return s.str();
}

imufuse::codec::NumericTable load(const std::string& path) {
  std::ifstream in(path);
  imufuse::codec::NumericTable t;
  std::string err;
  EXPECT_TRUE(imufuse::codec::load_numeric_table(in, path, {}, t, &err)) << err;
  return t;
}

int column(const imufuse::codec::NumericTable& t, const std::string& name) {
  for (std::size_t i = 0; i < t.names.size(); ++i)
    if (t.names[i] == name) return static_cast<int>(i);
  return -1;
}

}  // namespace

TEST(FuseTool, AverageIsThePlainMeanAndColumnsFollowTheInput) {
  TempDir d;
  const std::string raw = d.path("raw.csv"), out = d.path("fused.csv");
  imufuse::test::write_file(raw, make_raw(500, false));
  ASSERT_EQ(run_command(cmd_fuse, {"fuse", "-i", raw, "-o", out, "--rate", "200", "--method", "average",
                                   "--gyro-noise-density", "1e-4"}),
            0);
  auto f = load(out);
  EXPECT_EQ(f.names, (std::vector<std::string>{"t", "gyro_x", "gyro_y", "gyro_z", "used", "true_gyro_x"}));
  auto r = load(raw);
  ASSERT_EQ(f.columns[0].size(), 500u);
  for (std::size_t k = 0; k < 500; ++k) {
    double mean = 0;
    for (int i = 0; i < 4; ++i) mean += r.columns[static_cast<std::size_t>(column(r, "gyro" + std::to_string(i) + "_y"))][k];
    EXPECT_NEAR(f.columns[2][k], mean / 4, 1e-15);
    EXPECT_EQ(f.columns[4][k], 15.0);
    EXPECT_EQ(f.columns[0][k], r.columns[0][k]);
  }
}

TEST(FuseTool, EmptyCellIsAMissingMeasurement) {
  TempDir d;
  const std::string raw = d.path("raw.csv"), out = d.path("fused.csv");
  imufuse::test::write_file(raw, "t,gyro0_x,gyro1_x\n0,1.0,3.0\n0.005,,5.0\n0.01,2.0,\n");
  ASSERT_EQ(run_command(cmd_fuse, {"fuse", "-i", raw, "-o", out, "--rate", "200", "--method", "average",
                                   "--gyro-noise-density", "1e-4"}),
            0);
  auto f = load(out);
  EXPECT_EQ(f.names, (std::vector<std::string>{"t", "gyro_x", "used"}));
  EXPECT_EQ(f.columns[1], (std::vector<double>{2.0, 5.0, 2.0}));
  EXPECT_EQ(f.columns[2], (std::vector<double>{3, 2, 1}));
}

TEST(FuseTool, KfWeighsTheQuietSensorsMore) {
  TempDir d;
  const std::string raw = d.path("raw.csv"), kf = d.path("kf.csv"), avg = d.path("avg.csv");
  imufuse::test::write_file(raw, make_raw(20000, true));
  const std::string nd = "1.9e-4,3.8e-4,5.7e-4,7.6e-4";  // 2.7e-3 (1+i) per sample at 200 Hz
  ASSERT_EQ(run_command(cmd_fuse, {"fuse", "-i", raw, "-o", kf, "--rate", "200", "--gyro-noise-density", nd,
                                   "--accel-noise-density", "5e-3", "--gyro-bandwidth", "5"}),
            0);
  ASSERT_EQ(run_command(cmd_fuse, {"fuse", "-i", raw, "-o", avg, "--rate", "200", "--gyro-noise-density", nd,
                                   "--accel-noise-density", "5e-3", "--gyro-bandwidth", "5", "--method",
                                   "average-lowpass"}),
            0);
  auto a = load(kf), b = load(avg);
  auto var = [](const std::vector<double>& x) {
    double m = 0, v = 0;
    for (std::size_t k = 1000; k < x.size(); ++k) m += x[k];
    m /= static_cast<double>(x.size() - 1000);
    for (std::size_t k = 1000; k < x.size(); ++k) v += (x[k] - m) * (x[k] - m);
    return v / static_cast<double>(x.size() - 1000);
  };
  // Variance ratio of inverse-variance vs equal weights for sigmas 1,2,3,4:
  // mean: (1+4+9+16)/16 = 1.875; GLS: 1/(1+1/4+1/9+1/16) = 0.7080 -> 2.648x.
  const double ratio = var(b.columns[1]) / var(a.columns[1]);
  EXPECT_NEAR(ratio, 2.648, 0.15);
}

TEST(FuseTool, EstimatesNoiseWhenNoneGiven) {
  TempDir d;
  const std::string raw = d.path("raw.csv"), out = d.path("fused.csv");
  imufuse::test::write_file(raw, make_raw(3000, true));
  ASSERT_EQ(run_command(cmd_fuse, {"fuse", "-i", raw, "-o", out, "--rate", "200"}), 0);
  EXPECT_EQ(load(out).columns[0].size(), 3000u);
}

TEST(FuseTool, BadInputFailsWithoutLeavingOutput) {
  TempDir d;
  const std::string raw = d.path("raw.csv"), out = d.path("fused.csv");
  imufuse::test::write_file(raw, "t,gyro0_x\n0,1\n0.005,abc\n");
  EXPECT_EQ(run_command(cmd_fuse, {"fuse", "-i", raw, "-o", out, "--rate", "200", "--gyro-noise-density", "1e-4"}),
            imufuse::tools::kExitData);
  EXPECT_FALSE(std::filesystem::exists(out));
  imufuse::test::write_file(raw, "t,gyro0_x\n0,nan\n");
  EXPECT_EQ(run_command(cmd_fuse, {"fuse", "-i", raw, "-o", out, "--rate", "200", "--gyro-noise-density", "1e-4"}),
            imufuse::tools::kExitData);
  imufuse::test::write_file(raw, "t,foo\n0,1\n");
  EXPECT_EQ(run_command(cmd_fuse, {"fuse", "-i", raw, "-o", out, "--rate", "200"}), imufuse::tools::kExitData);
  EXPECT_EQ(run_command(cmd_fuse, {"fuse", "-i", d.path("absent.csv"), "-o", out, "--rate", "200"}),
            imufuse::tools::kExitNoInput);
}

TEST(FuseTool, BadOptionsAreUsageErrors) {
  TempDir d;
  const std::string raw = d.path("raw.csv"), out = d.path("fused.csv");
  imufuse::test::write_file(raw, make_raw(100, false));
  using imufuse::tools::kExitUsage;
  EXPECT_EQ(run_command(cmd_fuse, {"fuse", "-i", raw, "-o", out}), kExitUsage);  // no --rate
  EXPECT_EQ(run_command(cmd_fuse, {"fuse", "-i", raw, "-o", out, "--rate", "200", "--bogus"}), kExitUsage);
  EXPECT_EQ(run_command(cmd_fuse, {"fuse", "-i", raw, "-o", out, "--rate", "200", "--method", "median"}), kExitUsage);
  EXPECT_EQ(run_command(cmd_fuse, {"fuse", "-i", raw, "-o", out, "--rate", "200", "--gyro-bandwidth", "5",
                                   "--gyro-process-noise", "1"}),
            kExitUsage);
  EXPECT_EQ(run_command(cmd_fuse, {"fuse", "-i", raw, "-o", out, "--rate", "200", "--gyro-noise-density", "1,2"}),
            kExitUsage);  // 2 values for 4 sensors
  EXPECT_EQ(run_command(cmd_fuse, {"fuse", "-i", raw, "-o", out, "--rate", "200", "--gyro-bandwidth", "150",
                                   "--gyro-noise-density", "1e-4"}),
            kExitUsage);  // above Nyquist
  EXPECT_EQ(run_command(cmd_fuse, {"fuse", "--help"}), 0);
}

TEST(FuseTool, ConfigErrorsExit78) {
  TempDir d;
  const std::string raw = d.path("raw.csv"), out = d.path("fused.csv"), conf = d.path("c.conf");
  imufuse::test::write_file(raw, make_raw(100, false));
  imufuse::test::write_file(conf, "[fusion]\ngyro_bandwith = 5\n");
  EXPECT_EQ(run_command(cmd_fuse, {"fuse", "-i", raw, "-o", out, "--rate", "200", "--config", conf}),
            imufuse::tools::kExitConfig);
  imufuse::test::write_file(conf, "[[sensor]]\ngyroscope_noise_density = 1e-4\n");  // 1 sensor, file has 4
  EXPECT_EQ(run_command(cmd_fuse, {"fuse", "-i", raw, "-o", out, "--rate", "200", "--config", conf}),
            imufuse::tools::kExitConfig);
}

// ---- bad input: what the error says, and that no output is left ----------------

namespace {

struct Outcome {
  int status;
  std::string err;
};

// Runs `imufuse fuse ARGS...` with stderr captured.
Outcome fuse(std::initializer_list<std::string> args) {
  ::testing::internal::CaptureStderr();
  const int rc = run_command(cmd_fuse, args);
  return {rc, ::testing::internal::GetCapturedStderr()};
}

// The scratch directory holds only the input: no output, no temporary file.
void expect_only_input(const TempDir& d) {
  std::vector<std::string> names;
  for (const auto& e : std::filesystem::directory_iterator(d.dir())) names.push_back(e.path().filename().string());
  EXPECT_EQ(names, std::vector<std::string>{"raw.csv"});
}

}  // namespace

TEST(FuseTool, AHeaderWithNoRowsSaysThereAreNoSamples) {
  TempDir d;
  const std::string raw = d.path("raw.csv"), out = d.path("fused.csv");
  imufuse::test::write_file(raw, "t,gyro0_x,gyro1_x\n");
  const Outcome r = fuse({"fuse", "-i", raw, "-o", out, "--rate", "200"});
  EXPECT_EQ(r.status, imufuse::tools::kExitData);
  EXPECT_EQ(r.err, "imufuse fuse: " + raw + ": no samples (a header and no data rows)\n");
  expect_only_input(d);
}

TEST(FuseTool, AnEmptyTCellIsAnErrorNamingLineAndColumn) {
  TempDir d;
  const std::string raw = d.path("raw.csv"), out = d.path("fused.csv");
  imufuse::test::write_file(raw, "gyro0_x,t\n1,0\n2,0.005\n3,\n4,0.015\n");
  const Outcome r = fuse({"fuse", "-i", raw, "-o", out, "--rate", "200", "--gyro-noise-density", "1e-4"});
  EXPECT_EQ(r.status, imufuse::tools::kExitData);
  EXPECT_EQ(r.err, "imufuse fuse: " + raw + ":4:2 (t): empty t cell (every row needs its time)\n");
  expect_only_input(d);
}

TEST(FuseTool, ATimeThatDoesNotIncreaseIsAnErrorNamingTheLine) {
  TempDir d;
  const std::string raw = d.path("raw.csv"), out = d.path("fused.csv");
  imufuse::test::write_file(raw, "t,gyro0_x\n0,1\n0.005,2\n0.01,3\n0.005,4\n");
  Outcome r = fuse({"fuse", "-i", raw, "-o", out, "--rate", "200", "--gyro-noise-density", "1e-4"});
  EXPECT_EQ(r.status, imufuse::tools::kExitData);
  EXPECT_EQ(r.err, "imufuse fuse: " + raw + ":5: t does not increase (0.005 after 0.01)\n");
  expect_only_input(d);
  // The same t twice, past the rows read ahead for the noise estimate: the
  // output written so far goes as well.
  std::string text = make_raw(12100, false);
  text += "60.495,0,0,0,0,0,0,0,0,0,0,0,0,0\n";  // row 12101 repeats the t of row 12100
  imufuse::test::write_file(raw, text);
  r = fuse({"fuse", "-i", raw, "-o", out, "--rate", "200", "--gyro-noise-density", "1e-4"});
  EXPECT_EQ(r.status, imufuse::tools::kExitData);
  EXPECT_NE(r.err.find(raw + ":12102: t does not increase"), std::string::npos) << r.err;
  expect_only_input(d);
}

TEST(FuseTool, ARateThatDisagreesWithTIsAnErrorGivingBoth) {
  TempDir d;
  const std::string raw = d.path("raw.csv"), out = d.path("fused.csv");
  std::string text = "t,gyro0_x\n";
  for (int k = 0; k < 300; ++k) text += std::to_string(k / 100.0) + "," + std::to_string(k % 7) + "\n";
  imufuse::test::write_file(raw, text);
  const Outcome r = fuse({"fuse", "-i", raw, "-o", out, "--rate", "200", "--gyro-noise-density", "1e-4"});
  EXPECT_EQ(r.status, imufuse::tools::kExitUsage);
  EXPECT_NE(r.err.find("--rate 200 Hz disagrees with t: its median spacing is 0.01 s, 100 Hz"), std::string::npos)
      << r.err;
  expect_only_input(d);
  // Within 1 %: accepted.
  EXPECT_EQ(fuse({"fuse", "-i", raw, "-o", out, "--rate", "100.9", "--gyro-noise-density", "1e-4"}).status, 0);
}

TEST(FuseTool, AMillionColumnHeaderIsRefusedAtTheLimit) {
  TempDir d;
  const std::string raw = d.path("raw.csv"), out = d.path("fused.csv");
  std::string header = "t";
  for (int i = 0; i < 1'000'000; ++i) header += ",gyro0_x" + std::to_string(i);
  imufuse::test::write_file(raw, header + "\n0,1\n");
  const Outcome r = fuse({"fuse", "-i", raw, "-o", out, "--rate", "200"});
  EXPECT_EQ(r.status, imufuse::tools::kExitData);
  EXPECT_EQ(r.err, "imufuse fuse: " + raw + ":1: more than 4096 columns (the most a row may have)\n");
  expect_only_input(d);
}

TEST(FuseTool, ControlBytesFromTheInputAreEscaped) {
  TempDir d;
  const std::string raw = d.path("raw.csv"), out = d.path("fused.csv");
  imufuse::test::write_file(raw, "t,gyro0_x\n0,1\n0.005,\x1b[2J\x1b[H\n");
  Outcome r = fuse({"fuse", "-i", raw, "-o", out, "--rate", "200", "--gyro-noise-density", "1e-4"});
  EXPECT_EQ(r.status, imufuse::tools::kExitData);
  EXPECT_EQ(r.err, "imufuse fuse: " + raw + ":3:2 (gyro0_x): not a number: '\\x1b[2J\\x1b[H'\n");
  imufuse::test::write_file(raw, "t,gyro0_x,\x1b[0m,\x1b[0m\n0,1,2,3\n");
  r = fuse({"fuse", "-i", raw, "-o", out, "--rate", "200"});
  EXPECT_EQ(r.err, "imufuse fuse: " + raw + ":1:4: duplicate column '\\x1b[0m' (also column 3)\n");
  r = fuse({"fuse", "-i", raw, "-o", out, "--rate", "200", "--method", "\x1b[5m"});
  EXPECT_EQ(r.err, "imufuse fuse: --method: '\\x1b[5m' is not kf, average or average-lowpass\n");
  expect_only_input(d);
}
