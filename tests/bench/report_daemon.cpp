// The daemon rows of SPEC §8 (a report of measured figures, not a timed test):
//   BUILD/tests/bench/report_daemon [--seconds S] [--latency-seconds L] [--reps R]
//                                   [--warmup W] [--imufused PATH] [--dir DIR] ...
// (--help lists the diagnosis options too; docs/benchmarks.md has the figures.)
// It starts the real imufused on the simulated array (fork/exec through the
// test harness), connects JSON clients to it and measures
//   1. the daemon's CPU (utime+stime from /proc/PID/stat over S s, as % of one
//      core) and memory (VmRSS, VmHWM from /proc/PID/status) at 200 Hz and
//      1 kHz with 4 JSON clients reading every sample;
//   2. sample -> client latency (CLOCK_MONOTONIC now - t_ns on every JSON
//      sample, in every client) at 1 kHz with 1, 16 and 64 clients, R runs each;
//   3. the acquisition jitter of `status` at 1 kHz with realtime.priority = 50
//      (SCHED_FIFO) and = 0 (normal scheduling).
// Every daemon it starts gets SIGTERM when its run ends, on errors and on
// SIGINT/SIGTERM/SIGHUP to this program too.
#include <sched.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "daemon_process.hpp"
#include "proc_stats.hpp"
#include "report_util.hpp"
#include "stream_clients.hpp"
#include "temp_dir.hpp"

#ifndef IMUFUSED_BIN
#define IMUFUSED_BIN "imufused"
#endif

namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;
using imufuse::report::ClientGroup;
using imufuse::report::cpu_between;
using imufuse::report::cpu_snap;
using imufuse::report::CpuSnap;
using imufuse::report::CpuUse;
using imufuse::report::fmt;
using imufuse::report::fs_type;
using imufuse::report::loadavg;
using imufuse::report::Mem;
using imufuse::report::mem_of;
using imufuse::report::mono_ns;
using imufuse::report::ThreadSnap;
using imufuse::test::DaemonProcess;
using imufuse::test::TempDir;
using imufuse::test::TestClient;
using json = nlohmann::json;

constexpr double kCpuTargetPct = 3.0;          // SPEC §8, 200 Hz, 4 clients
constexpr double kRssTargetBytes = 20e6;       // SPEC §8: 20 MB (10^6 bytes)
constexpr double kLatencyP99TargetUs = 500.0;  // SPEC §8, 1 kHz, 16 clients
constexpr int kMaxClients = 128;               // socket.max_clients in every run

// ---------------------------------------------------------------- basics

std::atomic<bool> g_interrupted{false};
extern "C" void on_signal(int) { g_interrupted.store(true); }

struct Interrupted : std::runtime_error {
  Interrupted() : std::runtime_error("interrupted") {}
};

void check_interrupt() {
  if (g_interrupted.load()) throw Interrupted();
}

// Sleeps, but gives up at once (throwing) when a signal asked us to stop.
void nap(std::chrono::duration<double> d) {
  const auto end = Clock::now() + std::chrono::duration_cast<Clock::duration>(d);
  for (auto now = Clock::now(); now < end; now = Clock::now()) {
    check_interrupt();
    std::this_thread::sleep_for(std::min<Clock::duration>(end - now, 50ms));
  }
  check_interrupt();
}

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// Nearest-rank percentile of a sorted vector.
template <class T>
T percentile(const std::vector<T>& sorted, double p) {
  if (sorted.empty()) return T{};
  std::size_t rank = static_cast<std::size_t>(std::ceil(p / 100.0 * static_cast<double>(sorted.size())));
  rank = std::clamp<std::size_t>(rank, 1, sorted.size());
  return sorted[rank - 1];
}

double median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

struct Spread {
  double median = std::nan(""), lo = std::nan(""), hi = std::nan("");
};

Spread spread(const std::vector<double>& v) {
  Spread s;
  if (v.empty()) return s;
  s.median = median(v);
  s.lo = *std::min_element(v.begin(), v.end());
  s.hi = *std::max_element(v.begin(), v.end());
  return s;
}

// ---------------------------------------------------------------- the daemon

struct Options {
  double seconds = 10;          // CPU/RSS and jitter window
  double latency_seconds = 4;   // each latency run's window
  double warmup = 1;            // after the clients connect, before measuring
  int reps = 3;                 // latency runs per client count
  std::string imufused = IMUFUSED_BIN;
  // Where the socket, the mirror and the configs go. The mirror's default,
  // /run/imufuse/iio, is on tmpfs on a real host; on a disk filesystem its
  // write-and-rename at 10 Hz costs far more (ext4 writes back data on
  // rename-over), so the default here is tmpfs too.
  std::string dir = "/dev/shm";
  // Diagnosis only (0 = off, the default): SCHED_FIFO for the client threads.
  int client_priority = 0;
  // The daemon's own [realtime] settings for its I/O thread and CPUs; unset,
  // the daemon's defaults apply (what the SPEC figures are taken with).
  std::optional<int> io_priority, cpu, io_cpu;
  bool no_mirror = false;  // diagnosis: the daemon without its IIO mirror
  std::string only;  // "", "load" or "latency"
};

// One imufused on the sim backend, stopped with SIGTERM when this goes away.
class Daemon {
 public:
  Daemon(const Options& o, const TempDir& dir, double rate_hz, int priority) {
    const std::string conf = dir.path(fmt("imufused-%g-%d.conf", rate_hz, priority));
    std::string realtime = fmt("[realtime]\npriority = %d\n", priority);
    // An I/O priority is only legal below the cycle's (the daemon checks).
    if (o.io_priority && priority > *o.io_priority) realtime += fmt("io_priority = %d\n", *o.io_priority);
    if (o.cpu) realtime += fmt("cpu = %d\n", *o.cpu);
    if (o.io_cpu) realtime += fmt("io_cpu = %d\n", *o.io_cpu);
    std::vector<std::string> args{"--simulate", "--config", conf, "--rate", fmt("%g", rate_hz)};
    std::string rest = fmt("[socket]\nmax_clients = %d\n", kMaxClients);
    if (o.no_mirror) {
      // --mirror would switch it back on, so the harness must not add its paths.
      rest += "[mirror]\nenabled = false\n";
      args.insert(args.end(), {"--socket", dir.dir().string() + "/imufused.sock"});
    }
    imufuse::test::write_file(conf, realtime + rest);
    proc_ = std::make_unique<DaemonProcess>(o.imufused, args, dir.dir().string(),
                                            std::map<std::string, std::string>{}, !o.no_mirror);
    // So that a profiler can attach: perf record -g -p PID
    std::printf("  imufused pid %d: %g Hz, realtime.priority %d\n", pid(), rate_hz, priority);
    std::fflush(stdout);
  }
  ~Daemon() {
    try {
      stop();
    } catch (...) {
    }
  }
  Daemon(const Daemon&) = delete;
  Daemon& operator=(const Daemon&) = delete;

  pid_t pid() const { return proc_->pid(); }
  const std::string& socket() const { return proc_->socket_path(); }
  std::string log() const { return proc_->log(); }

  // SIGTERM and wait (SIGKILL after 5 s, by the harness). Returns the exit status.
  std::optional<int> stop() {
    if (stopped_) return status_;
    stopped_ = true;
    proc_->signal(SIGTERM);
    status_ = proc_->wait(5s);
    if (!status_) std::fprintf(stderr, "report_daemon: imufused %d ignored SIGTERM for 5 s; killing it\n", pid());
    else if (*status_ != 0) std::fprintf(stderr, "report_daemon: imufused exited %d on SIGTERM\n", *status_);
    proc_.reset();  // SIGKILLs it if it is still there
    return status_;
  }

  // The acquisition thread as /proc sees it.
  ThreadSnap rt_thread() const {
    for (const auto& [tid, t] : cpu_snap(pid()).threads)
      if (t.comm == "imufused-rt") return t;
    return {};
  }

 private:
  std::unique_ptr<DaemonProcess> proc_;
  bool stopped_ = false;
  std::optional<int> status_;
};

struct Status {
  std::string text;
  double jitter_p50 = std::nan(""), jitter_p99 = std::nan(""), jitter_max = std::nan("");  // ns
  // The daemon's own share of the latency (t_ns to written to the clients),
  // over its whole life; NaN from a daemon that does not report it.
  double latency_p50 = std::nan(""), latency_p99 = std::nan(""), latency_max = std::nan("");  // ns
  double overruns = std::nan(""), dropped = std::nan(""), rate = std::nan(""), samples = std::nan("");
};

Status query_status(const std::string& socket) {
  TestClient c(socket);
  c.send("{\"cmd\":\"status\"}\n");
  auto line = c.line_of("STATUS", 3000ms);
  if (!line) throw std::runtime_error("no STATUS reply from imufused");
  Status s;
  s.text = *line;
  const json j = json::parse(*line, nullptr, false);
  if (j.is_discarded()) throw std::runtime_error("imufused sent a STATUS that is not JSON: " + *line);
  auto number = [&](const json& obj, const char* key) {
    const auto it = obj.find(key);
    return it != obj.end() && it->is_number() ? it->get<double>() : std::nan("");
  };
  if (auto it = j.find("jitter_ns"); it != j.end()) {
    s.jitter_p50 = number(*it, "p50");
    s.jitter_p99 = number(*it, "p99");
    s.jitter_max = number(*it, "max");
  }
  if (auto it = j.find("latency_ns"); it != j.end()) {
    s.latency_p50 = number(*it, "p50");
    s.latency_p99 = number(*it, "p99");
    s.latency_max = number(*it, "max");
  }
  s.overruns = number(j, "overruns");
  s.dropped = number(j, "dropped");
  s.rate = number(j, "rate");
  s.samples = number(j, "samples");
  return s;
}

// ---------------------------------------------------------------- the runs

struct LoadRun {  // CPU, memory and jitter with 4 clients
  double rate_hz = 0;
  int priority = 0;
  bool fifo_granted = false;
  CpuUse cpu;
  Mem mem;
  Status status;
  std::uint64_t received = 0, client_dropped = 0;
  double expected = 0;  // samples the 4 clients should have had over the whole run
};

LoadRun load_run(const Options& o, const TempDir& dir, double rate_hz, int priority) {
  LoadRun r;
  r.rate_hz = rate_hz;
  r.priority = priority;
  Daemon d(o, dir, rate_hz, priority);
  const auto t0 = Clock::now();
  ClientGroup clients(d.socket(), 4, 0, o.client_priority);
  nap(std::chrono::duration<double>(o.warmup));
  const ThreadSnap rt = d.rt_thread();
  r.fifo_granted = rt.policy == SCHED_FIFO && rt.rt_priority == priority;
  const CpuSnap a = cpu_snap(d.pid());
  nap(std::chrono::duration<double>(o.seconds));
  const CpuSnap b = cpu_snap(d.pid());
  r.cpu = cpu_between(a, b);
  r.mem = mem_of(d.pid());
  r.status = query_status(d.socket());
  clients.stop();
  r.expected = 4 * rate_hz * seconds_since(t0);
  clients.check();
  r.received = clients.samples();
  r.client_dropped = clients.dropped();
  d.stop();
  return r;
}

struct LatencyRun {
  int clients = 0;
  std::size_t n = 0;       // latencies recorded
  double expected = 0;     // clients x rate x window
  double p50_us = 0, p99_us = 0, max_us = 0;
  std::uint64_t dropped = 0;
  double overruns = 0;
  double daemon_p50_us = 0, daemon_p99_us = 0;  // the daemon's share, from its STATUS
  CpuUse cpu;
};

LatencyRun latency_run(const Options& o, const TempDir& dir, int n_clients) {
  constexpr double kRate = 1000;
  LatencyRun r;
  r.clients = n_clients;
  Daemon d(o, dir, kRate, 50);
  const auto reserve = static_cast<std::size_t>(kRate * (o.latency_seconds + 1)) + 64;
  ClientGroup clients(d.socket(), n_clients, reserve, o.client_priority);
  nap(std::chrono::duration<double>(o.warmup));
  const std::int64_t from = mono_ns();
  const std::int64_t to = from + static_cast<std::int64_t>(o.latency_seconds * 1e9);
  clients.set_window(from, to);
  const CpuSnap a = cpu_snap(d.pid());
  nap(std::chrono::duration<double>(o.latency_seconds));
  const CpuSnap b = cpu_snap(d.pid());
  nap(300ms);  // the last samples of the window are still on their way
  const Status st = query_status(d.socket());
  clients.stop();
  clients.check();
  d.stop();
  const auto lat = clients.pooled_latency_ns();
  if (lat.empty()) throw std::runtime_error("no sample reached the clients in the window");
  r.n = lat.size();
  r.expected = n_clients * kRate * o.latency_seconds;
  r.p50_us = 1e-3 * static_cast<double>(percentile(lat, 50));
  r.p99_us = 1e-3 * static_cast<double>(percentile(lat, 99));
  r.max_us = 1e-3 * static_cast<double>(lat.back());
  r.dropped = clients.dropped();
  r.overruns = st.overruns;
  r.daemon_p50_us = 1e-3 * st.latency_p50;
  r.daemon_p99_us = 1e-3 * st.latency_p99;
  r.cpu = cpu_between(a, b);
  return r;
}

// ---------------------------------------------------------------- output

const char* mark(bool pass) { return pass ? "PASS" : "FAIL"; }

void row(const std::string& what, const std::string& measured, const std::string& target, const std::string& result) {
  std::printf("  %-42s %-58s %-16s %s\n", what.c_str(), measured.c_str(), target.c_str(), result.c_str());
}

std::string mb(double bytes) { return fmt("%.1f", bytes / 1e6); }

std::string us_spread(const Spread& s) {
  if (std::isnan(s.lo) || s.lo == s.hi) return fmt("%.0f", s.median);
  return fmt("%.0f [%.0f-%.0f]", s.median, s.lo, s.hi);
}

void usage(std::FILE* to) {
  std::fprintf(to,
               "usage: report_daemon [--seconds S] [--latency-seconds L] [--reps R] [--warmup W]\n"
               "                     [--imufused PATH] [--dir DIR]\n\n"
               "Measures the daemon rows of SPEC §8 on the real imufused (sim backend):\n"
               "  CPU (utime+stime, /proc/PID/stat) and RSS (VmRSS, VmHWM) at 200 Hz and 1 kHz with\n"
               "  4 JSON clients, over S s (default 10; SPEC method: at least 10);\n"
               "  sample -> client latency at 1 kHz with 1, 16 and 64 JSON clients, R runs of L s\n"
               "  each (default 3 x 4 s), median over the runs with [min-max];\n"
               "  acquisition jitter (status) at 1 kHz with realtime.priority = 50 (SCHED_FIFO) and 0.\n"
               "Each run starts after W s of warm-up (default 1). Default total: about 80 s.\n"
               "Exit status: 0 every SPEC target met, 1 a target missed, 2 a run failed, 64 usage.\n\n"
               "  --seconds S          CPU/RSS and jitter window per run (default 10)\n"
               "  --latency-seconds L  latency window per run (default 4)\n"
               "  --reps R             latency runs per client count (default 3)\n"
               "  --warmup W           seconds between connecting and measuring (default 1)\n"
               "  --imufused PATH      the daemon binary (default %s)\n"
               "  --dir DIR            where the socket, mirror and configs go (default /dev/shm,\n"
               "                       tmpfs like /run on a real host; a disk filesystem makes the\n"
               "                       mirror's write-and-rename far dearer)\n"
               "the daemon's [realtime] settings (unset: the daemon's defaults, as SPEC §8 is measured):\n"
               "  --io-priority P      realtime.io_priority = P, SCHED_FIFO for the I/O thread (in the\n"
               "                       runs whose acquisition priority is above P; 0 = normal)\n"
               "  --cpu N, --io-cpu N  realtime.cpu / realtime.io_cpu: pin the acquisition / I/O thread\n"
               "diagnosis only (off by default):\n"
               "  --client-priority P  run the client threads at SCHED_FIFO P\n"
               "  --no-mirror          run the daemon with [mirror] enabled = false (its share of the CPU)\n"
               "  --only load|latency  run only the CPU/RSS/jitter runs or only the latency runs\n"
               "  --help               this text\n",
               IMUFUSED_BIN);
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](double lo) {
      if (i + 1 >= argc) throw std::invalid_argument(a + " needs a value");
      char* end = nullptr;
      const double v = std::strtod(argv[++i], &end);
      if (*end || !(v >= lo)) throw std::invalid_argument(a + " needs a number >= " + fmt("%g", lo));
      return v;
    };
    try {
      if (a == "--help" || a == "-h") {
        usage(stdout);
        return 0;
      } else if (a == "--seconds") {
        o.seconds = value(1);
      } else if (a == "--latency-seconds") {
        o.latency_seconds = value(0.5);
      } else if (a == "--reps") {
        o.reps = static_cast<int>(value(1));
      } else if (a == "--warmup") {
        o.warmup = value(0.2);
      } else if (a == "--imufused" && i + 1 < argc) {
        o.imufused = argv[++i];
      } else if (a == "--only") {
        if (i + 1 >= argc || (std::strcmp(argv[i + 1], "load") && std::strcmp(argv[i + 1], "latency")))
          throw std::invalid_argument("--only needs 'load' or 'latency'");
        o.only = argv[++i];
      } else if (a == "--client-priority") {
        o.client_priority = static_cast<int>(value(0));
      } else if (a == "--io-priority") {
        o.io_priority = static_cast<int>(value(0));
      } else if (a == "--cpu") {
        o.cpu = static_cast<int>(value(-1));
      } else if (a == "--io-cpu") {
        o.io_cpu = static_cast<int>(value(-1));
      } else if (a == "--no-mirror") {
        o.no_mirror = true;
      } else if (a == "--dir" && i + 1 < argc) {
        o.dir = argv[++i];
      } else {
        throw std::invalid_argument("unknown option " + a);
      }
    } catch (const std::invalid_argument& e) {
      std::fprintf(stderr, "report_daemon: %s (try --help)\n", e.what());
      return 64;
    }
  }
  if (o.client_priority > 99 || o.io_priority.value_or(0) > 49) {
    std::fprintf(stderr, "report_daemon: --client-priority must be 0-99 and --io-priority 0-49 (below the 50 of the "
                 "acquisition thread)\n");
    return 64;
  }
  if (::access(o.imufused.c_str(), X_OK) != 0) {
    std::fprintf(stderr, "report_daemon: %s: not an executable (build the imufused target, or --imufused PATH)\n",
                 o.imufused.c_str());
    return 64;
  }
  if (::access(o.dir.c_str(), W_OK) != 0) {
    std::fprintf(stderr, "report_daemon: --dir %s: not a writable directory\n", o.dir.c_str());
    return 64;
  }
  // TempDir makes its directory under TMPDIR.
  ::setenv("TMPDIR", o.dir.c_str(), 1);
  struct sigaction sa{};
  sa.sa_handler = on_signal;
  for (int s : {SIGINT, SIGTERM, SIGHUP}) sigaction(s, &sa, nullptr);
  ::signal(SIGPIPE, SIG_IGN);

  const auto started = Clock::now();
  const std::string load_start = loadavg();
  std::printf("imufused benchmarks (SPEC §8): %s\n", o.imufused.c_str());
  std::printf("host: %ld CPUs online, load average %s at start\n", sysconf(_SC_NPROCESSORS_ONLN), load_start.c_str());
  std::printf("sim backend, 4 simulated sensors, JSON clients in threads of this process, socket.max_clients = %d\n",
              kMaxClients);
  std::printf("socket and mirror under %s (%s)\n", o.dir.c_str(), fs_type(o.dir).c_str());
  if (o.client_priority > 0)
    std::printf("DIAGNOSIS RUN: client threads SCHED_FIFO %d\n", o.client_priority);
  if (o.no_mirror) std::printf("DIAGNOSIS RUN: the IIO mirror is off\n");
  if (o.io_priority || o.cpu || o.io_cpu)
    std::printf("daemon [realtime] set here:%s%s%s\n", o.io_priority ? fmt(" io_priority = %d", *o.io_priority).c_str() : "",
                o.cpu ? fmt(" cpu = %d", *o.cpu).c_str() : "", o.io_cpu ? fmt(" io_cpu = %d", *o.io_cpu).c_str() : "");
  std::printf("CPU/RSS/jitter window %.0f s per run%s, latency %d x %.1f s per client count, warm-up %.1f s\n\n",
              o.seconds, o.seconds < 10 ? " (shorter than the 10 s of the SPEC method)" : "", o.reps,
              o.latency_seconds, o.warmup);
  std::fflush(stdout);

  try {
    TempDir dir;
    // 1 + 3: load runs (CPU, memory; jitter from status).
    std::vector<LoadRun> loads;
    for (auto [rate, prio] : {std::pair{200.0, 50}, std::pair{1000.0, 50}, std::pair{1000.0, 0}}) {
      if (o.only == "latency") break;
      LoadRun r = load_run(o, dir, rate, prio);
      std::printf("[load] %4.0f Hz, priority %2d (%s): CPU %.2f %% of one core (schedstat %.2f %%: %s); "
                  "VmRSS %s MB, VmHWM %s MB, VmLck %s MB; jitter p50/p99/max %.1f/%.1f/%.1f us, overruns %.0f; "
                  "clients got %llu of ~%.0f samples, %llu dropped\n",
                  rate, prio,
                  prio == 0 ? "normal scheduling" : r.fifo_granted ? "SCHED_FIFO granted" : "SCHED_FIFO NOT granted",
                  r.cpu.pct, r.cpu.sched_pct, r.cpu.per_thread.c_str(), mb(r.mem.rss).c_str(), mb(r.mem.hwm).c_str(),
                  mb(r.mem.locked).c_str(), r.status.jitter_p50 * 1e-3, r.status.jitter_p99 * 1e-3,
                  r.status.jitter_max * 1e-3, r.status.overruns, static_cast<unsigned long long>(r.received),
                  r.expected, static_cast<unsigned long long>(r.client_dropped));
      std::fflush(stdout);
      loads.push_back(r);
    }
    // 2: latency runs.
    std::map<int, std::vector<LatencyRun>> lat;
    for (int n : {1, 16, 64}) {
      for (int rep = 1; rep <= o.reps && o.only != "load"; ++rep) {
        LatencyRun r = latency_run(o, dir, n);
        std::printf("[latency] 1 kHz, %2d clients, run %d/%d: p50 %.0f us, p99 %.0f us, max %.0f us over %zu samples "
                    "(of %.0f expected), %llu dropped, %.0f overruns; of it in the daemon p50 %.0f, p99 %.0f us; "
                    "daemon CPU %.1f %% (%s)\n",
                    n, rep, o.reps, r.p50_us, r.p99_us, r.max_us, r.n, r.expected,
                    static_cast<unsigned long long>(r.dropped), r.overruns, r.daemon_p50_us, r.daemon_p99_us,
                    r.cpu.sched_pct, r.cpu.per_thread.c_str());
        std::fflush(stdout);
        lat[n].push_back(r);
      }
    }

    // The table.
    bool all_pass = true;
    std::printf("\nresults (load average %s at the end, %.0f s in all)\n", loadavg().c_str(), seconds_since(started));
    row("figure", "measured", "SPEC §8 target", "result");
    auto jitter = [](const LoadRun& r) {
      return fmt("p50 %.1f, p99 %.1f, max %.1f us; %.0f overruns", r.status.jitter_p50 * 1e-3,
                 r.status.jitter_p99 * 1e-3, r.status.jitter_max * 1e-3, r.status.overruns);
    };
    if (loads.size() == 3) {
      const LoadRun& l200 = loads[0];
      const LoadRun& l1k = loads[1];
      const LoadRun& l1k0 = loads[2];
      const bool cpu_ok = l200.cpu.pct <= kCpuTargetPct;
      const bool rss_ok = l200.mem.rss <= kRssTargetBytes;
      const bool hwm_ok = l200.mem.hwm <= kRssTargetBytes;
      all_pass = all_pass && cpu_ok && rss_ok && hwm_ok;
      row("daemon CPU, 200 Hz, 4 JSON clients", fmt("%.2f %% of one core", l200.cpu.pct), "<= 3 %", mark(cpu_ok));
      row("daemon VmRSS, 200 Hz, 4 JSON clients", mb(l200.mem.rss) + " MB", "<= 20 MB", mark(rss_ok));
      row("daemon VmHWM (peak RSS), 200 Hz", mb(l200.mem.hwm) + " MB", "<= 20 MB", mark(hwm_ok));
      row("daemon CPU, 1 kHz, 4 JSON clients", fmt("%.2f %% of one core", l1k.cpu.pct), "(none at 1 kHz)", "-");
      row("daemon VmRSS / VmHWM, 1 kHz", mb(l1k.mem.rss) + " / " + mb(l1k.mem.hwm) + " MB", "(none at 1 kHz)", "-");
      row(std::string("jitter, 1 kHz, SCHED_FIFO 50") + (l1k.fifo_granted ? "" : " (NOT GRANTED)"), jitter(l1k),
          "(none)", "-");
      row("jitter, 1 kHz, priority 0 (SCHED_OTHER)", jitter(l1k0), "(none)", "-");
    }
    for (const auto& [n, runs] : lat) {
      std::vector<double> p50, p99, mx, d50, d99;
      std::uint64_t dropped = 0;
      for (const auto& r : runs) {
        p50.push_back(r.p50_us);
        p99.push_back(r.p99_us);
        mx.push_back(r.max_us);
        d50.push_back(r.daemon_p50_us);
        d99.push_back(r.daemon_p99_us);
        dropped += r.dropped;
      }
      const Spread s99 = spread(p99);
      std::string m = "p50 " + us_spread(spread(p50)) + ", p99 " + us_spread(s99) + ", max " + us_spread(spread(mx)) +
                      " us";
      if (dropped) m += fmt(" (%llu dropped)", static_cast<unsigned long long>(dropped));
      if (n == 16) {
        const bool ok = s99.median <= kLatencyP99TargetUs;
        all_pass = all_pass && ok;
        row("latency, 1 kHz, 16 clients", m, "p99 <= 500 us", mark(ok));
      } else {
        row(fmt("latency, 1 kHz, %d client%s", n, n == 1 ? "" : "s"), m, "(none)", "-");
      }
      row(fmt("  of it in the daemon, %d client%s", n, n == 1 ? "" : "s"),
          "p50 " + us_spread(spread(d50)) + ", p99 " + us_spread(spread(d99)) + " us", "", "");
    }
    std::printf(
        "\nnotes:\n"
        "  latency = CLOCK_MONOTONIC at the client's recv - t_ns, on every JSON sample of every client, pooled;\n"
        "  t_ns is stamped at the START of the simulated bus read, so the figure includes read + fuse + hand-off\n"
        "  (spsc queue, eventfd) + the I/O thread's encode and write + the socket + the client thread's wake-up.\n"
        "  Latency figures are the median over %d runs, [min-max] across runs; samples dropped for a slow client\n"
        "  carry no latency. 'In the daemon' is STATUS latency_ns: t_ns to written to every client's socket, over the\n"
        "  daemon's life (warm-up included); the rest is the socket and the client's wake-up.\n"
        "  Jitter is the status histogram over the whole daemon life (warm-up included), 4 clients.\n"
        "  CPU is utime+stime of all daemon threads over %.0f s as %% of one core (schedstat, ns resolution, beside it\n"
        "  in the [load] lines); MB = 10^6 bytes. The clients run on the same machine and compete for its CPUs.\n",
        o.reps, o.seconds);
    return all_pass ? 0 : 1;
  } catch (const Interrupted&) {
    std::fprintf(stderr, "report_daemon: interrupted; the daemon was stopped\n");
    return 130;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "report_daemon: %s\n", e.what());
    return 2;
  }
}
