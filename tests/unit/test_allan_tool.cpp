// `imufuse allan` (SPEC §5) run in-process on temporary files: the output
// format, column and rate selection, the optional outputs, and the errors.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "commands.hpp"
#include "temp_dir.hpp"

namespace fs = std::filesystem;
using imufuse::tools::cmd_allan;

namespace {

class AllanTool : public ::testing::Test {
 protected:
  std::string path(const std::string& name) const { return tmp_.path(name); }
  void write(const std::string& name, const std::string& text) const {
    imufuse::test::write_file(path(name), text);
  }

  // Runs `imufuse allan ARGS...`, capturing stdout and stderr.
  int run(std::vector<std::string> args) {
    args.insert(args.begin(), "allan");
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    ::testing::internal::CaptureStdout();
    ::testing::internal::CaptureStderr();
    const int rc = cmd_allan(static_cast<int>(args.size()), argv.data());
    out_ = ::testing::internal::GetCapturedStdout();
    err_ = ::testing::internal::GetCapturedStderr();
    return rc;
  }

  // An error is one line on stderr, and leaves no output behind.
  void expect_one_line_error(int rc, const std::string& mentions) {
    EXPECT_NE(rc, 0);
    EXPECT_EQ(std::count(err_.begin(), err_.end(), '\n'), 1) << err_;
    EXPECT_EQ(err_.rfind("imufuse allan: ", 0), 0u) << err_;
    EXPECT_NE(err_.find(mentions), std::string::npos) << err_;
    EXPECT_FALSE(fs::exists(path("out.csv")));
    EXPECT_EQ(err_.find('\x1b'), std::string::npos) << "raw input bytes in the message";
  }

  // Every file in the scratch directory, outputs and temporaries alike.
  std::vector<std::string> files() const {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(tmp_.dir())) names.push_back(e.path().filename().string());
    std::sort(names.begin(), names.end());
    return names;
  }

  imufuse::test::TempDir tmp_;
  std::string out_, err_;
};

std::vector<double> white(std::size_t n, double sd, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0, sd);
  std::vector<double> v(n);
  for (auto& x : v) x = g(rng);
  return v;
}

// A CSV with the given columns (all the same length), %.17g so nothing rounds.
std::string csv(const std::vector<std::pair<std::string, std::vector<double>>>& cols) {
  std::string s;
  for (std::size_t c = 0; c < cols.size(); ++c) s += (c ? "," : "") + cols[c].first;
  s += "\n";
  char buf[40];
  for (std::size_t r = 0; r < cols[0].second.size(); ++r) {
    for (std::size_t c = 0; c < cols.size(); ++c) {
      std::snprintf(buf, sizeof buf, "%.17g", cols[c].second[r]);
      s += (c ? "," : "") + std::string(buf);
    }
    s += "\n";
  }
  return s;
}

std::vector<double> times(std::size_t n, double fs) {
  std::vector<double> t(n);
  for (std::size_t i = 0; i < n; ++i) t[i] = static_cast<double>(i) / fs;
  return t;
}

struct Row {
  std::string column;
  double tau;
  std::size_t m, terms;
  double adev;
};

std::vector<Row> read_adev(const std::string& file, std::string* header = nullptr) {
  std::ifstream in(file);
  std::string line;
  std::getline(in, line);
  if (header) *header = line;
  std::vector<Row> rows;
  while (std::getline(in, line)) {
    std::stringstream s(line);
    Row r;
    std::string cell;
    std::getline(s, r.column, ',');
    std::getline(s, cell, ','), r.tau = std::stod(cell);
    std::getline(s, cell, ','), r.m = std::stoul(cell);
    std::getline(s, cell, ','), r.terms = std::stoul(cell);
    std::getline(s, cell, ','), r.adev = std::stod(cell);
    rows.push_back(r);
  }
  return rows;
}

std::vector<Row> rows_of(const std::vector<Row>& rows, const std::string& column) {
  std::vector<Row> out;
  for (const auto& r : rows)
    if (r.column == column) out.push_back(r);
  return out;
}

// Allan deviation straight from the definition (cluster means).
double direct_adev(const std::vector<double>& y, std::size_t m) {
  const std::size_t terms = y.size() - 2 * m + 1;
  long double sum = 0;
  for (std::size_t k = 0; k < terms; ++k) {
    long double a = 0, b = 0;
    for (std::size_t j = 0; j < m; ++j) a += y[k + j], b += y[k + m + j];
    sum += (b - a) * (b - a) / (static_cast<long double>(m) * m);
  }
  return static_cast<double>(std::sqrt(sum / (2.0L * terms)));
}

// "key: value  # comment" lines of a small YAML file.
std::map<std::string, std::string> read_yaml(const std::string& file) {
  std::map<std::string, std::string> kv;
  std::ifstream in(file);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    const auto colon = line.find(':');
    std::string value = line.substr(colon + 1);
    value = value.substr(0, value.find('#'));
    value.erase(0, value.find_first_not_of(' '));
    value.erase(value.find_last_not_of(' ') + 1);
    kv[line.substr(0, colon)] = value;
  }
  return kv;
}

}  // namespace

TEST_F(AllanTool, LongFormatForTheDefaultColumns) {
  const std::size_t n = 500;
  const auto gx = white(n, 0.01, 1), gy = white(n, 0.02, 2);
  write("in.csv", csv({{"t", times(n, 200)}, {"gyro_x", gx}, {"gyro_y", gy},
                       {"used", std::vector<double>(n, 15)}, {"true_gyro_x", std::vector<double>(n, 0)}}));
  ASSERT_EQ(run({"-i", path("in.csv"), "-o", path("out.csv")}), 0) << err_;
  std::string header;
  const auto rows = read_adev(path("out.csv"), &header);
  EXPECT_EQ(header, "column,tau_s,m,terms,adev");
  // t, used and true_* are not analysed by default.
  for (const auto& r : rows) EXPECT_TRUE(r.column == "gyro_x" || r.column == "gyro_y") << r.column;
  for (const auto& [name, y] : {std::pair{"gyro_x", gx}, std::pair{"gyro_y", gy}}) {
    const auto col = rows_of(rows, name);
    // Octave grid up to floor((N-1)/2) = 249: 1, 2, ..., 128.
    ASSERT_EQ(col.size(), 8u) << name;
    for (std::size_t i = 0; i < col.size(); ++i) {
      const std::size_t m = std::size_t{1} << i;
      EXPECT_EQ(col[i].m, m);
      EXPECT_EQ(col[i].terms, n - 2 * m + 1);
      EXPECT_NEAR(col[i].tau, m / 200.0, 1e-15);  // rate from t
      const double ref = direct_adev(y, m);
      EXPECT_NEAR(col[i].adev, ref, 1e-12 * ref) << name << " m " << m;
    }
  }
  // The table names each column and says the units.
  EXPECT_NE(out_.find("gyro_x"), std::string::npos);
  EXPECT_NE(out_.find("gyro_y"), std::string::npos);
  EXPECT_NE(out_.find("per sqrt(Hz)"), std::string::npos);
  EXPECT_EQ(out_.find("true_gyro_x"), std::string::npos);
}

// The columns are analysed in parallel and come out in the order asked, each
// with its own curve; a blank line and CRLF line ends change nothing.
TEST_F(AllanTool, ManyColumnsComeOutInOrderWithTheirOwnCurves) {
  const std::size_t n = 3000;
  std::vector<std::pair<std::string, std::vector<double>>> cols = {{"t", times(n, 100)}};
  for (int c = 0; c < 7; ++c) cols.push_back({"c" + std::to_string(c), white(n, 0.1 * (c + 1), 70 + c)});
  std::string text = csv(cols);
  for (std::size_t at = 0; (at = text.find('\n', at)) != std::string::npos; at += 2) text.replace(at, 1, "\r\n");
  text.insert(text.find("\r\n") + 2, "\r\n");
  write("in.csv", text);
  ASSERT_EQ(run({"-i", path("in.csv"), "-o", path("out.csv"), "--columns", "c6,c0,c3,c1,c5,c2,c4"}), 0) << err_;
  const auto rows = read_adev(path("out.csv"));
  const int order[] = {6, 0, 3, 1, 5, 2, 4};
  ASSERT_EQ(rows.size(), 7u * 11);  // m = 1 .. 1024 for each
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const int c = order[i / 11];
    ASSERT_EQ(rows[i].column, "c" + std::to_string(c));
    EXPECT_NEAR(rows[i].tau, rows[i].m / 100.0, 1e-15);
    const double ref = direct_adev(cols[c + 1].second, rows[i].m);
    EXPECT_NEAR(rows[i].adev, ref, 1e-12 * ref) << rows[i].column << " m " << rows[i].m;
  }
}

TEST_F(AllanTool, ColumnsOptionSelectsInOrder) {
  const std::size_t n = 100;
  write("in.csv", csv({{"t", times(n, 10)}, {"a", white(n, 1, 3)}, {"b", white(n, 1, 4)},
                       {"true_c", white(n, 1, 5)}}));
  ASSERT_EQ(run({"-i", path("in.csv"), "-o", path("out.csv"), "--columns", "true_c, a"}), 0) << err_;
  const auto rows = read_adev(path("out.csv"));
  ASSERT_FALSE(rows.empty());
  EXPECT_EQ(rows.front().column, "true_c");
  EXPECT_EQ(rows.back().column, "a");
  EXPECT_TRUE(rows_of(rows, "b").empty());
}

TEST_F(AllanTool, RateOptionOverridesT) {
  const std::size_t n = 64;
  write("in.csv", csv({{"t", times(n, 10)}, {"a", white(n, 1, 6)}}));
  ASSERT_EQ(run({"-i", path("in.csv"), "-o", path("out.csv"), "--rate", "50"}), 0) << err_;
  for (const auto& r : read_adev(path("out.csv"))) EXPECT_NEAR(r.tau, r.m / 50.0, 1e-15);
}

TEST_F(AllanTool, HeaderlessColumnsDefaultToOneHertz) {
  const auto y1 = white(40, 1, 7), y2 = white(40, 3, 8);
  std::string text = "\n";  // a leading blank line is fine
  char buf[80];
  for (std::size_t i = 0; i < y1.size(); ++i) {
    std::snprintf(buf, sizeof buf, "  %.17g\t%.17g\n", y1[i], y2[i]);
    text += buf;
  }
  write("in.txt", text);
  ASSERT_EQ(run({"-i", path("in.txt"), "-o", path("out.csv"), "--taus", "all"}), 0) << err_;
  const auto rows = read_adev(path("out.csv"));
  const auto c1 = rows_of(rows, "col1"), c2 = rows_of(rows, "col2");
  ASSERT_EQ(c1.size(), 19u);  // every m up to floor(39/2)
  ASSERT_EQ(c2.size(), 19u);
  for (std::size_t i = 0; i < c1.size(); ++i) {
    EXPECT_EQ(c1[i].m, i + 1);
    EXPECT_DOUBLE_EQ(c1[i].tau, static_cast<double>(i + 1));
    EXPECT_NEAR(c2[i].adev, direct_adev(y2, i + 1), 1e-12 * c2[i].adev);
  }
  ASSERT_EQ(run({"-i", path("in.txt"), "-o", path("out.csv"), "--rate", "4", "--taus", "decade"}), 0);
  const auto dec = rows_of(read_adev(path("out.csv")), "col1");
  const std::size_t want[] = {1, 2, 4, 10};  // 20 > floor(39/2)
  ASSERT_EQ(dec.size(), std::size(want));
  for (std::size_t i = 0; i < dec.size(); ++i) {
    EXPECT_EQ(dec[i].m, want[i]);
    EXPECT_DOUBLE_EQ(dec[i].tau, want[i] / 4.0);
  }
}

TEST_F(AllanTool, DecadeGrid) {
  const std::size_t n = 250;  // m <= 124: 1 2 4 10 20 40 100, as Stable32 and allantools
  write("in.csv", csv({{"a", white(n, 1, 9)}}));
  ASSERT_EQ(run({"-i", path("in.csv"), "-o", path("out.csv"), "--taus", "decade", "--rate", "4"}), 0) << err_;
  const auto rows = read_adev(path("out.csv"));
  const std::size_t want[] = {1, 2, 4, 10, 20, 40, 100};
  ASSERT_EQ(rows.size(), std::size(want));
  for (std::size_t i = 0; i < rows.size(); ++i) {
    EXPECT_EQ(rows[i].m, want[i]);
    EXPECT_DOUBLE_EQ(rows[i].tau, want[i] / 4.0);
  }
}

TEST_F(AllanTool, PrintsTheFittedNoiseDensity) {
  const double fs = 100, N = 2e-4;
  const std::size_t n = 100'000;
  write("in.csv", csv({{"t", times(n, fs)}, {"gyro_z", white(n, N * std::sqrt(fs), 10)}}));
  ASSERT_EQ(run({"-i", path("in.csv"), "-o", path("out.csv")}), 0) << err_;
  // "gyro_z  <N>  ..." on its own line.
  const auto at = out_.find("\ngyro_z");
  ASSERT_NE(at, std::string::npos) << out_;
  const double printed = std::stod(out_.substr(at + 7));
  EXPECT_NEAR(printed, N, 0.05 * N) << out_;
}

TEST_F(AllanTool, CovarianceRecoversASharedWhiteComponent) {
  const double fs = 100, Nc = 3e-3, N1 = 1e-3, N2 = 2e-3;
  const std::size_t n = 100'000;
  const auto c = white(n, Nc * std::sqrt(fs), 11), e1 = white(n, N1 * std::sqrt(fs), 12),
             e2 = white(n, N2 * std::sqrt(fs), 13);
  std::vector<double> a(n), b(n);
  for (std::size_t i = 0; i < n; ++i) a[i] = c[i] + e1[i], b[i] = 1 + c[i] + e2[i];
  write("in.csv", csv({{"t", times(n, fs)}, {"a", a}, {"b", b}}));
  ASSERT_EQ(run({"-i", path("in.csv"), "-o", path("out.csv"), "--covariance", path("R.csv")}), 0) << err_;
  std::ifstream in(path("R.csv"));
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "column,a,b");
  double r[2][2];
  for (int i = 0; i < 2; ++i) {
    std::getline(in, line);
    std::stringstream s(line);
    std::string cell;
    std::getline(s, cell, ',');
    EXPECT_EQ(cell, i == 0 ? "a" : "b");
    for (int j = 0; j < 2; ++j) std::getline(s, cell, ','), r[i][j] = std::stod(cell);
  }
  EXPECT_EQ(r[0][1], r[1][0]);
  EXPECT_NEAR(r[0][1], Nc * Nc, 0.08 * Nc * Nc);
  EXPECT_NEAR(r[0][0], Nc * Nc + N1 * N1, 0.08 * (Nc * Nc + N1 * N1));
  EXPECT_NEAR(r[1][1], Nc * Nc + N2 * N2, 0.08 * (Nc * Nc + N2 * N2));
}

TEST_F(AllanTool, KalibrYamlTakesTheWorstAxis) {
  const double fs = 200;
  const std::size_t n = 60'000;
  const double gyro_n[] = {1.5e-4, 3e-4, 2e-4}, accel_n[] = {2e-3, 1e-3, 1.5e-3};
  std::vector<std::pair<std::string, std::vector<double>>> cols = {{"t", times(n, fs)}};
  const char* axes[] = {"x", "y", "z"};
  for (int i = 0; i < 3; ++i)
    cols.push_back({std::string("gyro_") + axes[i], white(n, gyro_n[i] * std::sqrt(fs), 20 + i)});
  for (int i = 0; i < 3; ++i)
    cols.push_back({std::string("accel_") + axes[i], white(n, accel_n[i] * std::sqrt(fs), 30 + i)});
  write("in.csv", csv(cols));
  ASSERT_EQ(run({"-i", path("in.csv"), "-o", path("out.csv"), "--kalibr", path("imu.yaml")}), 0) << err_;
  auto kv = read_yaml(path("imu.yaml"));
  for (const char* key : {"rostopic", "update_rate", "accelerometer_noise_density", "accelerometer_random_walk",
                          "gyroscope_noise_density", "gyroscope_random_walk"})
    EXPECT_EQ(kv.count(key), 1u) << key;
  EXPECT_NEAR(std::stod(kv["update_rate"]), fs, 1e-6);
  EXPECT_NEAR(std::stod(kv["gyroscope_noise_density"]), 3e-4, 0.06 * 3e-4);
  EXPECT_NEAR(std::stod(kv["accelerometer_noise_density"]), 2e-3, 0.06 * 2e-3);
  // Pure white noise has no +1/2 region: the random walks are bounds, and say so.
  EXPECT_NE(imufuse::test::read_file(path("imu.yaml")).find("UPPER BOUND"), std::string::npos);
  EXPECT_GT(std::stod(kv["gyroscope_random_walk"]), 0);
}

TEST_F(AllanTool, PlotsSvgAndPng) {
  const std::size_t n = 2000;
  write("in.csv", csv({{"t", times(n, 100)}, {"gyro_x", white(n, 0.01, 40)}, {"accel_x", white(n, 0.1, 41)}}));
  ASSERT_EQ(run({"-i", path("in.csv"), "-o", path("out.csv"), "--plot", path("p.svg")}), 0) << err_;
  EXPECT_NE(imufuse::test::read_file(path("p.svg")).substr(0, 300).find("<svg"), std::string::npos);
  ASSERT_EQ(run({"-i", path("in.csv"), "-o", path("out.csv"), "--plot", path("p.PNG")}), 0) << err_;
  EXPECT_EQ(imufuse::test::read_file(path("p.PNG")).substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
}

// ---- errors: one line on stderr, non-zero status, no output -----------------

TEST_F(AllanTool, MissingColumn) {
  write("in.csv", csv({{"t", times(10, 1)}, {"a", white(10, 1, 50)}}));
  expect_one_line_error(run({"-i", path("in.csv"), "-o", path("out.csv"), "--columns", "a,zz"}), "zz");
}

TEST_F(AllanTool, NaNAndNonNumericCells) {
  write("nan.csv", "t,a\n0,1\n1,nan\n2,3\n3,4\n");
  expect_one_line_error(run({"-i", path("nan.csv"), "-o", path("out.csv")}), "nan");
  write("word.csv", "t,a\n0,1\n1,2\n2,abc\n3,4\n");
  expect_one_line_error(run({"-i", path("word.csv"), "-o", path("out.csv")}), "abc");
}

TEST_F(AllanTool, EmptyCellInASelectedColumnOnly) {
  write("in.csv", "t,a,b\n0,1,1\n1,2,\n2,3,2\n3,4,5\n4,1,2\n");
  expect_one_line_error(run({"-i", path("in.csv"), "-o", path("out.csv")}), "'b' has an empty cell in data row 2");
  // A gap in a column that is not analysed does not matter.
  EXPECT_EQ(run({"-i", path("in.csv"), "-o", path("out.csv"), "--columns", "a"}), 0) << err_;
}

TEST_F(AllanTool, TooFewSamples) {
  write("in.csv", "t,a\n0,1\n1,2\n");
  expect_one_line_error(run({"-i", path("in.csv"), "-o", path("out.csv")}), "2 samples");
}

TEST_F(AllanTool, BadOptions) {
  write("in.csv", csv({{"t", times(10, 1)}, {"a", white(10, 1, 51)}}));
  const std::string in = path("in.csv"), out = path("out.csv");
  expect_one_line_error(run({"-i", in, "-o", out, "--frobnicate"}), "frobnicate");
  expect_one_line_error(run({"-i", in, "-o", out, "--taus", "hourly"}), "hourly");
  expect_one_line_error(run({"-i", in, "-o", out, "--rate", "0"}), "--rate");
  expect_one_line_error(run({"-i", in, "-o", out, "--rate", "fast"}), "fast");
  expect_one_line_error(run({"-i", in, "-o", out, "--plot", path("p.pdf")}), "p.pdf");
  expect_one_line_error(run({"-i", in}), "output");
  expect_one_line_error(run({"-i", in, "-o", out, "stray"}), "positional");
  expect_one_line_error(run({"-i", in, "-o", out, "--kalibr", path("k.yaml")}), "gyro_x");
  EXPECT_FALSE(fs::exists(path("k.yaml")));
}

TEST_F(AllanTool, UnreadableInputAndUnwritableOutput) {
  expect_one_line_error(run({"-i", path("absent.csv"), "-o", path("out.csv")}), "absent.csv");
  EXPECT_EQ(run({"-i", path("absent.csv"), "-o", path("out.csv")}), imufuse::tools::kExitNoInput);
  write("in.csv", csv({{"a", white(10, 1, 52)}}));
  const int rc = run({"-i", path("in.csv"), "-o", path("no/such/dir/out.csv")});
  EXPECT_EQ(rc, imufuse::tools::kExitCantCreate);
  EXPECT_NE(err_.find("no/such/dir"), std::string::npos);
}

TEST_F(AllanTool, TimeThatDoesNotIncrease) {
  write("in.csv", "t,a\n0,1\n0.1,2\n0.1,3\n0.3,4\n");
  expect_one_line_error(run({"-i", path("in.csv"), "-o", path("out.csv")}), "t does not increase");
}

TEST_F(AllanTool, Help) {
  EXPECT_EQ(run({"--help"}), 0);
  EXPECT_NE(out_.find("--covariance"), std::string::npos);
  EXPECT_NE(out_.find("--kalibr"), std::string::npos);
}

// ---- hostile input and output that cannot be written --------------------------

// One line of a million numbers used to take minutes (the cost grew with the
// square of the width); now it is refused as soon as the line is read.
TEST_F(AllanTool, OneLineOfAMillionNumbersIsRefusedAtTheColumnLimit) {
  std::string line;
  line.reserve(2'000'000);
  for (int i = 0; i < 1'000'000; ++i) line += i ? " 1" : "1";
  write("wide.txt", line + "\n" + line + "\n" + line + "\n");
  const int rc = run({"-i", path("wide.txt"), "-o", path("out.csv")});
  expect_one_line_error(rc, "more than 4096 columns");
  EXPECT_EQ(rc, imufuse::tools::kExitData);
  // A header as wide, the same.
  std::string header;
  for (int i = 0; i < 1'000'000; ++i) header += (i ? ",c" : "c") + std::to_string(i);
  write("wide.csv", header + "\n");
  expect_one_line_error(run({"-i", path("wide.csv"), "-o", path("out.csv"), "--columns", "c7"}),
                        "more than 4096 columns");
}

TEST_F(AllanTool, AColumnGivenTwiceIsRefusedNamingIt) {
  write("in.csv", csv({{"t", times(20, 1)}, {"a", white(20, 1, 60)}, {"b", white(20, 1, 61)}}));
  expect_one_line_error(run({"-i", path("in.csv"), "-o", path("out.csv"), "--columns", "a,b,a"}),
                        "--columns: column 'a' is given twice");
  EXPECT_EQ(run({"-i", path("in.csv"), "-o", path("out.csv"), "--columns", "a,a"}), imufuse::tools::kExitUsage);
}

// The case: the plot cannot be written, so no file at all is.
TEST_F(AllanTool, AnOutputThatCannotBeWrittenLeavesNoneOfTheOthers) {
  write("in.csv", csv({{"t", times(2000, 100)}, {"a", white(2000, 1, 62)}, {"b", white(2000, 1, 63)}}));
  expect_one_line_error(run({"-i", path("in.csv"), "-o", path("out.csv"), "--plot", "/nonexistent/p.png"}),
                        "/nonexistent/p.png");
  EXPECT_EQ(files(), std::vector<std::string>{"in.csv"});
  // A write that fails at the end (a full disk): the others go too.
  expect_one_line_error(run({"-i", path("in.csv"), "-o", path("out.csv"), "--plot", path("p.svg"),
                             "--covariance", "/dev/full"}),
                        "/dev/full");
  EXPECT_EQ(files(), std::vector<std::string>{"in.csv"});
  // And all of them when all can be written.
  ASSERT_EQ(run({"-i", path("in.csv"), "-o", path("out.csv"), "--plot", path("p.svg"), "--covariance",
                 path("R.csv")}),
            0)
      << err_;
  EXPECT_EQ(files(), (std::vector<std::string>{"R.csv", "in.csv", "out.csv", "p.svg"}));
  // /dev/null stays what it is: a target that is not a regular file is written in place.
  ASSERT_EQ(run({"-i", path("in.csv"), "-o", "/dev/null", "--plot", path("q.svg")}), 0) << err_;
  EXPECT_TRUE(fs::is_character_file("/dev/null"));
  EXPECT_TRUE(fs::exists(path("q.svg")));
}

TEST_F(AllanTool, ControlBytesFromTheInputAreEscapedInMessages) {
  write("esc.csv", "t,\x1b[2Jbad\n0,1\n1,\x1b]0;title\x07\n");
  expect_one_line_error(run({"-i", path("esc.csv"), "-o", path("out.csv")}), "'\\x1b]0;title\\x07'");
  expect_one_line_error(run({"-i", path("esc.csv"), "-o", path("out.csv"), "--columns", "\x1b[5m"}),
                        "no column '\\x1b[5m' (columns: t,\\x1b[2Jbad)");
  expect_one_line_error(run({"-i", path("esc.csv"), "-o", path("out.csv"), "--taus", "\x1b[1m"}),
                        "not '\\x1b[1m'");
}
