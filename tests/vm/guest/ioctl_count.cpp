#include "ioctl_count.hpp"

#include <sys/stat.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <cerrno>

#include <fstream>
#include <sstream>

namespace imufuse::vmtest {
namespace {

// An instance of its own: the wire slaves read the top-level buffer's
// trace_pipe for gpiolib's events, and would consume these too.
const std::string kTrace = "/sys/kernel/tracing/instances/imufuse-ioctls/";
const std::string kEvent = kTrace + "events/raw_syscalls/sys_enter/";

}  // namespace

bool IoctlCount::write(const std::string& file, const std::string& value) {
  std::ofstream f(file);
  f << value << '\n';
  f.close();
  if (!f) error_ = "cannot write " + value + " to " + file;
  return static_cast<bool>(f);
}

bool IoctlCount::start() {
  if (::mkdir(kTrace.c_str(), 0755) != 0 && errno != EEXIST) {
    error_ = "cannot create the tracefs instance " + kTrace;
    return false;
  }
  const long tid = ::syscall(SYS_gettid);
  return write(kEvent + "enable", "0") && write(kTrace + "trace", "") &&
         write(kTrace + "set_event_pid", std::to_string(tid)) &&
         write(kEvent + "filter", "id == " + std::to_string(SYS_ioctl)) && write(kEvent + "enable", "1");
}

long IoctlCount::stop() {
  if (!write(kEvent + "enable", "0")) return -1;
  std::ifstream f(kTrace + "trace");
  if (!f) {
    error_ = "cannot read " + kTrace + "trace";
    return -1;
  }
  long n = 0;
  for (std::string line; std::getline(f, line);)
    if (!line.empty() && line[0] != '#' && line.find("sys_enter") != std::string::npos) ++n;
  write(kEvent + "filter", "0");
  write(kTrace + "set_event_pid", "");
  return n;
}

}  // namespace imufuse::vmtest
