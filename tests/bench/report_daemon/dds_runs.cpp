#include "dds_runs.hpp"

#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <memory>
#include <sstream>
#include <stdexcept>

#include "daemon_process.hpp"
#include "listener_process.hpp"
#include "proc_stats.hpp"
#include "report_util.hpp"
#include "stream_clients.hpp"
#include "syscall_count.hpp"
#include "temp_dir.hpp"

namespace imufuse::report {

namespace {

using namespace std::chrono_literals;

constexpr double kRate = 1000;
constexpr double kExtraCallsTarget = 2;  // issue 16: at most 2 more a sample

// Below 102 (see tests/dds/test_dds_topics.cpp), apart from the tests' 70-75.
int bench_domain() { return 90 + static_cast<int>(::getpid() % 10); }

std::unique_ptr<test::DaemonProcess> start(const Options& o, const std::string& scratch, bool dds) {
  const std::string conf = scratch + (dds ? "/imufused-dds.conf" : "/imufused-nodds.conf");
  std::string text = "[realtime]\npriority = 50\n";
  if (dds) text += fmt("[dds]\nenabled = true\ndomain_id = %d\n", bench_domain());
  test::write_file(conf, text);
  return std::make_unique<test::DaemonProcess>(
      o.imufused, std::vector<std::string>{"--simulate", "--config", conf, "--rate", fmt("%g", kRate)}, scratch,
      std::map<std::string, std::string>{{"CYCLONEDDS_URI", "file://" IMUFUSE_DDS_LOOPBACK_XML}});
}

// A subscriber that is matched before anything is measured.
std::unique_ptr<test::ListenerProcess> subscribe(std::vector<std::string> extra, double seconds) {
  std::vector<std::string> args{"--domain", std::to_string(bench_domain()), "--timeout", fmt("%g", seconds)};
  args.insert(args.end(), extra.begin(), extra.end());
  auto l = std::make_unique<test::ListenerProcess>(CYCLONE_LISTENER_BIN, args);
  for (;;) {
    auto line = l->line(10s);
    if (!line) throw std::runtime_error("the DDS subscriber did not match the daemon's writer in 10 s");
    if (*line == "matched") return l;
  }
}

void stop(test::DaemonProcess& d) {
  d.signal(SIGTERM);
  d.wait(5s);
}

std::string top_calls(const SyscallCount& c) {
  std::string s;
  for (std::size_t i = 0; i < c.rows.size() && i < 6; ++i)
    s += fmt("%s%s %.0f/s", s.empty() ? "" : ", ", c.rows[i].name.c_str(), c.per_second(c.rows[i].calls));
  return s;
}

}  // namespace

bool dds_runs_available() { return true; }

DdsReport run_dds(const Options& o, const std::string& scratch, const std::function<void(double)>& nap) {
  DdsReport r;
  const double listen_s = o.warmup + o.seconds + 30;
  // System calls, per acquisition cycle (strace slows the daemon: per cycle
  // is what does not depend on how much).
  for (bool dds : {false, true}) {
    auto d = start(o, scratch, dds);
    std::unique_ptr<test::ListenerProcess> l;
    if (dds) l = subscribe({"--quiet"}, listen_s);
    nap(o.warmup);
    const SyscallCount c = count_syscalls(o.strace, d->pid(), o.seconds, nap, scratch);
    stop(*d);
    if (!c.error.empty()) throw std::runtime_error("counting system calls: " + c.error);
    const double cycles = static_cast<double>(c.calls_of("clock_nanosleep"));
    if (cycles <= 0) throw std::runtime_error("no acquisition cycle under strace");
    (dds ? r.calls_per_cycle_with : r.calls_per_cycle_without) = static_cast<double>(c.calls) / cycles;
    (dds ? r.top_with : r.top_without) = top_calls(c);
    std::printf("[dds] system calls at 1 kHz %s: %.2f a cycle; %s\n",
                dds ? "with [dds] and one subscriber" : "without [dds]",
                dds ? r.calls_per_cycle_with : r.calls_per_cycle_without, (dds ? r.top_with : r.top_without).c_str());
    std::fflush(stdout);
  }
  // CPU, alternating pairs.
  for (int i = 0; i < o.pairs; ++i) {
    for (bool dds : {false, true}) {
      auto d = start(o, scratch, dds);
      std::unique_ptr<test::ListenerProcess> l;
      if (dds) l = subscribe({"--quiet"}, listen_s);
      nap(o.warmup);
      const CpuSnap a = cpu_snap(d->pid());
      nap(o.seconds);
      const CpuSnap b = cpu_snap(d->pid());
      (dds ? r.cpu_with : r.cpu_without).push_back(cpu_between(a, b).sched_pct);
      stop(*d);
    }
    std::printf("[dds] CPU at 1 kHz, pair %d/%d: %.2f %% of one core without [dds], %.2f %% with one subscriber\n",
                i + 1, o.pairs, r.cpu_without.back(), r.cpu_with.back());
    std::fflush(stdout);
  }
  // Latency: a DDS subscriber and a socket client of the same daemon.
  for (int rep = 0; rep < o.reps; ++rep) {
    auto d = start(o, scratch, true);
    const auto n = static_cast<long>(kRate * o.latency_seconds);
    auto l = subscribe({"--quiet", "--latency", "--count", std::to_string(n)}, o.warmup + o.latency_seconds + 20);
    ClientGroup socket(d->socket_path(), 1, static_cast<std::size_t>(n) + 1024, o.client_priority);
    const std::int64_t from = mono_ns();
    socket.set_window(from, from + static_cast<std::int64_t>(o.latency_seconds * 1e9));
    DdsReport::Latency dl;
    for (;;) {
      auto line = l->line(std::chrono::milliseconds(static_cast<int>((o.latency_seconds + 20) * 1000)));
      if (!line) throw std::runtime_error("the DDS subscriber gave no latency summary");
      std::istringstream in(*line);
      std::string tag;
      in >> tag >> dl.n >> dl.p50_us >> dl.p99_us >> dl.max_us;
      if (tag == "latency" && in) break;
    }
    nap(0.3);
    socket.stop();
    socket.check();
    stop(*d);
    const auto lat = socket.pooled_latency_ns();
    if (lat.empty()) throw std::runtime_error("no sample reached the socket client");
    DdsReport::Latency sl;
    sl.n = lat.size();
    const auto at = [&](double p) { return 1e-3 * static_cast<double>(lat[static_cast<std::size_t>(p * static_cast<double>(lat.size() - 1))]); };
    sl.p50_us = at(0.5);
    sl.p99_us = at(0.99);
    sl.max_us = at(1.0);
    r.dds.push_back(dl);
    r.socket.push_back(sl);
    std::printf("[dds] latency at 1 kHz, run %d/%d: DDS subscriber p50 %.0f, p99 %.0f, max %.0f us (%zu samples); "
                "socket client p50 %.0f, p99 %.0f, max %.0f us (%zu)\n",
                rep + 1, o.reps, dl.p50_us, dl.p99_us, dl.max_us, dl.n, sl.p50_us, sl.p99_us, sl.max_us, sl.n);
    std::fflush(stdout);
  }
  return r;
}

bool print_dds(const DdsReport& r, const Options& o,
               const std::function<void(const std::string&, const std::string&, const std::string&,
                                        const std::string&)>& row) {
  const double extra = r.calls_per_cycle_with - r.calls_per_cycle_without;
  const bool ok = extra <= kExtraCallsTarget;
  row("DDS: system calls a sample, 1 kHz, 1 subscriber",
      fmt("+%.2f (%.2f with [dds], %.2f without)", extra, r.calls_per_cycle_with, r.calls_per_cycle_without),
      fmt("<= +%.0f", kExtraCallsTarget), ok ? "PASS" : "FAIL");
  if (!r.cpu_with.empty()) {
    std::vector<double> ratio;
    for (std::size_t i = 0; i < r.cpu_with.size(); ++i) ratio.push_back(r.cpu_with[i] / r.cpu_without[i]);
    row(fmt("DDS: CPU with / without, 1 kHz, %zu pairs", r.cpu_with.size()),
        fmt("%.2f x: %.2f %% with, %.2f %% without", median(ratio), median(r.cpu_with), median(r.cpu_without)),
        "(reported)", "-");
  }
  std::vector<double> d50, d99, s50, s99;
  for (const auto& l : r.dds) {
    d50.push_back(l.p50_us);
    d99.push_back(l.p99_us);
  }
  for (const auto& l : r.socket) {
    s50.push_back(l.p50_us);
    s99.push_back(l.p99_us);
  }
  if (!d50.empty())
    row(fmt("DDS: latency, 1 kHz, %zu runs (medians)", d50.size()),
        fmt("DDS subscriber p50 %.0f, p99 %.0f us; socket client p50 %.0f, p99 %.0f us", median(d50), median(d99),
            median(s50), median(s99)),
        "(reported)", "-");
  std::printf("  DDS runs: [dds] on the sim backend at 1 kHz, one imufuse_cyclone_listener (best effort) on the\n"
              "  loopback, %.0f s windows; system calls are strace -c -f of the daemon, per acquisition cycle;\n"
              "  DDS latency = CLOCK_REALTIME at the subscriber's take - header.stamp, socket latency as above.\n",
              o.seconds);
  return ok;
}

}  // namespace imufuse::report
