// A program report_daemon runs beside the daemon (strace, report_wakeup_floor):
// started with its output in a file, stopped with a signal, waited for, and
// killed when this goes away before it has ended (an error, an interrupt).
#pragma once

#include <sys/types.h>

#include <functional>
#include <string>
#include <vector>

namespace imufuse::report {

class ChildProcess {
 public:
  // Runs argv[0] (looked up in PATH when it has no '/') with stdout and
  // stderr to `out_path`. Throws std::runtime_error when it cannot fork or
  // open the file; a program that cannot be run exits 127.
  ChildProcess(const std::vector<std::string>& argv, const std::string& out_path);
  ~ChildProcess();
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  pid_t pid() const { return pid_; }
  void signal(int sig) const;
  // Waits for the exit, calling `nap` (seconds) between looks, so that the
  // caller can give up by throwing. The exit status, or 128 + the signal.
  int wait(const std::function<void(double)>& nap);

 private:
  pid_t pid_ = -1;
  bool reaped_ = false;
};

}  // namespace imufuse::report
