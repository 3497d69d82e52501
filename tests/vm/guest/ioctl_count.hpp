// The ioctl calls one thread makes, as the kernel sees them: tracefs's
// raw_syscalls:sys_enter event in a tracefs instance of its own, filtered to
// ioctl (syscall 16 on x86-64) and to that thread (set_event_pid takes
// thread ids). For the guest tests that
// hold each line operation of the libgpiod ports to one ioctl, on either
// libgpiod API (issue 15).
#pragma once

#include <string>

namespace imufuse::vmtest {

class IoctlCount {
 public:
  // Starts counting the calling thread's ioctls; false (and why in error())
  // when tracefs or the event is missing.
  bool start();
  // Stops, and returns the ioctls since start() (-1 on a tracefs error).
  long stop();
  const std::string& error() const { return error_; }

 private:
  bool write(const std::string& file, const std::string& value);
  std::string error_;
};

}  // namespace imufuse::vmtest
