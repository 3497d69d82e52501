// imufuse_vm_wire_slave: the wire-level MPU slaves of gpio_sim_wire_slave.hpp
// as a program of their own, so that a bit-bang master in another process (the
// daemon's gpio backend) can be run against them in the guest.
//
//   imufuse_vm_wire_slave (--chip-label LABEL | --chip gpiochipN)
//                         --scl a,b,c,d --sda e,f,g,h [--buses 0,1,2] [--model NAME]
//                         [--cpu N] [--int i,j,k,l --int-hz HZ]
//
// --cpu N runs the slaves' reader on CPU N at SCHED_FIFO: pin the master to
// the same CPU (taskset, or the affinity a parent passes on) and every master
// operation is answered before its next one (WireSlaveConfig::cpu).
// Prints "ready" on stdout once the slaves are live, then serves until SIGTERM
// or SIGINT (exit 0). With --int it also pulses the INT lines at HZ, pull-up
// then pull-down, all of them in the same iteration: data-ready rising edges.
// Exit 1 on a failure, 2 on a usage error.
#include <getopt.h>
#include <sched.h>
#include <signal.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <exception>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "gpio_sim_wire_slave.hpp"
#include "imufuse/drivers/monotonic_clock.hpp"

namespace {

using imufuse::vmtest::GpioSimLines;
using imufuse::vmtest::GpioSimWireSlave;
using imufuse::vmtest::SimLinePull;
using imufuse::vmtest::WireSlaveConfig;

constexpr const char* kUsage =
    "usage: imufuse_vm_wire_slave (--chip-label LABEL | --chip gpiochipN) --scl a,b,c,d --sda e,f,g,h\n"
    "                             [--buses 0,1,2] [--model mpu9150] [--cpu N] [--int i,j,k,l --int-hz HZ]\n";

[[noreturn]] void usage_error(const std::string& why) {
  std::fprintf(stderr, "imufuse_vm_wire_slave: %s\n%s", why.c_str(), kUsage);
  std::exit(2);
}

std::vector<unsigned> parse_list(const char* text, const char* option) {
  std::vector<unsigned> out;
  const char* p = text;
  while (*p) {
    char* end = nullptr;
    errno = 0;
    const unsigned long v = std::strtoul(p, &end, 10);
    if (end == p || errno || v > 1023 || (*end && *end != ',')) {
      usage_error(std::string("bad list for --") + option + ": " + text);
    }
    out.push_back(static_cast<unsigned>(v));
    p = *end ? end + 1 : end;
  }
  if (out.empty()) usage_error(std::string("empty list for --") + option);
  return out;
}

struct Options {
  std::string chip;
  WireSlaveConfig slave;
  std::vector<unsigned> int_lines;
  double int_hz = 0;
};

Options parse_options(int argc, char** argv) {
  static const option kLong[] = {
      {"chip", required_argument, nullptr, 'c'},  {"chip-label", required_argument, nullptr, 'l'},
      {"scl", required_argument, nullptr, 's'},   {"sda", required_argument, nullptr, 'd'},
      {"buses", required_argument, nullptr, 'b'}, {"model", required_argument, nullptr, 'm'},
      {"cpu", required_argument, nullptr, 'u'},   {"int", required_argument, nullptr, 'i'},
      {"int-hz", required_argument, nullptr, 'r'}, {"help", no_argument, nullptr, 'h'},
      {nullptr, 0, nullptr, 0}};
  Options o;
  for (int c; (c = getopt_long(argc, argv, "", kLong, nullptr)) != -1;) {
    switch (c) {
      case 'c':
      case 'l':
        if (!o.chip.empty()) usage_error("give one of --chip and --chip-label");
        o.chip = optarg;
        break;
      case 's': o.slave.scl = parse_list(optarg, "scl"); break;
      case 'd': o.slave.sda = parse_list(optarg, "sda"); break;
      case 'b':
        o.slave.buses = 0;
        for (unsigned b : parse_list(optarg, "buses")) {
          if (b >= 8) usage_error("--buses: no bus " + std::to_string(b));
          o.slave.buses |= 1U << b;
        }
        break;
      case 'm': {
        const auto model = imufuse::drivers::parse_mpu_model(optarg);
        if (!model) usage_error(std::string("--model: unknown model ") + optarg);
        o.slave.model = *model;
        break;
      }
      case 'u': {
        const auto cpu = parse_list(optarg, "cpu");
        if (cpu.size() != 1 || cpu[0] >= CPU_SETSIZE) usage_error(std::string("--cpu: not one CPU: ") + optarg);
        o.slave.cpu = static_cast<int>(cpu[0]);
        break;
      }
      case 'i': o.int_lines = parse_list(optarg, "int"); break;
      case 'r':
        o.int_hz = std::atof(optarg);
        if (!(o.int_hz > 0 && o.int_hz <= 10000)) usage_error(std::string("--int-hz: out of range: ") + optarg);
        break;
      case 'h': std::fputs(kUsage, stdout); std::exit(0);
      default: usage_error("unknown option");
    }
  }
  if (optind < argc) usage_error(std::string("unexpected argument ") + argv[optind]);
  if (o.chip.empty()) usage_error("--chip or --chip-label is required");
  if (o.slave.scl.empty() || o.slave.sda.empty()) usage_error("--scl and --sda are required");
  if (o.int_lines.empty() != (o.int_hz == 0)) usage_error("--int and --int-hz go together");
  return o;
}

// Sleeps until `deadline` (CLOCK_MONOTONIC ns) unless a signal of `stop`
// comes first; true when it did.
bool wait_for_signal(const sigset_t& stop, std::uint64_t deadline) {
  for (;;) {
    const std::uint64_t now = imufuse::drivers::monotonic_ns();
    if (now >= deadline) return false;
    const std::uint64_t left = deadline - now;
    const timespec ts{static_cast<time_t>(left / 1000000000ULL), static_cast<long>(left % 1000000000ULL)};
    if (sigtimedwait(&stop, nullptr, &ts) > 0) return true;
    if (errno != EAGAIN && errno != EINTR) {
      throw std::runtime_error(std::string("sigtimedwait: ") + std::strerror(errno));
    }
  }
}

int serve(const Options& o, const sigset_t& stop) {
  const GpioSimLines lines = GpioSimLines::find(o.chip);
  GpioSimWireSlave slave(lines, o.slave);
  std::vector<std::unique_ptr<SimLinePull>> ints;
  for (unsigned line : o.int_lines) {
    ints.push_back(std::make_unique<SimLinePull>(lines, line));
    ints.back()->set(false);  // INT idles low (active high)
  }
  slave.start();
  std::fputs("ready\n", stdout);
  std::fflush(stdout);

  // With no INT lines the loop only watches the slave's health.
  const std::uint64_t step = ints.empty() ? 100000000ULL : static_cast<std::uint64_t>(0.5e9 / o.int_hz);
  std::uint64_t next = imufuse::drivers::monotonic_ns();
  bool high = false;
  for (;;) {
    if (!ints.empty()) {
      high = !high;
      for (auto& pull : ints) pull->set(high);
    }
    next += step;
    const std::uint64_t now = imufuse::drivers::monotonic_ns();
    if (next + step < now) next = now;  // fell far behind (a stalled guest): no burst of edges
    if (wait_for_signal(stop, next)) break;
    if (const std::string e = slave.error(); !e.empty()) {
      std::fprintf(stderr, "imufuse_vm_wire_slave: %s\n", e.c_str());
      return 1;
    }
  }
  for (auto& pull : ints) pull->set(false);
  slave.stop();
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const Options options = parse_options(argc, argv);
  // Blocked before any thread starts, so every thread leaves them to sigtimedwait.
  sigset_t stop;
  sigemptyset(&stop);
  sigaddset(&stop, SIGTERM);
  sigaddset(&stop, SIGINT);
  pthread_sigmask(SIG_BLOCK, &stop, nullptr);
  try {
    return serve(options, stop);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "imufuse_vm_wire_slave: %s\n", e.what());
    return 1;
  }
}
