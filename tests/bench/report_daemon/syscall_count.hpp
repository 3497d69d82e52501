// The system calls of a running process, counted by `strace -c -f -p PID`
// over a window: the SPEC §8 figure the host cannot swing (a count of work,
// where a CPU time on this VM moves with the neighbours).
#pragma once

#include <sys/types.h>

#include <functional>
#include <string>
#include <vector>

namespace imufuse::report {

struct SyscallCount {
  struct Row {
    std::string name;
    long long calls = 0, errors = 0;
  };
  std::string error;      // empty when counted
  double seconds = 0;     // the window: strace started to strace stopped
  long long calls = 0, errors = 0;
  std::vector<Row> rows;  // one per system call, most calls first

  long long calls_of(const std::string& name) const;
  double per_second(long long n) const { return seconds > 0 ? static_cast<double>(n) / seconds : 0; }
};

// Runs `strace` -c -f -p `pid` (every thread) for `seconds`, sleeping with
// `nap` (which may throw to stop early; strace is stopped then), and parses
// its summary. Its files go in `scratch_dir`. Does not throw on a failure of
// strace itself (not installed, ptrace not allowed): says so in `error`.
SyscallCount count_syscalls(const std::string& strace, pid_t pid, double seconds,
                            const std::function<void(double)>& nap, const std::string& scratch_dir);

}  // namespace imufuse::report
