#include "options.hpp"

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <stdexcept>

#include "report_util.hpp"

namespace imufuse::report {
namespace {

void usage(std::FILE* to) {
  std::fprintf(to,
               "usage: report_daemon [--seconds S] [--latency-seconds L] [--pairs P] [--reps R] [--warmup W]\n"
               "                     [--imufused PATH] [--floor PATH] [--strace PATH] [--dir DIR]\n\n"
               "Measures the daemon rows of SPEC §8 on the real imufused (sim backend):\n"
               "  system calls a second (strace -c -f -p) at 200 Hz with 4 JSON clients and the mirror at\n"
               "  its default rate, over S s, against the design's floor of 200 x (4 + 4) = 1600/s;\n"
               "  CPU (schedstat) at 200 Hz with 4 JSON clients beside report_wakeup_floor's, P alternating\n"
               "  pairs of S s (reported, not judged); RSS (VmRSS, VmHWM);\n"
               "  sample -> client latency at 1 kHz with 16 JSON clients beside the floor's, P alternating\n"
               "  pairs of L s, and with 1 and 64 clients, R runs of L s;\n"
               "  acquisition jitter (status) and CPU at 1 kHz with realtime.priority = 50 (SCHED_FIFO) and 0.\n"
               "Each run starts after W s of warm-up (default 1). Default total: about 5 minutes.\n"
               "Exit status: 0 every SPEC target met, 1 a target missed, 2 a run failed, 64 usage.\n\n"
               "  --seconds S          system call, CPU/RSS and jitter window per run (default 10; SPEC\n"
               "                       method: at least 10)\n"
               "  --latency-seconds L  latency window per run (default 4)\n"
               "  --pairs P            daemon/floor pairs, CPU and 16-client latency (default 7; SPEC\n"
               "                       method: at least 7)\n"
               "  --reps R             latency runs with 1 and 64 clients (default 3)\n"
               "  --warmup W           seconds between connecting and measuring (default 1)\n"
               "  --imufused PATH      the daemon binary (default %s)\n"
               "  --floor PATH         report_wakeup_floor (default %s)\n"
               "  --strace PATH        strace (default: strace in PATH)\n"
               "  --dir DIR            where the socket, mirror and configs go (default /dev/shm,\n"
               "                       tmpfs like /run on a real host; a disk filesystem makes the\n"
               "                       mirror's write-and-rename far dearer)\n"
               "the daemon's [realtime] settings (unset: the daemon's defaults, as SPEC §8 is measured):\n"
               "  --io-priority P      realtime.io_priority = P, SCHED_FIFO for the I/O thread (in the\n"
               "                       runs whose acquisition priority is above P; 0 = normal)\n"
               "  --cpu N, --io-cpu N  realtime.cpu / realtime.io_cpu: pin the acquisition / I/O thread\n"
               "diagnosis only (off by default):\n"
               "  --client-priority P  run the client threads at SCHED_FIFO P\n"
               "  --no-mirror          run the daemon with [mirror] enabled = false (its share)\n"
               "  --only WHAT          run only the system call run (syscalls), the CPU/RSS/jitter runs\n"
               "                       (load), the latency runs (latency) or the DDS publisher's runs (dds:\n"
               "                       its system calls, CPU and latency at 1 kHz beside the socket's)\n"
               "  --help               this text\n",
               IMUFUSED_BIN, WAKEUP_FLOOR_BIN);
}

}  // namespace

std::optional<int> parse_options(int argc, char** argv, Options& o) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](double lo) {
      if (i + 1 >= argc) throw std::invalid_argument(a + " needs a value");
      char* end = nullptr;
      const double v = std::strtod(argv[++i], &end);
      if (*end || !(v >= lo)) throw std::invalid_argument(a + " needs a number >= " + fmt("%g", lo));
      return v;
    };
    auto path = [&] {
      if (i + 1 >= argc) throw std::invalid_argument(a + " needs a path");
      return std::string(argv[++i]);
    };
    try {
      if (a == "--help" || a == "-h") {
        usage(stdout);
        return 0;
      } else if (a == "--seconds") {
        o.seconds = value(1);
      } else if (a == "--latency-seconds") {
        o.latency_seconds = value(0.5);
      } else if (a == "--pairs") {
        o.pairs = static_cast<int>(value(1));
      } else if (a == "--reps") {
        o.reps = static_cast<int>(value(1));
      } else if (a == "--warmup") {
        o.warmup = value(0.2);
      } else if (a == "--imufused") {
        o.imufused = path();
      } else if (a == "--floor") {
        o.floor = path();
      } else if (a == "--strace") {
        o.strace = path();
      } else if (a == "--only") {
        o.only = path();
        if (o.only != "syscalls" && o.only != "load" && o.only != "latency" && o.only != "dds")
          throw std::invalid_argument("--only needs 'syscalls', 'load', 'latency' or 'dds'");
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
      } else if (a == "--dir") {
        o.dir = path();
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
  for (const std::string* bin : {&o.imufused, &o.floor}) {
    if (::access(bin->c_str(), X_OK) != 0) {
      std::fprintf(stderr, "report_daemon: %s: not an executable (build the imufused and report_wakeup_floor "
                   "targets, or --imufused / --floor PATH)\n", bin->c_str());
      return 64;
    }
  }
  if (::access(o.dir.c_str(), W_OK) != 0) {
    std::fprintf(stderr, "report_daemon: --dir %s: not a writable directory\n", o.dir.c_str());
    return 64;
  }
  return std::nullopt;
}

}  // namespace imufuse::report
