#include "syscall_count.hpp"

#include <signal.h>

#include <algorithm>
#include <chrono>
#include <fstream>
#include <sstream>

#include "child_process.hpp"
#include "report_util.hpp"

namespace imufuse::report {
namespace {

// The table of `strace -c`:
//   % time     seconds  usecs/call     calls    errors syscall
//   ------ ----------- ----------- --------- --------- ----------------
//    53.58    0.643061         322      1991           clock_nanosleep
//   ...
//   100.00    1.200164          44     27162      1826 total
// (the errors column is empty when there were none).
void parse_summary(const std::string& text, SyscallCount& out) {
  std::istringstream in(text);
  bool table = false;
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("------", 0) == 0) {
      table = true;
      continue;
    }
    if (!table) continue;
    std::istringstream f(line);
    std::vector<std::string> w;
    for (std::string s; f >> s;) w.push_back(s);
    if (w.size() != 5 && w.size() != 6) continue;
    SyscallCount::Row r;
    r.name = w.back();
    r.calls = std::atoll(w[3].c_str());
    r.errors = w.size() == 6 ? std::atoll(w[4].c_str()) : 0;
    if (r.name == "total") {
      out.calls = r.calls;
      out.errors = r.errors;
    } else {
      out.rows.push_back(r);
    }
  }
  std::stable_sort(out.rows.begin(), out.rows.end(), [](const auto& a, const auto& b) { return a.calls > b.calls; });
}

}  // namespace

long long SyscallCount::calls_of(const std::string& name) const {
  for (const Row& r : rows)
    if (r.name == name) return r.calls;
  return 0;
}

SyscallCount count_syscalls(const std::string& strace, pid_t pid, double seconds,
                            const std::function<void(double)>& nap, const std::string& scratch_dir) {
  SyscallCount out;
  const std::string summary = scratch_dir + "/strace-summary.txt", log = scratch_dir + "/strace-log.txt";
  const auto t0 = std::chrono::steady_clock::now();
  ChildProcess child({strace, "-c", "-f", "-p", std::to_string(pid), "-o", summary}, log);
  nap(seconds);  // throws on an interrupt: ~ChildProcess kills strace, and the daemon detaches
  // strace prints its summary when it detaches, on SIGINT.
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  child.signal(SIGINT);
  const int status = child.wait(nap);
  parse_summary(slurp(summary), out);
  // (Interrupted, strace exits 130 however it went: its summary says.)
  if (out.calls == 0) {
    std::string why = slurp(log);
    while (!why.empty() && (why.back() == '\n' || why.back() == ' ')) why.pop_back();
    out.error = fmt("%s exited %d and counted nothing%s%s", strace.c_str(), status, why.empty() ? "" : ": ",
                    why.substr(0, 300).c_str());
  }
  return out;
}

}  // namespace imufuse::report
