// SPEC §8: `imufuse allan` on a 24 h, 200 Hz, one-sensor recording (6
// columns, octave tau grid) within 3x the time `wc -l` takes on the same file.
// A report, not a timing benchmark: it simulates the recording, then runs
//   wc -l FILE
//   imufuse allan -i FILE --columns gyro0_x,...,accel0_z --taus octave -o OUT
// side by side, alternating which goes first, with the file in the page cache
// (both read it once before the first pair), and prints each one's median wall
// time and the median of the per-pair ratios: the machine is shared and
// noisy, and a ratio of neighbours cancels most of that.
//   build/main/tests/bench/report_allan_io [--seconds S] [--pairs N] [--dir DIR] [--file CSV]
// --seconds 86400 is the SPEC's day (2.8 GB, ~75 s to simulate); the default
// hour (116 MB) is a quick look. --file times an existing recording (kept).
// Exit status 0 when the median ratio meets the target.
#include <fcntl.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

extern char** environ;

namespace {

constexpr double kTarget = 3.0;
constexpr const char* kColumns = "gyro0_x,gyro0_y,gyro0_z,accel0_x,accel0_y,accel0_z";

struct Run {
  double wall = 0, cpu = 0;  // seconds
  int status = -1;
};

// Runs argv with stdout to /dev/null (and stderr too when `quiet`); wall time
// from spawn to exit, CPU (user + system) from wait4.
Run run(const std::vector<std::string>& args, bool quiet) {
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
  if (quiet) posix_spawn_file_actions_addopen(&fa, 2, "/dev/null", O_WRONLY, 0);
  Run r;
  const auto t0 = std::chrono::steady_clock::now();
  pid_t pid = 0;
  if (posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ) == 0) {
    int status = 0;
    rusage ru{};
    if (wait4(pid, &status, 0, &ru) == pid) {
      r.wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      r.cpu = static_cast<double>(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) +
              1e-6 * static_cast<double>(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec);
      r.status = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    }
  }
  posix_spawn_file_actions_destroy(&fa);
  return r;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : (v[n / 2 - 1] + v[n / 2]) / 2;
}

std::string wc_path() {
  for (const char* p : {"/usr/bin/wc", "/bin/wc"})
    if (access(p, X_OK) == 0) return p;
  return "wc";
}

}  // namespace

int main(int argc, char** argv) {
  double seconds = 3600;
  int pairs = 7;
  std::string dir = std::getenv("TMPDIR") ? std::getenv("TMPDIR") : "/var/tmp", file;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--seconds" && i + 1 < argc) seconds = std::atof(argv[++i]);
    else if (a == "--pairs" && i + 1 < argc) pairs = std::max(1, std::atoi(argv[++i]));
    else if (a == "--dir" && i + 1 < argc) dir = argv[++i];
    else if (a == "--file" && i + 1 < argc) file = argv[++i];
    else {
      std::fprintf(stderr, "usage: report_allan_io [--seconds S] [--pairs N] [--dir DIR] [--file CSV]\n");
      return a == "--help" ? 0 : 64;
    }
  }
  const std::string tag = dir + "/report_allan_io." + std::to_string(getpid());
  const bool simulated = file.empty();
  const std::string out = tag + ".adev.csv";
  if (simulated) {
    file = tag + ".csv";
    std::printf("simulating %.0f s at 200 Hz, one sensor, into %s ...\n", seconds, file.c_str());
    std::fflush(stdout);
    const Run sim = run({IMUFUSE_BIN, "simulate", "--sensors", "1", "--rate", "200", "--seconds",
                         std::to_string(seconds), "-o", file}, true);
    if (sim.status != 0) {
      std::fprintf(stderr, "report_allan_io: simulate failed (status %d)\n", sim.status);
      unlink(file.c_str());
      return 1;
    }
  }
  struct stat st{};
  if (stat(file.c_str(), &st) != 0) {
    std::fprintf(stderr, "report_allan_io: %s: %s\n", file.c_str(), std::strerror(errno));
    return 1;
  }
  const std::vector<std::string> wc = {wc_path(), "-l", file};
  const std::vector<std::string> allan = {IMUFUSE_BIN, "allan", "-i", file, "--columns", kColumns,
                                          "--taus", "octave", "-o", out};
  // Into the page cache, and the programs' own pages too.
  const Run warm_wc = run(wc, false), warm_allan = run(allan, true);
  if (warm_wc.status != 0 || warm_allan.status != 0) {
    std::fprintf(stderr, "report_allan_io: warm-up failed (wc %d, allan %d)\n", warm_wc.status, warm_allan.status);
    return 1;
  }
  std::printf("%s: %.2f GB\n", file.c_str(), static_cast<double>(st.st_size) / 1e9);
  std::printf("%-5s %10s %10s %10s %10s %8s\n", "pair", "wc wall", "allan wall", "wc cpu", "allan cpu", "ratio");
  std::vector<double> wc_wall, allan_wall, wc_cpu, allan_cpu, ratio;
  for (int i = 0; i < pairs; ++i) {
    Run a, w;
    if (i % 2 == 0) {
      w = run(wc, true);
      a = run(allan, true);
    } else {
      a = run(allan, true);
      w = run(wc, true);
    }
    if (w.status != 0 || a.status != 0) {
      std::fprintf(stderr, "report_allan_io: pair %d failed (wc %d, allan %d)\n", i + 1, w.status, a.status);
      return 1;
    }
    wc_wall.push_back(w.wall), allan_wall.push_back(a.wall);
    wc_cpu.push_back(w.cpu), allan_cpu.push_back(a.cpu);
    ratio.push_back(a.wall / w.wall);
    std::printf("%-5d %9.3fs %9.3fs %9.3fs %9.3fs %8.2f\n", i + 1, w.wall, a.wall, w.cpu, a.cpu, ratio.back());
    std::fflush(stdout);
  }
  const double r = median(ratio);
  std::printf("median %9.3fs %9.3fs %9.3fs %9.3fs %8.2f  (ratios %.2f-%.2f over %d pairs)\n", median(wc_wall),
              median(allan_wall), median(wc_cpu), median(allan_cpu), r,
              *std::min_element(ratio.begin(), ratio.end()), *std::max_element(ratio.begin(), ratio.end()), pairs);
  std::printf("allan / wc -l, median of the pair ratios: %.2f, target <= %.0f: %s\n", r, kTarget,
              r <= kTarget ? "met" : "NOT MET");
  unlink(out.c_str());
  if (simulated) unlink(file.c_str());
  return r <= kTarget ? 0 : 1;
}
