// What this machine charges for the daemon's wake-ups alone (a report, not a
// timed test):
//   BUILD/tests/bench/report_wakeup_floor [--seconds S] [--rate HZ] [--clients N]
//                                         [--io-priority P]
// The SPEC §4 design fixes the wake-ups of every sample: the acquisition
// thread wakes on its clock, hands the sample off with an eventfd write, the
// I/O thread wakes on that and sends the sample to every client, and each
// client wakes on its socket. This program does exactly those wake-ups and
// nothing else: no bus read, no fusion, no JSON, no mirror. A "sample" is 200
// bytes of zeros with a CLOCK_MONOTONIC stamp in front.
//
// It prints the CPU of the two "daemon" threads (schedstat, ns) and the
// stamp -> client recv latency. Whatever the real daemon spends beyond these
// figures is its own work; whatever these figures already spend is the cost
// of the design on this machine, which no daemon code can go below.
#include <pthread.h>
#include <sched.h>
#include <fcntl.h>
#include <sys/epoll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <sys/syscall.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace {

constexpr std::size_t kSampleBytes = 200;  // about one JSON IMU line

std::int64_t mono_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

long long run_ns_of(pid_t tid) {
  std::ifstream in("/proc/self/task/" + std::to_string(tid) + "/schedstat");
  long long ns = 0;
  in >> ns;
  return ns;
}

pid_t gettid_() { return static_cast<pid_t>(::syscall(SYS_gettid)); }

bool make_fifo(int priority) {
  if (priority <= 0) return true;
  sched_param sp{};
  sp.sched_priority = priority;
  return pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp) == 0;
}

struct Options {
  double seconds = 10;
  double rate = 200;
  int clients = 4;
  int io_priority = 40;  // the acquisition thread is SCHED_FIFO 50; these are the daemon's defaults
  int cpu = -2;          // both threads on this CPU; -1 none; -2 the last online CPU
};

void pin(int cpu) {
  if (cpu < 0) return;
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  if (pthread_setaffinity_np(pthread_self(), sizeof set, &set) != 0)
    std::fprintf(stderr, "report_wakeup_floor: cannot pin to CPU %d\n", cpu);
}

struct Result {
  double acq_pct = 0, io_pct = 0;
  std::vector<std::int64_t> latency_ns;
};

Result run(const Options& o) {
  const int efd = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  std::vector<int> server_end, client_end;
  for (int i = 0; i < o.clients; ++i) {
    int sv[2];
    if (::socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, sv) != 0) throw std::runtime_error("socketpair");
    ::fcntl(sv[0], F_SETFL, O_NONBLOCK);
    server_end.push_back(sv[0]);
    client_end.push_back(sv[1]);
  }
  std::atomic<bool> stop{false};
  std::atomic<std::int64_t> window_from{0}, window_to{0};
  std::atomic<pid_t> acq_tid{0}, io_tid{0};
  // The "spsc queue": the stamp of the latest sample.
  std::atomic<std::int64_t> latest{0};

  std::vector<std::vector<std::int64_t>> lat(static_cast<std::size_t>(o.clients));
  std::vector<std::thread> readers;
  for (int i = 0; i < o.clients; ++i)
    readers.emplace_back([&, i] {
      timeval tv{0, 100000};
      ::setsockopt(client_end[static_cast<std::size_t>(i)], SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
      std::vector<char> buf(1 << 16);
      while (!stop.load(std::memory_order_relaxed)) {
        const ssize_t n = ::recv(client_end[static_cast<std::size_t>(i)], buf.data(), buf.size(), 0);
        const std::int64_t now = mono_ns();
        if (n <= 0) continue;
        for (ssize_t at = 0; at + static_cast<ssize_t>(kSampleBytes) <= n; at += kSampleBytes) {
          std::int64_t t;
          std::memcpy(&t, buf.data() + at, sizeof t);
          if (t >= window_from.load(std::memory_order_relaxed) && t < window_to.load(std::memory_order_relaxed))
            lat[static_cast<std::size_t>(i)].push_back(now - t);
        }
      }
    });

  std::thread io([&] {
    io_tid = gettid_();
    pin(o.cpu);
    if (!make_fifo(o.io_priority)) std::fprintf(stderr, "report_wakeup_floor: I/O SCHED_FIFO not granted\n");
    const int ep = ::epoll_create1(EPOLL_CLOEXEC);
    epoll_event ev{};
    ev.events = EPOLLIN;
    ::epoll_ctl(ep, EPOLL_CTL_ADD, efd, &ev);
    char sample[kSampleBytes] = {};
    while (!stop.load(std::memory_order_relaxed)) {
      epoll_event got{};
      if (::epoll_wait(ep, &got, 1, 100) <= 0) continue;
      std::uint64_t count;
      [[maybe_unused]] ssize_t r = ::read(efd, &count, sizeof count);
      const std::int64_t t = latest.load(std::memory_order_acquire);
      std::memcpy(sample, &t, sizeof t);
      for (int fd : server_end) [[maybe_unused]] ssize_t w = ::send(fd, sample, sizeof sample, MSG_NOSIGNAL);
    }
    ::close(ep);
  });

  std::thread acq([&] {
    acq_tid = gettid_();
    pin(o.cpu);
    if (!make_fifo(50)) std::fprintf(stderr, "report_wakeup_floor: acquisition SCHED_FIFO not granted\n");
    const auto period = static_cast<std::int64_t>(1e9 / o.rate);
    std::int64_t next = mono_ns() + period;
    while (!stop.load(std::memory_order_relaxed)) {
      timespec ts{static_cast<time_t>(next / 1000000000LL), static_cast<long>(next % 1000000000LL)};
      while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
      }
      latest.store(mono_ns(), std::memory_order_release);
      const std::uint64_t one = 1;
      [[maybe_unused]] ssize_t w = ::write(efd, &one, sizeof one);
      next += period;
      if (mono_ns() > next) next = mono_ns() + period;
    }
  });

  std::this_thread::sleep_for(std::chrono::seconds(1));  // warm-up
  const long long a0 = run_ns_of(acq_tid), i0 = run_ns_of(io_tid);
  const std::int64_t t0 = mono_ns();
  window_from = t0;
  window_to = t0 + static_cast<std::int64_t>(o.seconds * 1e9);
  std::this_thread::sleep_for(std::chrono::duration<double>(o.seconds));
  const long long a1 = run_ns_of(acq_tid), i1 = run_ns_of(io_tid);
  const double wall = static_cast<double>(mono_ns() - t0) * 1e-9;
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  stop = true;
  acq.join();
  io.join();
  for (auto& r : readers) r.join();
  for (int fd : server_end) ::close(fd);
  for (int fd : client_end) ::close(fd);
  ::close(efd);

  Result res;
  res.acq_pct = 100.0 * static_cast<double>(a1 - a0) * 1e-9 / wall;
  res.io_pct = 100.0 * static_cast<double>(i1 - i0) * 1e-9 / wall;
  for (auto& v : lat) res.latency_ns.insert(res.latency_ns.end(), v.begin(), v.end());
  std::sort(res.latency_ns.begin(), res.latency_ns.end());
  return res;
}

double pct_us(const std::vector<std::int64_t>& v, double p) {
  if (v.empty()) return 0;
  const auto k = static_cast<std::size_t>(std::ceil(p / 100.0 * static_cast<double>(v.size()))) - 1;
  return 1e-3 * static_cast<double>(v[std::min(k, v.size() - 1)]);
}

void usage(std::FILE* to) {
  std::fprintf(to,
               "usage: report_wakeup_floor [--seconds S] [--rate HZ] [--clients N] [--io-priority P] [--cpu N]\n\n"
               "Does only the wake-ups the daemon's design needs per sample (clock -> acquisition\n"
               "thread at SCHED_FIFO 50 -> eventfd -> I/O thread -> a 200-byte send to each of N\n"
               "clients -> each client's recv) and prints their CPU and latency: the floor of this\n"
               "machine under imufused's own figures.\n\n"
               "  --seconds S      measuring window (default 10)\n"
               "  --rate HZ        sample rate (default 200)\n"
               "  --clients N      client threads (default 4)\n"
               "  --io-priority P  SCHED_FIFO for the I/O thread (default 40, the daemon's; 0 = normal)\n"
               "  --cpu N          both threads on CPU N (default: the last CPU, as the daemon; -1 = any)\n"
               "  --help           this text\n");
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](double lo, double hi) {
      char* end = nullptr;
      const double v = i + 1 < argc ? std::strtod(argv[++i], &end) : std::nan("");
      if (!end || *end || !(v >= lo && v <= hi)) {
        std::fprintf(stderr, "report_wakeup_floor: %s needs a number in [%g, %g] (try --help)\n", a.c_str(), lo, hi);
        std::exit(64);
      }
      return v;
    };
    if (a == "--help" || a == "-h") {
      usage(stdout);
      return 0;
    } else if (a == "--seconds") {
      o.seconds = value(1, 3600);
    } else if (a == "--rate") {
      o.rate = value(1, 10000);
    } else if (a == "--clients") {
      o.clients = static_cast<int>(value(1, 1000));
    } else if (a == "--io-priority") {
      o.io_priority = static_cast<int>(value(0, 49));
    } else if (a == "--cpu") {
      o.cpu = static_cast<int>(value(-1, 1023));
    } else {
      std::fprintf(stderr, "report_wakeup_floor: unknown option %s (try --help)\n", a.c_str());
      return 64;
    }
  }
  if (o.cpu == -2) o.cpu = static_cast<int>(sysconf(_SC_NPROCESSORS_ONLN) - 1);
  try {
    const Result r = run(o);
    std::printf("wake-up floor: %g Hz, %d clients, I/O thread %s, both threads on %s, %g s\n", o.rate, o.clients,
                o.io_priority > 0 ? ("SCHED_FIFO " + std::to_string(o.io_priority)).c_str() : "normal scheduling",
                o.cpu >= 0 ? ("CPU " + std::to_string(o.cpu)).c_str() : "any CPU", o.seconds);
    std::printf("  CPU      acquisition %.2f %% + I/O %.2f %% = %.2f %% of one core\n", r.acq_pct, r.io_pct,
                r.acq_pct + r.io_pct);
    std::printf("  latency  p50 %.0f us, p99 %.0f us, max %.0f us over %zu client samples\n",
                pct_us(r.latency_ns, 50), pct_us(r.latency_ns, 99), pct_us(r.latency_ns, 100), r.latency_ns.size());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "report_wakeup_floor: %s\n", e.what());
    return 2;
  }
  return 0;
}
