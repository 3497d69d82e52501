// The soak (issue 12), a test that is a report:
//   BUILD/tests/soak/imufuse_soak [--seconds S] [--rate HZ] [--clients N] [--imufused PATH] [--dir DIR]
//                                 [--no-faults]
// It starts the real imufused on the sim backend (fork/exec through the test
// harness) at 1 kHz with realtime.priority = 0 (no privileges needed) and four
// sensor faults from acquisition.sim.faults that fire during the run, connects
// N clients in threads of this program (soak_clients.hpp: fast, slow and
// reconnecting) and watches the daemon's VmRSS once a second. It passes when
//   - the daemon neither crashes nor exits, and exits 0 on SIGTERM at the end;
//   - no fast client lost a sample (no gap in seq, no DROPPED), and the stream
//     kept flowing through the faults (>= 90 % of rate x time to every fast client);
//   - every slow client was dropped for, was told so (DROPPED adds up to the
//     gaps in seq) and stayed connected;
//   - every reconnecting client's replies came, in order, and the daemon's
//     client count is back to the steady clients once they stop;
//   - max(VmRSS) after the warm-up (20 % of the run, at least 20 s) minus VmRSS
//     at its end is under 1 MiB.
// Exit status: 0 all of that holds, 1 a criterion failed, 2 the run could not
// be made, 64 usage, 130 interrupted. ctest runs the 3-minute default
// (label soak); the README gives the 1-hour figures.
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "daemon_process.hpp"
#include "proc_stats.hpp"
#include "report_util.hpp"
#include "soak_clients.hpp"
#include "temp_dir.hpp"

#ifndef IMUFUSED_BIN
#define IMUFUSED_BIN "imufused"
#endif

namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;
using imufuse::report::fmt;
using imufuse::report::loadavg;
using imufuse::report::mem_of;
using imufuse::soak::ClientKind;
using imufuse::soak::SoakClient;
using imufuse::soak::SoakControl;
using imufuse::test::DaemonProcess;
using imufuse::test::TempDir;
using imufuse::test::TestClient;
using json = nlohmann::json;

constexpr double kMiB = 1024.0 * 1024.0;
constexpr double kRssGrowthLimit = 1.0 * kMiB;
constexpr double kMinFlow = 0.90;  // of rate x time, to every fast client

std::atomic<bool> g_interrupted{false};
extern "C" void on_signal(int) { g_interrupted.store(true); }

struct Options {
  double seconds = 180;
  double rate = 1000;
  int clients = 16;
  std::string imufused = IMUFUSED_BIN;
  std::string dir = "/dev/shm";  // tmpfs, as /run is on a real host (the mirror writes at 10 Hz)
  bool faults = true;
};

// The injected faults, at fixed fractions of the run so that they all fire
// after the warm-up, inside the window whose RSS is judged.
struct Fault {
  double at_s;
  std::string spec;  // acquisition.sim.faults syntax, without "@T"
};

std::vector<Fault> fault_plan(double seconds) {
  auto at = [&](double f) { return std::round(f * seconds * 10) / 10; };
  return {{at(0.30), "1:dead"}, {at(0.45), "2:step:0.05:gyro_x"}, {at(0.60), "3:noise:3.4"}, {at(0.75), "0:stuck"}};
}

std::string config_text(const Options& o, const std::vector<Fault>& faults) {
  std::string faults_toml;
  for (const Fault& f : faults) faults_toml += fmt("%s\"%s@%g\"", faults_toml.empty() ? "" : ", ", f.spec.c_str(), f.at_s);
  return fmt("[acquisition]\nbackend = \"sim\"\nrate = %g\n\n[acquisition.sim]\nseed = 1\n%s\n"
             "[realtime]\npriority = 0\n\n"
             // Room for every client (and the soak's own status queries) from the one uid.
             "[socket]\nmax_clients = %d\nmax_clients_per_uid = %d\n",
             o.rate, faults.empty() ? "" : ("faults = [" + faults_toml + "]\n").c_str(), o.clients + 64,
             o.clients + 32);
}

struct Status {
  bool ok = false;
  std::string error;
  double samples = 0, overruns = 0, dropped = 0, clients = 0, rate = 0;
  double jitter_p99_us = 0, latency_p99_us = 0;
  std::string in_use;  // "0: out excluded (stuck); 1: ..."
};

Status query_status(const std::string& socket) {
  Status s;
  try {
    TestClient c(socket);
    c.send("{\"cmd\":\"status\"}\n");
    const auto line = c.line_of("STATUS", 10000ms);
    if (!line) {
      s.error = "no STATUS within 10 s";
      return s;
    }
    const json j = json::parse(*line, nullptr, false);
    auto num = [](const json& o, const char* k) {
      const auto it = o.find(k);
      return it != o.end() && it->is_number() ? it->get<double>() : std::nan("");
    };
    s.samples = num(j, "samples");
    s.overruns = num(j, "overruns");
    s.dropped = num(j, "dropped");
    s.clients = num(j, "clients");
    s.rate = num(j, "rate");
    if (j.contains("jitter_ns")) s.jitter_p99_us = 1e-3 * num(j["jitter_ns"], "p99");
    if (j.contains("latency_ns")) s.latency_p99_us = 1e-3 * num(j["latency_ns"], "p99");
    if (j.contains("sensors") && j["sensors"].is_array())
      for (const auto& e : j["sensors"]) {
        // Protocol 1.3 adds each sensor's health: "excluded (stuck)".
        std::string health;
        if (const auto h = e.find("health"); h != e.end() && h->is_object())
          health = fmt(" %s (%s)", h->value("state", "?").c_str(), h->value("reason", "?").c_str());
        s.in_use += fmt("%s%d: %s%s", s.in_use.empty() ? "" : "; ", e.value("index", -1),
                        e.value("in_use", false) ? "in use" : "out", health.c_str());
      }
    s.ok = true;
  } catch (const std::exception& e) {
    s.error = e.what();
  }
  return s;
}

// The soak's clients, one thread each.
class Clients {
 public:
  Clients(const std::string& socket, int n, double rate_hz) {
    control_.socket = socket;
    control_.rate_hz = rate_hz;
    const auto kinds = imufuse::soak::client_mix(n);
    for (int i = 0; i < n; ++i) clients_.push_back(std::make_unique<SoakClient>(kinds[i], i, control_));
    for (auto& c : clients_) threads_.emplace_back([p = c.get()] { p->run(); });
  }
  ~Clients() { join_all(); }
  Clients(const Clients&) = delete;
  Clients& operator=(const Clients&) = delete;

  void stop_reconnecting() {
    control_.stop_reconnecting.store(true);
    for (std::size_t i = 0; i < clients_.size(); ++i)
      if (imufuse::soak::is_reconnecting(clients_[i]->kind()) && threads_[i].joinable()) threads_[i].join();
  }
  void ending() { control_.ending.store(true); }
  void join_all() {
    control_.stop.store(true);
    for (auto& t : threads_)
      if (t.joinable()) t.join();
  }
  const std::vector<std::unique_ptr<SoakClient>>& all() const { return clients_; }
  int steady() const {
    return static_cast<int>(std::count_if(clients_.begin(), clients_.end(), [](const auto& c) {
      return !imufuse::soak::is_reconnecting(c->kind());
    }));
  }

 private:
  SoakControl control_;
  std::vector<std::unique_ptr<SoakClient>> clients_;
  std::vector<std::thread> threads_;
};

struct KindTotals {
  int n = 0, failed = 0;
  std::uint64_t samples = 0, missing = 0, dropped_msgs = 0, dropped = 0, connections = 0, replies = 0, midline = 0;
  std::uint64_t min_samples = UINT64_MAX;
};

KindTotals totals(const Clients& cs, bool (*pick)(ClientKind)) {
  KindTotals t;
  for (const auto& c : cs.all()) {
    if (!pick(c->kind())) continue;
    const auto& k = c->counts();
    ++t.n;
    t.failed += k.failed.load() ? 1 : 0;
    t.samples += k.samples.load();
    t.min_samples = std::min<std::uint64_t>(t.min_samples, k.samples.load());
    t.missing += k.seq_missing.load();
    t.dropped_msgs += k.dropped_msgs.load();
    t.dropped += k.dropped.load();
    t.connections += k.connections.load();
    t.replies += k.replies.load();
    t.midline += k.midline_closes.load();
  }
  if (t.n == 0) t.min_samples = 0;
  return t;
}

unsigned long long ull(std::uint64_t v) { return static_cast<unsigned long long>(v); }
std::string mib(double bytes) { return fmt("%.2f MiB", bytes / kMiB); }
const char* mark(bool pass) { return pass ? "PASS" : "FAIL"; }

void row(const std::string& what, const std::string& measured, const std::string& criterion, const char* result) {
  std::printf("  %-24s %-6s %-28s %s\n", what.c_str(), result, criterion.c_str(), measured.c_str());
}

void usage(std::FILE* to) {
  std::fprintf(to,
               "usage: imufuse_soak [--seconds S] [--rate HZ] [--clients N] [--imufused PATH] [--dir DIR]\n"
               "                    [--no-faults]\n\n"
               "Soaks the real imufused on the sim backend: N clients (fast, slow and reconnecting) and\n"
               "four injected sensor faults (at 30, 45, 60 and 75 %% of the run), VmRSS sampled once a second.\n"
               "Passes when the daemon does not crash and exits 0 on SIGTERM, fast clients lose no sample,\n"
               "slow ones are dropped for, told and kept, and VmRSS grows < 1 MiB after the warm-up\n"
               "(20 %% of the run, at least 20 s).\n"
               "Exit status: 0 passed, 1 a criterion failed, 2 the run failed, 64 usage, 130 interrupted.\n\n"
               "  --seconds S      length of the run (default 180; 3600 for the README's hour)\n"
               "  --rate HZ        acquisition.rate (default 1000)\n"
               "  --clients N      clients (default 16: 6 fast, 3 slow, 7 reconnecting)\n"
               "  --imufused PATH  the daemon binary (default %s)\n"
               "  --dir DIR        where the socket, mirror and config go (default /dev/shm)\n"
               "  --no-faults      no acquisition.sim.faults (diagnosis)\n"
               "  --help           this text\n",
               IMUFUSED_BIN);
}

int run(const Options& o) {
  const std::vector<Fault> faults = o.faults ? fault_plan(o.seconds) : std::vector<Fault>{};
  const double warmup = std::max(0.2 * o.seconds, 20.0);
  std::printf("imufuse soak: %s\n", o.imufused.c_str());
  std::printf("%.0f s at %g Hz (sim backend, realtime.priority 0), %d clients; warm-up %.0f s; load average %s; "
              "%ld CPUs\n",
              o.seconds, o.rate, o.clients, warmup, loadavg().c_str(), sysconf(_SC_NPROCESSORS_ONLN));
  std::string plan;
  for (const Fault& f : faults) plan += fmt("%s%s@%g", plan.empty() ? "" : ", ", f.spec.c_str(), f.at_s);
  std::printf("faults: %s\n", plan.empty() ? "none (--no-faults)" : plan.c_str());
  std::fflush(stdout);

  TempDir dir;
  const std::string conf = dir.path("imufused.conf");
  imufuse::test::write_file(conf, config_text(o, faults));
  DaemonProcess daemon(o.imufused, {"--config", conf}, dir.dir().string());
  const pid_t pid = daemon.pid();
  const auto t0 = Clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(Clock::now() - t0).count(); };

  Clients clients(daemon.socket_path(), o.clients, o.rate);
  std::vector<std::pair<double, double>> rss;  // (s, VmRSS bytes)
  double hwm = std::nan("");                   // the last VmHWM (peak RSS) seen
  std::optional<int> early_exit;
  double next_progress = 10;
  while (elapsed() < o.seconds && !g_interrupted.load()) {
    std::this_thread::sleep_for(std::min(1.0, o.seconds - elapsed()) * 1s);
    if ((early_exit = daemon.wait(1ms))) break;
    const imufuse::report::Mem m = mem_of(pid);
    if (!std::isnan(m.rss)) rss.emplace_back(elapsed(), m.rss);
    if (!std::isnan(m.hwm)) hwm = m.hwm;
    if (elapsed() >= next_progress) {
      next_progress += 10;
      const KindTotals f = totals(clients, imufuse::soak::is_fast), s = totals(clients, imufuse::soak::is_slow),
                       r = totals(clients, imufuse::soak::is_reconnecting);
      std::fprintf(stderr,
                   "[%4.0f s] VmRSS %s; fast: %llu samples, %llu lost; slow: %llu DROPPED (%llu samples); "
                   "reconnecting: %llu connections; failed clients %d; load %s\n",
                   elapsed(), mib(rss.empty() ? 0 : rss.back().second).c_str(), ull(f.samples), ull(f.missing),
                   ull(s.dropped_msgs), ull(s.dropped), ull(r.connections), f.failed + s.failed + r.failed,
                   loadavg().c_str());
    }
  }
  const double ran = elapsed();
  if (g_interrupted.load()) {
    std::fprintf(stderr, "imufuse_soak: interrupted after %.0f s\n", ran);
    clients.ending();
    daemon.signal(SIGTERM);
    daemon.wait(10s);
    return 130;
  }

  // The end: the reconnecting clients stop, the daemon must be back to the
  // steady ones (+ this query); then SIGTERM with the steady ones connected.
  Status st, settled;
  int expected_clients = clients.steady() + 1;
  if (!early_exit) {
    clients.stop_reconnecting();
    for (auto until = Clock::now() + 5s; Clock::now() < until;) {
      settled = query_status(daemon.socket_path());
      if (!settled.ok || settled.clients == expected_clients) break;
      std::this_thread::sleep_for(250ms);
    }
    st = settled;
  }
  std::optional<int> exit_status = early_exit;
  if (!early_exit) {
    clients.ending();
    daemon.signal(SIGTERM);
    exit_status = daemon.wait(10s);
  }
  clients.join_all();
  const std::string log = daemon.log();

  // The verdict.
  const auto& all = clients.all();
  const KindTotals fast = totals(clients, imufuse::soak::is_fast), slow = totals(clients, imufuse::soak::is_slow),
                   rec = totals(clients, imufuse::soak::is_reconnecting);
  std::vector<std::string> failures;
  for (const auto& c : all)
    if (!c->error().empty())
      failures.push_back(fmt("client %d (%s): %s", c->index(), imufuse::soak::kind_name(c->kind()), c->error().c_str()));

  const bool alive = !early_exit;
  const bool clean_exit = exit_status && *exit_status == 0;
  bool fast_ok = fast.failed == 0 && fast.missing == 0 && fast.dropped_msgs == 0;
  double worst_flow = 1e9, worst_step_ms = 0;
  for (const auto& c : all) {
    if (!imufuse::soak::is_fast(c->kind())) continue;
    const double span_s = 1e-9 * static_cast<double>(c->last_t_ns() - c->first_t_ns());
    // Samples over what the rate gives in the time they span: a stall of
    // acquisition shows here, a lost sample in fast.missing.
    const double flow = span_s > 0 ? static_cast<double>(c->counts().samples.load()) / (o.rate * span_s) : 0;
    worst_flow = std::min(worst_flow, flow);
    worst_step_ms = std::max(worst_step_ms, 1e-6 * static_cast<double>(c->max_step_ns()));
  }
  if (fast.n == 0) worst_flow = std::nan("");
  const bool flow_ok = fast.n == 0 || worst_flow >= kMinFlow;
  bool slow_ok = slow.failed == 0;
  for (const auto& c : all)
    if (imufuse::soak::is_slow(c->kind()) && c->counts().dropped_msgs.load() == 0) {
      slow_ok = false;
      failures.push_back(fmt("client %d (%s): never got a DROPPED", c->index(), imufuse::soak::kind_name(c->kind())));
    }
  const bool rec_ok = rec.failed == 0;
  const bool settled_ok = alive && settled.ok && settled.clients == expected_clients;

  double rss_warm = std::nan(""), rss_max = std::nan(""), rss_end = std::nan("");
  for (const auto& [t, m] : rss) {
    if (t <= warmup) rss_warm = m;
    else rss_max = std::isnan(rss_max) ? m : std::max(rss_max, m);
  }
  if (!rss.empty()) rss_end = rss.back().second;
  const bool rss_measured = !std::isnan(rss_warm) && !std::isnan(rss_max);
  const bool rss_ok = rss_measured && rss_max - rss_warm < kRssGrowthLimit;

  std::printf("\nresults after %.0f s (load average %s at the end)\n", ran, loadavg().c_str());
  row("what", "measured", "criterion", "result");
  row("daemon", alive ? fmt("ran %.0f s; SIGTERM: %s", ran,
                             exit_status ? fmt("exit %d", *exit_status).c_str() : "no exit within 10 s").c_str()
                      : fmt("EXITED after %.0f s with %d", ran, *early_exit).c_str(),
      "no crash; SIGTERM -> exit 0", mark(alive && clean_exit));
  row(fmt("fast clients (%d)", fast.n),
      fmt("%llu samples (fewest %llu), %llu missing from seq, %llu DROPPED", ull(fast.samples), ull(fast.min_samples),
          ull(fast.missing), ull(fast.dropped_msgs)),
      "none lost", mark(fast_ok));
  row("  flow through faults",
      fmt("each >= %.1f %% of rate x time; longest t_ns step %.1f ms", 100 * worst_flow, worst_step_ms),
      fmt(">= %.0f %%", 100 * kMinFlow), mark(flow_ok));
  row(fmt("slow clients (%d)", slow.n),
      fmt("%llu samples, %llu DROPPED messages for %llu samples; gaps = counts; %d disconnected or failed",
          ull(slow.samples), ull(slow.dropped_msgs), ull(slow.dropped), slow.failed),
      "each dropped, told, kept", mark(slow_ok));
  row(fmt("reconnecting (%d)", rec.n),
      fmt("%llu connections, %llu replies checked, %llu mid-line closes, %llu samples", ull(rec.connections),
          ull(rec.replies), ull(rec.midline), ull(rec.samples)),
      "every reply, in order", mark(rec_ok));
  row("clients after the churn",
      settled.ok ? fmt("status: %.0f connected (steady %d + this query)", settled.clients, clients.steady())
                 : "no status: " + settled.error,
      fmt("= %d", expected_clients), mark(settled_ok));
  row("VmRSS",
      rss_measured ? fmt("%s at %.0f s (warm-up end), max after %s, at the end %s: growth %s; VmHWM %s",
                         mib(rss_warm).c_str(), warmup, mib(rss_max).c_str(), mib(rss_end).c_str(),
                         mib(rss_max - rss_warm).c_str(), mib(hwm).c_str())
                   : std::string("not measured (run shorter than the warm-up?)"),
      "growth < 1 MiB", mark(rss_ok));
  if (st.ok)
    row("daemon status",
        fmt("%.0f samples (%.1f Hz), %.0f overruns, %.0f dropped, jitter p99 %.0f us, latency p99 %.0f us", st.samples,
            st.rate, st.overruns, st.dropped, st.jitter_p99_us, st.latency_p99_us),
        "(report)", "-");
  if (st.ok) row("sensors at the end", st.in_use, "(report)", "-");
  for (const auto& c : all) {
    if (!imufuse::soak::is_fast(c->kind()) || c->used_changes().empty()) continue;
    std::string seen;
    const std::int64_t start = c->used_changes().front().first;
    for (const auto& [t, used] : c->used_changes())
      seen += fmt("%s0x%x at +%.1f s", seen.empty() ? "" : ", ", used, 1e-9 * static_cast<double>(t - start));
    row("used mask, fast client", seen, "(report)", "-");
    break;
  }
  for (const auto& f : failures) std::printf("  failure: %s\n", f.c_str());
  const bool pass = alive && clean_exit && fast_ok && flow_ok && slow_ok && rec_ok && settled_ok && rss_ok;
  if (!pass) {
    const std::size_t keep = 4000;
    std::printf("\nimufused log (last %zu bytes):\n%s\n", keep,
                log.size() > keep ? log.substr(log.size() - keep).c_str() : log.c_str());
  }
  std::printf("\nverdict: %s\n", pass ? "PASS" : "FAIL");
  return pass ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](double lo, double hi) {
      if (i + 1 >= argc) throw std::invalid_argument(a + " needs a value");
      char* end = nullptr;
      const double v = std::strtod(argv[++i], &end);
      if (*end || !(v >= lo && v <= hi)) throw std::invalid_argument(a + fmt(" needs a number from %g to %g", lo, hi));
      return v;
    };
    try {
      if (a == "--help" || a == "-h") {
        usage(stdout);
        return 0;
      } else if (a == "--seconds") {
        o.seconds = value(5, 7 * 86400);
      } else if (a == "--rate") {
        o.rate = value(1, 1000);
      } else if (a == "--clients") {
        o.clients = static_cast<int>(value(1, 1000));
      } else if (a == "--imufused" && i + 1 < argc) {
        o.imufused = argv[++i];
      } else if (a == "--dir" && i + 1 < argc) {
        o.dir = argv[++i];
      } else if (a == "--no-faults") {
        o.faults = false;
      } else {
        throw std::invalid_argument("unknown option " + a);
      }
    } catch (const std::invalid_argument& e) {
      std::fprintf(stderr, "imufuse_soak: %s (try --help)\n", e.what());
      return 64;
    }
  }
  if (::access(o.imufused.c_str(), X_OK) != 0) {
    std::fprintf(stderr, "imufuse_soak: %s: not an executable (build the imufused target, or --imufused PATH)\n",
                 o.imufused.c_str());
    return 64;
  }
  if (::access(o.dir.c_str(), W_OK) != 0) {
    std::fprintf(stderr, "imufuse_soak: --dir %s: not a writable directory\n", o.dir.c_str());
    return 64;
  }
  ::setenv("TMPDIR", o.dir.c_str(), 1);  // TempDir makes its directory there
  struct sigaction sa{};
  sa.sa_handler = on_signal;
  for (int s : {SIGINT, SIGTERM, SIGHUP}) sigaction(s, &sa, nullptr);
  ::signal(SIGPIPE, SIG_IGN);
  try {
    return run(o);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "imufuse_soak: %s\n", e.what());
    return 2;
  }
}
