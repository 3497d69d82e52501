// The daemon rows of SPEC §8 (a report of measured figures, not a timed test):
//   BUILD/tests/bench/report_daemon [--seconds S] [--latency-seconds L] [--pairs P]
//                                   [--reps R] [--warmup W] [--imufused PATH] ...
// (--help lists the diagnosis options too; docs/benchmarks.md has the figures.)
// It starts the real imufused on the simulated array (fork/exec through the
// test harness), connects JSON clients to it and measures
//   1. the daemon's system calls per second (strace -c -f -p) at 200 Hz with 4
//      JSON clients and the mirror at its default rate, against the design's
//      floor of 200 x (4 + clients) a second: the primary figure, a count the
//      host's load does not move;
//   2. its CPU (schedstat) beside report_wakeup_floor's, the bare wake-ups of
//      the design, in P alternating pairs (reported, not judged), and its
//      memory (VmRSS, VmHWM);
//   3. sample -> client latency (CLOCK_MONOTONIC now - t_ns on every JSON
//      sample, in every client) at 1 kHz: 16 clients in P pairs with the
//      floor's, judged against the floor's p99 + 150 us; 1 and 64 clients,
//      R runs each;
//   4. the acquisition jitter of `status` at 1 kHz with realtime.priority = 50
//      (SCHED_FIFO) and = 0 (normal scheduling), and the CPU at 1 kHz.
// Every daemon it starts gets SIGTERM when its run ends, on errors and on
// SIGINT/SIGTERM/SIGHUP to this program too, and so do strace and the floor.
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
#include "dds_runs.hpp"
#include "options.hpp"
#include "proc_stats.hpp"
#include "report_util.hpp"
#include "stream_clients.hpp"
#include "syscall_count.hpp"
#include "temp_dir.hpp"
#include "wakeup_floor.hpp"


namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;
using imufuse::report::ClientGroup;
using imufuse::report::cpu_between;
using imufuse::report::cpu_snap;
using imufuse::report::CpuSnap;
using imufuse::report::CpuUse;
using imufuse::report::fmt;
using imufuse::report::FloorRun;
using imufuse::report::fs_type;
using imufuse::report::loadavg;
using imufuse::report::median;
using imufuse::report::Mem;
using imufuse::report::mem_of;
using imufuse::report::mono_ns;
using imufuse::report::Options;
using imufuse::report::Spread;
using imufuse::report::spread;
using imufuse::report::SyscallCount;
using imufuse::report::ThreadSnap;
using imufuse::test::DaemonProcess;
using imufuse::test::TempDir;
using imufuse::test::TestClient;
using json = nlohmann::json;

// SPEC §8. The system calls: at 200 Hz with 4 JSON clients, against the
// design's floor per sample of one clock wait, one eventfd write, one
// epoll_wait, one eventfd read and one send per client.
constexpr double kSyscallRateHz = 200;
constexpr int kSyscallClients = 4;
constexpr double kSyscallFloorPerS = kSyscallRateHz * (4 + kSyscallClients);  // 1600/s
constexpr double kSyscallRatioTarget = 1.5;
constexpr double kRssTargetBytes = 20e6;         // 20 MB (10^6 bytes)
constexpr double kLatencyOverFloorUs = 150.0;    // 1 kHz, 16 clients: p99 <= the floor's + 150 us
constexpr double kLatencyP99Us = 500.0;          // ... and <= 500 us where the floor allows
constexpr int kMaxClients = 128;                 // socket.max_clients in every run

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

// ---------------------------------------------------------------- the daemon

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

struct SyscallRun {  // 200 Hz, 4 JSON clients, the mirror at its default rate
  SyscallCount count;
  double cycles_hz = 0;  // acquisition cycles (clock_nanosleep) a second in the window
  double per_s = 0, ratio = 0;
};

SyscallRun syscall_run(const Options& o, const TempDir& dir) {
  SyscallRun r;
  Daemon d(o, dir, kSyscallRateHz, 50);
  ClientGroup clients(d.socket(), kSyscallClients, 0, o.client_priority);
  nap(std::chrono::duration<double>(o.warmup));
  r.count = imufuse::report::count_syscalls(
      o.strace, d.pid(), o.seconds, [](double s) { nap(std::chrono::duration<double>(s)); }, dir.dir().string());
  clients.stop();
  clients.check();
  d.stop();
  if (!r.count.error.empty()) throw std::runtime_error("counting system calls: " + r.count.error);
  r.cycles_hz = r.count.per_second(r.count.calls_of("clock_nanosleep"));
  r.per_s = r.count.per_second(r.count.calls);
  // strace stops the daemon at every call, and a slowed daemon makes fewer
  // calls a second: judged at the rate it should have run at when that is more.
  const double at_rate = r.cycles_hz > 0 ? r.per_s * kSyscallRateHz / r.cycles_hz : r.per_s;
  r.ratio = std::max(r.per_s, at_rate) / kSyscallFloorPerS;
  return r;
}

FloorRun floor_run(const Options& o, const TempDir& dir, double rate_hz, int clients, double seconds) {
  FloorRun f = imufuse::report::run_wakeup_floor(
      o.floor, rate_hz, clients, seconds, [](double s) { nap(std::chrono::duration<double>(s)); },
      dir.dir().string());
  if (!f.error.empty()) throw std::runtime_error("report_wakeup_floor: " + f.error);
  return f;
}

// ---------------------------------------------------------------- output

const char* mark(bool pass) { return pass ? "PASS" : "FAIL"; }

void row(const std::string& what, const std::string& measured, const std::string& target, const std::string& result) {
  std::printf("  %-42s %-66s %-20s %s\n", what.c_str(), measured.c_str(), target.c_str(), result.c_str());
}

std::string mb(double bytes) { return fmt("%.1f", bytes / 1e6); }

std::string spread_text(const Spread& s, const char* f) {
  if (std::isnan(s.lo) || s.lo == s.hi) return fmt(f, s.median);
  return fmt(f, s.median) + " [" + fmt(f, s.lo) + "-" + fmt(f, s.hi) + "]";
}
std::string us_spread(const Spread& s) { return spread_text(s, "%.0f"); }

}  // namespace

int main(int argc, char** argv) {
  Options o;
  if (const std::optional<int> done = imufuse::report::parse_options(argc, argv, o)) return *done;
  // TempDir makes its directory under TMPDIR.
  ::setenv("TMPDIR", o.dir.c_str(), 1);
  struct sigaction sa{};
  sa.sa_handler = on_signal;
  for (int s : {SIGINT, SIGTERM, SIGHUP}) sigaction(s, &sa, nullptr);
  ::signal(SIGPIPE, SIG_IGN);

  const auto started = Clock::now();
  const std::string load_start = loadavg();
  const bool run_syscalls = o.only.empty() || o.only == "syscalls", run_load = o.only.empty() || o.only == "load",
             run_latency = o.only.empty() || o.only == "latency",
             run_dds = (o.only.empty() || o.only == "dds") && imufuse::report::dds_runs_available();
  std::printf("imufused benchmarks (SPEC §8): %s\n", o.imufused.c_str());
  std::printf("host: %ld CPUs online, load average %s at start\n", sysconf(_SC_NPROCESSORS_ONLN), load_start.c_str());
  std::printf("sim backend, 4 simulated sensors, JSON clients in threads of this process, socket.max_clients = %d\n",
              kMaxClients);
  std::printf("socket and mirror under %s (%s); the floor: %s\n", o.dir.c_str(), fs_type(o.dir).c_str(),
              o.floor.c_str());
  if (o.client_priority > 0)
    std::printf("DIAGNOSIS RUN: client threads SCHED_FIFO %d\n", o.client_priority);
  if (o.no_mirror) std::printf("DIAGNOSIS RUN: the IIO mirror is off\n");
  if (o.io_priority || o.cpu || o.io_cpu)
    std::printf("daemon [realtime] set here:%s%s%s\n", o.io_priority ? fmt(" io_priority = %d", *o.io_priority).c_str() : "",
                o.cpu ? fmt(" cpu = %d", *o.cpu).c_str() : "", o.io_cpu ? fmt(" io_cpu = %d", *o.io_cpu).c_str() : "");
  std::printf("windows: %.0f s per system call/CPU/jitter run%s, %d daemon/floor pairs, latency %.1f s per run "
              "(%d runs with 1 and 64 clients), warm-up %.1f s\n\n",
              o.seconds, o.seconds < 10 ? " (shorter than the 10 s of the SPEC method)" : "", o.pairs,
              o.latency_seconds, o.reps, o.warmup);
  std::fflush(stdout);

  try {
    TempDir dir;
    // 1: system calls.
    std::optional<SyscallRun> sc;
    if (run_syscalls) {
      sc = syscall_run(o, dir);
      std::string top;
      for (const SyscallCount::Row& r : sc->count.rows) {
        top += fmt("%s%s %.0f/s", top.empty() ? "" : ", ", r.name.c_str(), sc->count.per_second(r.calls));
        if (r.errors) top += fmt(" (%.0f failed)", sc->count.per_second(r.errors));
      }
      // Where they go, roughly: a mirror replacement is one renameat and
      // costs three (openat, write, renameat); the rest is per sample.
      const double replaced = sc->count.per_second(sc->count.calls_of("renameat"));
      std::printf("[syscalls] %.0f Hz, %d JSON clients, mirror at its default rate: %.0f calls/s over %.1f s "
                  "(%lld calls); %.1f acquisition cycles/s under strace\n  %s\n"
                  "  the mirror's %.0f replacements/s x 3 = %.0f/s; the rest %.1f a cycle (the floor: %d)\n",
                  kSyscallRateHz, kSyscallClients, sc->per_s, sc->count.seconds, sc->count.calls, sc->cycles_hz,
                  top.c_str(), replaced, 3 * replaced,
                  sc->cycles_hz > 0 ? (sc->per_s - 3 * replaced) / sc->cycles_hz : 0.0, 4 + kSyscallClients);
      std::fflush(stdout);
    }
    // 2: CPU and memory at 200 Hz, in pairs with the floor; 4: 1 kHz load runs.
    std::vector<LoadRun> pairs_d, loads;
    std::vector<FloorRun> pairs_f;
    for (int i = 0; i < o.pairs && run_load; ++i) {
      pairs_d.push_back(load_run(o, dir, 200, 50));
      pairs_f.push_back(floor_run(o, dir, 200, 4, o.seconds));
      const LoadRun& r = pairs_d.back();
      std::printf("[cpu] 200 Hz, 4 clients, pair %d/%d: daemon %.2f %% of one core (%s), the floor %.2f %%: %.2f x; "
                  "VmRSS %s MB, VmHWM %s MB; clients got %llu of ~%.0f samples, %llu dropped\n",
                  i + 1, o.pairs, r.cpu.sched_pct, r.cpu.per_thread.c_str(), pairs_f.back().cpu_pct,
                  r.cpu.sched_pct / pairs_f.back().cpu_pct, mb(r.mem.rss).c_str(), mb(r.mem.hwm).c_str(),
                  static_cast<unsigned long long>(r.received), r.expected,
                  static_cast<unsigned long long>(r.client_dropped));
      std::fflush(stdout);
    }
    for (int prio : {50, 0}) {
      if (!run_load) break;
      LoadRun r = load_run(o, dir, 1000, prio);
      std::printf("[load] 1000 Hz, priority %2d (%s): CPU %.2f %% of one core (%s); VmRSS %s MB, VmHWM %s MB; "
                  "jitter p50/p99/max %.1f/%.1f/%.1f us, overruns %.0f; clients got %llu of ~%.0f samples, "
                  "%llu dropped\n",
                  prio,
                  prio == 0 ? "normal scheduling" : r.fifo_granted ? "SCHED_FIFO granted" : "SCHED_FIFO NOT granted",
                  r.cpu.sched_pct, r.cpu.per_thread.c_str(), mb(r.mem.rss).c_str(), mb(r.mem.hwm).c_str(),
                  r.status.jitter_p50 * 1e-3, r.status.jitter_p99 * 1e-3, r.status.jitter_max * 1e-3,
                  r.status.overruns, static_cast<unsigned long long>(r.received), r.expected,
                  static_cast<unsigned long long>(r.client_dropped));
      std::fflush(stdout);
      loads.push_back(r);
    }
    // 3: latency at 1 kHz; 16 clients in pairs with the floor.
    std::map<int, std::vector<LatencyRun>> lat;
    std::vector<FloorRun> lat_f;
    for (int n : {1, 16, 64}) {
      const int runs = n == 16 ? o.pairs : o.reps;
      for (int rep = 1; rep <= runs && run_latency; ++rep) {
        LatencyRun r = latency_run(o, dir, n);
        std::string vs;
        if (n == 16) {
          lat_f.push_back(floor_run(o, dir, 1000, 16, o.latency_seconds));
          vs = fmt("; the floor p99 %.0f us: %+.0f us", lat_f.back().p99_us, r.p99_us - lat_f.back().p99_us);
        }
        std::printf("[latency] 1 kHz, %2d clients, run %d/%d: p50 %.0f us, p99 %.0f us, max %.0f us over %zu samples "
                    "(of %.0f expected), %llu dropped, %.0f overruns; of it in the daemon p50 %.0f, p99 %.0f us; "
                    "daemon CPU %.1f %%%s\n",
                    n, rep, runs, r.p50_us, r.p99_us, r.max_us, r.n, r.expected,
                    static_cast<unsigned long long>(r.dropped), r.overruns, r.daemon_p50_us, r.daemon_p99_us,
                    r.cpu.sched_pct, vs.c_str());
        std::fflush(stdout);
        lat[n].push_back(r);
      }
    }

    // 5: the DDS publisher, at 1 kHz beside the daemon without it.
    imufuse::report::DdsReport dds;
    if (run_dds) dds = imufuse::report::run_dds(o, dir.dir().string(), [](double s) { nap(std::chrono::duration<double>(s)); });

    // The table.
    bool all_pass = true;
    std::printf("\nresults (load average %s at the end, %.0f s in all)\n", loadavg().c_str(), seconds_since(started));
    row("figure", "measured", "SPEC §8 target", "result");
    if (sc) {
      const bool ok = sc->ratio <= kSyscallRatioTarget;
      all_pass = all_pass && ok;
      row("system calls, 200 Hz, 4 JSON clients, mirror",
          fmt("%.0f/s: %.2f x the floor's %.0f/s", sc->per_s, sc->ratio, kSyscallFloorPerS),
          fmt("<= %.1f x", kSyscallRatioTarget), mark(ok));
    }
    if (!pairs_d.empty()) {
      std::vector<double> ratio, dcpu, fcpu;
      double rss = 0, hwm = 0;
      for (std::size_t i = 0; i < pairs_d.size(); ++i) {
        dcpu.push_back(pairs_d[i].cpu.sched_pct);
        fcpu.push_back(pairs_f[i].cpu_pct);
        ratio.push_back(dcpu.back() / fcpu.back());
        rss = std::max(rss, pairs_d[i].mem.rss);
        hwm = std::max(hwm, pairs_d[i].mem.hwm);
      }
      const bool rss_ok = rss <= kRssTargetBytes, hwm_ok = hwm <= kRssTargetBytes;
      all_pass = all_pass && rss_ok && hwm_ok;
      row(fmt("CPU / the floor's, 200 Hz, %zu pairs", pairs_d.size()),
          spread_text(spread(ratio), "%.2f") + " x; daemon " + spread_text(spread(dcpu), "%.2f") + " %, floor " +
              spread_text(spread(fcpu), "%.2f") + " %",
          "(reported)", "-");
      row("daemon VmRSS, 200 Hz, 4 JSON clients", mb(rss) + " MB (largest of the pairs)", "<= 20 MB", mark(rss_ok));
      row("daemon VmHWM (peak RSS), 200 Hz", mb(hwm) + " MB", "<= 20 MB", mark(hwm_ok));
    }
    auto jitter = [](const LoadRun& r) {
      return fmt("p50 %.1f, p99 %.1f, max %.1f us; %.0f overruns", r.status.jitter_p50 * 1e-3,
                 r.status.jitter_p99 * 1e-3, r.status.jitter_max * 1e-3, r.status.overruns);
    };
    if (loads.size() == 2) {
      const LoadRun& l1k = loads[0];
      row("daemon CPU, 1 kHz, 4 JSON clients", fmt("%.2f %% of one core", l1k.cpu.sched_pct), "(none at 1 kHz)", "-");
      row("daemon VmRSS / VmHWM, 1 kHz", mb(l1k.mem.rss) + " / " + mb(l1k.mem.hwm) + " MB", "(none at 1 kHz)", "-");
      row(std::string("jitter, 1 kHz, SCHED_FIFO 50") + (l1k.fifo_granted ? "" : " (NOT GRANTED)"), jitter(l1k),
          "(none)", "-");
      row("jitter, 1 kHz, priority 0 (SCHED_OTHER)", jitter(loads[1]), "(none)", "-");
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
      row(fmt("latency, 1 kHz, %d client%s", n, n == 1 ? "" : "s"), m, "", "");
      row(fmt("  of it in the daemon, %d client%s", n, n == 1 ? "" : "s"),
          "p50 " + us_spread(spread(d50)) + ", p99 " + us_spread(spread(d99)) + " us", "", "");
      if (n != 16 || lat_f.size() != runs.size()) continue;
      std::vector<double> f99, over;
      for (std::size_t i = 0; i < runs.size(); ++i) {
        f99.push_back(lat_f[i].p99_us);
        over.push_back(runs[i].p99_us - lat_f[i].p99_us);
      }
      // Judged by the pairs: each daemon run against the floor run beside it.
      const double gap = median(over);
      const bool ok = gap <= kLatencyOverFloorUs;
      all_pass = all_pass && ok;
      row(fmt("  p99 over the floor's, %zu pairs", runs.size()),
          fmt("%+.0f us", gap) + " [" + fmt("%+.0f", *std::min_element(over.begin(), over.end())) + " to " +
              fmt("%+.0f", *std::max_element(over.begin(), over.end())) + "]; the floor's p99 " +
              us_spread(spread(f99)) + " us",
          fmt("<= +%.0f us", kLatencyOverFloorUs), mark(ok));
      const double floor99 = median(f99);
      row("  p99 <= 500 us where the floor allows",
          fmt("p99 %.0f us; the floor's %.0f us %s", s99.median, floor99,
              floor99 + kLatencyOverFloorUs <= kLatencyP99Us ? "allows it" : "leaves no room for it"),
          "(reported)", s99.median <= kLatencyP99Us ? "met" : "not met");
    }
    if (run_dds) all_pass = imufuse::report::print_dds(dds, o, row) && all_pass;
    std::printf(
        "\nnotes:\n"
        "  system calls: strace -c -f -p on every thread of the daemon, %.0f s; the floor is one clock wait, one\n"
        "  eventfd write, one epoll_wait, one eventfd read and one send per client per sample. strace slows the\n"
        "  daemon it stops at every call; when it ran fewer cycles than %.0f a second the ratio is taken at the\n"
        "  rate it should have run at (calls/s x %.0f / cycles/s), so a slowed daemon does not look cheaper.\n"
        "  CPU is schedstat (ns) of all daemon threads, %% of one core, against report_wakeup_floor's acquisition\n"
        "  + I/O threads in the run beside it; this VM's CPU time swings with the host, so it is reported only.\n"
        "  latency = CLOCK_MONOTONIC at the client's recv - t_ns, on every JSON sample of every client, pooled;\n"
        "  t_ns is stamped at the START of the simulated bus read, so the figure includes read + fuse + hand-off\n"
        "  (spsc queue, eventfd) + the I/O thread's encode and write + the socket + the client thread's wake-up.\n"
        "  Latency figures are the median over the runs, [min-max] across runs; samples dropped for a slow client\n"
        "  carry no latency. 'In the daemon' is STATUS latency_ns: t_ns to written to every client's socket, over the\n"
        "  daemon's life (warm-up included); the rest is the socket and the client's wake-up.\n"
        "  Jitter is the status histogram over the whole daemon life (warm-up included), 4 clients.\n"
        "  MB = 10^6 bytes. The clients run on the same machine and compete for its CPUs.\n",
        o.seconds, kSyscallRateHz, kSyscallRateHz);
    return all_pass ? 0 : 1;
  } catch (const Interrupted&) {
    std::fprintf(stderr, "report_daemon: interrupted; the daemon was stopped\n");
    return 130;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "report_daemon: %s\n", e.what());
    return 2;
  }
}
