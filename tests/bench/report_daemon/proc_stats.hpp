// What /proc says about a process and this host: the CPU a process and each
// of its threads used between two snapshots, its memory, and the load and
// filesystem the figures were taken on.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <cmath>
#include <map>
#include <string>

namespace imufuse::report {

struct ThreadSnap {
  std::string comm;
  long long ticks = 0;
  long long run_ns = 0;  // schedstat: time on a CPU, ns
  long long slices = 0;  // schedstat: times it was put on a CPU (wake-ups and preemptions back)
  int rt_priority = 0;
  int policy = 0;        // 0 SCHED_OTHER, 1 SCHED_FIFO, 2 SCHED_RR
};

struct CpuSnap {
  std::chrono::steady_clock::time_point wall;
  long long ticks = 0;  // the whole process, utime + stime
  std::map<int, ThreadSnap> threads;
};

// Two snapshots of a process make a CpuUse (cpu_between).
CpuSnap cpu_snap(pid_t pid);

struct CpuUse {
  double pct = std::nan("");        // utime+stime, % of one core
  double sched_pct = std::nan("");  // the same from schedstat (ns resolution)
  // "imufused-rt 0.8 % 200/s, imufused 1.1 % 210/s": CPU and times on a CPU
  // per second. The second is a count of work, not a time, so it does not
  // swing with the host's load the way the CPU time of a guest does.
  std::string per_thread;
};

CpuUse cpu_between(const CpuSnap& a, const CpuSnap& b);

struct Mem {
  double rss = std::nan(""), hwm = std::nan(""), locked = std::nan("");  // bytes
};

// From /proc/PID/status: VmRSS, VmHWM (peak RSS) and VmLck.
Mem mem_of(pid_t pid);

// "tmpfs", "ext2/3/4", ... or "fs magic 0x...": the mirror's write-and-rename
// costs far more on a disk filesystem, so the report says which one it used.
std::string fs_type(const std::string& path);

// The three load averages of /proc/loadavg, "0.52 0.31 0.20".
std::string loadavg();

}  // namespace imufuse::report
