// report_daemon's command line: what to run, for how long, against which
// binaries, and the diagnosis switches.
#pragma once

#include <optional>
#include <string>

// The build's paths (tests/bench/CMakeLists.txt), or found in PATH.
#ifndef IMUFUSED_BIN
#define IMUFUSED_BIN "imufused"
#endif
#ifndef WAKEUP_FLOOR_BIN
#define WAKEUP_FLOOR_BIN "report_wakeup_floor"
#endif

namespace imufuse::report {

struct Options {
  double seconds = 10;          // CPU/RSS, jitter and system call window
  double latency_seconds = 4;   // each latency run's window
  double warmup = 1;            // after the clients connect, before measuring
  int pairs = 7;                // daemon/floor pairs: CPU at 200 Hz, latency at 1 kHz with 16 clients
  int reps = 3;                 // latency runs with 1 and 64 clients
  std::string imufused = IMUFUSED_BIN;
  std::string floor = WAKEUP_FLOOR_BIN;
  std::string strace = "strace";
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
  std::string only;  // "", "syscalls", "load" or "latency"
};

// Fills `o` from the command line. nullopt: run; otherwise the exit status
// (0 after --help, 64 for a usage error, said on stderr).
std::optional<int> parse_options(int argc, char** argv, Options& o);

}  // namespace imufuse::report
