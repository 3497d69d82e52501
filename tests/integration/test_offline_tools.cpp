// simulate -> fuse -> allan through the real imufuse binary, and reproduce.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <thread>
#include <vector>

#include "daemon_process.hpp"
#include "temp_dir.hpp"

namespace fs = std::filesystem;
using imufuse::test::TempDir;
using namespace std::chrono_literals;

namespace {

// Runs a shell command, returns its exit status and stdout.
int run(const std::string& cmd, std::string* out = nullptr) {
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return -1;
  std::string text;
  char buf[4096];
  while (std::size_t n = fread(buf, 1, sizeof buf, p)) text.append(buf, n);
  const int status = pclose(p);
  if (out) *out = text;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// "gyro_x   8.715e-05 ..." rows of `imufuse allan`'s table: column -> N.
std::map<std::string, double> fitted_n(const std::string& table) {
  std::map<std::string, double> n;
  std::istringstream in(table);
  for (std::string line; std::getline(in, line);) {
    std::istringstream row(line);
    std::string name;
    double v = 0;
    if (row >> name >> v) n[name] = v;
  }
  return n;
}

// (sum 1/N_i^2)^-1/2 of the paper's Table 1, converted to SI.
double bound(std::initializer_list<double> n, double unit) {
  double info = 0;
  for (double v : n) info += 1 / (v * v * unit * unit);
  return 1 / std::sqrt(info);
}

constexpr double kDeg = 3.14159265358979323846 / 180;

// imufuse started with `args`, stdout and stderr to /dev/null, the stop
// signals at their default action (a test runner may start us with SIGINT
// ignored, which a child would inherit).
pid_t spawn(std::vector<std::string> args) {
  args.insert(args.begin(), IMUFUSE_BIN);
  const pid_t pid = ::fork();
  if (pid == 0) {
    for (int sig : {SIGINT, SIGTERM, SIGHUP}) ::signal(sig, SIG_DFL);
    const int null = ::open("/dev/null", O_RDWR);
    ::dup2(null, 0), ::dup2(null, 1), ::dup2(null, 2);
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    ::execv(argv[0], argv.data());
    _exit(127);
  }
  return pid;
}

// The exit status, or -signal; kills the child after `timeout`.
int finish(pid_t pid, std::chrono::milliseconds timeout = 30s) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  int status = 0;
  while (::waitpid(pid, &status, WNOHANG) != pid) {
    if (std::chrono::steady_clock::now() > deadline) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &status, 0);
      return -SIGKILL;
    }
    std::this_thread::sleep_for(2ms);
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : -WTERMSIG(status);
}

// Names in `dir`, and the size of everything in it.
std::vector<std::string> names_in(const fs::path& dir, std::uintmax_t* bytes = nullptr) {
  std::vector<std::string> names;
  if (bytes) *bytes = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    names.push_back(e.path().filename().string());
    std::error_code ec;
    const auto n = e.file_size(ec);
    if (bytes && !ec) *bytes += n;
  }
  std::sort(names.begin(), names.end());
  return names;
}

// Waits until something has been written into `dir`.
bool wait_for_output(const fs::path& dir, std::chrono::milliseconds timeout = 10s) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  for (std::uintmax_t bytes = 0; std::chrono::steady_clock::now() < deadline; std::this_thread::sleep_for(2ms)) {
    names_in(dir, &bytes);
    if (bytes > 0) return true;
  }
  return false;
}

}  // namespace

TEST(OfflineTools, SimulateFuseAllanReachesTheBound) {
  TempDir d;
  const std::string bin = IMUFUSE_BIN, raw = d.path("raw.csv"), fused = d.path("fused.csv");
  // The paper's two hours at 200 Hz: the Allan fit of N then scatters by
  // about 1 % per channel (seeds 1-3 gave 0.982-1.016 of the bound).
  ASSERT_EQ(run(bin + " simulate -o " + raw + " --seconds 7200 --seed 1 2>/dev/null"), 0);
  // No noise densities given: fuse estimates them from the data.
  ASSERT_EQ(run(bin + " fuse -i " + raw + " -o " + fused + " --rate 200 2>/dev/null"), 0);
  std::string table;
  ASSERT_EQ(run(bin + " allan -i " + fused + " -o " + d.path("adev.csv") +
                    " --columns gyro_x,gyro_y,gyro_z,accel_x,accel_y,accel_z --plot " + d.path("adev.svg") +
                    " 2>/dev/null",
                &table),
            0);
  auto n = fitted_n(table);
  // Table 1: gyro ARW deg/sqrt(s) per axis and sensor; the z VRW on all three accel axes.
  const std::map<std::string, double> expect = {
      {"gyro_x", bound({0.0108, 0.0095, 0.0106, 0.0103}, kDeg)},
      {"gyro_y", bound({0.0107, 0.0094, 0.0111, 0.0103}, kDeg)},
      {"gyro_z", bound({0.0126, 0.0087, 0.0100, 0.0108}, kDeg)},
      {"accel_x", bound({0.0048, 0.0048, 0.0046, 0.0048}, 1)},
      {"accel_y", bound({0.0048, 0.0048, 0.0046, 0.0048}, 1)},
      {"accel_z", bound({0.0048, 0.0048, 0.0046, 0.0048}, 1)},
  };
  for (const auto& [col, b] : expect) {
    ASSERT_TRUE(n.count(col)) << table;
    EXPECT_NEAR(n[col] / b, 1.0, 0.02) << col;
  }
  std::ifstream svg(d.path("adev.svg"));
  std::string head(200, '\0');
  svg.read(head.data(), 200);
  EXPECT_NE(head.find("<svg"), std::string::npos);
}

TEST(OfflineTools, ReproducePrintsThePapersTablesBesideOurs) {
  std::string out;
  ASSERT_EQ(run(std::string(IMUFUSE_BIN) + " reproduce --quick 2>/dev/null", &out), 0);
  for (const char* s : {"Table 2.", "Table 3.", "Table 4.", "Table 5.", "Oscillating test", "vibration"})
    EXPECT_NE(out.find(s), std::string::npos) << s;
  // Table 4's Q column is computed from BW and Table 1 alone, so it must match
  // the paper's own numbers: 5 Hz -> 0.0259, 60 Hz -> 3.7318 deg^2/s^3.
  EXPECT_NE(out.find("0.0259 (0.0259)"), std::string::npos);
  EXPECT_NE(out.find("3.7318 (3.7318)"), std::string::npos);
}

TEST(OfflineTools, EveryCommandHasHelpAndRejectsUnknownOptions) {
  for (const char* c : {"simulate", "fuse", "allan", "reproduce", "probe", "stream", "status", "set", "record", "top"}) {
    EXPECT_EQ(run(std::string(IMUFUSE_BIN) + " " + c + " --help >/dev/null"), 0) << c;
    EXPECT_NE(run(std::string(IMUFUSE_BIN) + " " + c + " --no-such-option >/dev/null 2>&1"), 0) << c;
  }
  EXPECT_EQ(run(std::string(IMUFUSE_BIN) + " --help >/dev/null"), 0);
  EXPECT_EQ(run(std::string(IMUFUSE_BIN) + " nonsense >/dev/null 2>&1"), 64);
}

// ---- output files: complete, or not there at all (issue 12) ------------------

// SIGINT used to leave a CSV cut mid-line. The output is written under a
// temporary name that the signal handler removes, and imufuse still dies of
// the signal, as the shell expects.
TEST(OutputFiles, InterruptedSimulateLeavesNothingBehind) {
  for (int sig : {SIGINT, SIGTERM}) {
    TempDir d;
    const fs::path out = d.dir() / "out";
    fs::create_directory(out);
    // An hour at 200 Hz: ~0.4 GB, far more than is written before the signal.
    const pid_t pid = spawn({"simulate", "-o", (out / "raw.csv").string(), "--seconds", "3600"});
    ASSERT_TRUE(wait_for_output(out)) << "simulate wrote nothing";
    ::kill(pid, sig);
    EXPECT_EQ(finish(pid), -sig);
    EXPECT_EQ(names_in(out), std::vector<std::string>{}) << "signal " << sig;
  }
}

// The case: the plot cannot be written, and a.csv used to stay.
TEST(OutputFiles, FailedAllanLeavesNoFileBehind) {
  TempDir d;
  const fs::path out = d.dir() / "out";
  fs::create_directory(out);
  const std::string raw = d.path("raw.csv");
  ASSERT_EQ(run(std::string(IMUFUSE_BIN) + " simulate -o " + raw + " --seconds 70"), 0);  // 14000 rows
  EXPECT_EQ(run(std::string(IMUFUSE_BIN) + " allan -i " + raw + " -o " + (out / "a.csv").string() +
                " --plot /nonexistent/p.png 2>/dev/null"),
            73);
  EXPECT_EQ(names_in(out), std::vector<std::string>{});
  // fuse: a bad row after the first 12000 (past the rows it reads ahead).
  std::ofstream(raw, std::ios::app) << "oops\n";
  EXPECT_EQ(run(std::string(IMUFUSE_BIN) + " fuse -i " + raw + " -o " + (out / "f.csv").string() +
                " --rate 200 2>/dev/null"),
            65);
  EXPECT_EQ(names_in(out), std::vector<std::string>{});
}

// A recording longer than one of the reader's 4 MB chunks (so parsed on two
// threads) with a bad row at its end: the error names that row's line and
// column, and a bad cell in a column not analysed is no error.
TEST(OutputFiles, AllanNamesTheLineOfABadCellPastTheFirstChunk) {
  TempDir d;
  const std::string raw = d.path("raw.csv");
  ASSERT_EQ(run(std::string(IMUFUSE_BIN) + " simulate --sensors 1 -o " + raw + " --seconds 200"), 0);  // 40000 rows
  ASSERT_GT(fs::file_size(raw), std::uintmax_t{6} << 20);
  const std::string allan = std::string(IMUFUSE_BIN) + " allan -i " + raw + " -o ";
  std::ofstream(raw, std::ios::app) << "200,1,2,3,4,5,6,25,0,0,0,0,0,what\n";  // true_accel_z
  std::string out;
  EXPECT_EQ(run(allan + d.path("a.csv") + " --columns gyro0_x,accel0_z 2>&1", &out), 0) << out;
  std::ofstream(raw, std::ios::app) << "200.005,1,2,oops,4,5,6,25,0,0,0,0,0,9.8\n";  // gyro0_z, line 40003
  EXPECT_EQ(run(allan + d.path("b.csv") + " 2>&1", &out), 65);
  EXPECT_EQ(out, "imufuse allan: " + raw + ":40003:4 (gyro0_z): not a number: 'oops'\n");
  EXPECT_FALSE(fs::exists(d.path("b.csv")));
}

// One line of a million numbers: refused at once (it used to run for minutes).
TEST(OutputFiles, AllanRefusesAMillionColumnLineAtOnce) {
  TempDir d;
  {
    std::ofstream f(d.path("wide.txt"));
    for (int r = 0; r < 3; ++r) {
      for (int i = 0; i < 1'000'000; ++i) f << (i ? " " : "") << r;
      f << "\n";
    }
  }
  std::string err;
  const auto t0 = std::chrono::steady_clock::now();
  const int rc = run(std::string(IMUFUSE_BIN) + " allan -i " + d.path("wide.txt") + " -o " + d.path("a.csv") +
                         " 2>&1",
                     &err);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(rc, 65);
  EXPECT_EQ(err, "imufuse allan: " + d.path("wide.txt") + ":1: more than 4096 columns (the most a row may have)\n");
  EXPECT_FALSE(fs::exists(d.path("a.csv")));
  std::printf("allan refused 1 M columns in %.3f s\n", s);  // a figure for the log, not a limit
}

// record ends on SIGINT/SIGTERM and keeps a complete file (test_client_commands);
// any other signal that kills it, or a failure to write, leaves nothing.
TEST(OutputFiles, RecordKilledBySighupLeavesNothingBehind) {
  TempDir d;
  imufuse::test::DaemonProcess daemon(IMUFUSED_BIN, {"--simulate"}, d.dir().string());
  const fs::path out = d.dir() / "out";
  fs::create_directory(out);
  const pid_t pid = spawn({"record", "--seconds", "30", "-o", (out / "rec.csv").string(), "--socket",
                           daemon.socket_path()});
  ASSERT_TRUE(wait_for_output(out)) << "record wrote nothing";
  ::kill(pid, SIGHUP);
  EXPECT_EQ(finish(pid), -SIGHUP);
  EXPECT_EQ(names_in(out), std::vector<std::string>{});
  EXPECT_EQ(finish(spawn({"record", "--seconds", "1", "-o", (out / "no/dir/rec.csv").string(), "--socket",
                          daemon.socket_path()})),
            73);
  EXPECT_EQ(names_in(out), std::vector<std::string>{});
}
