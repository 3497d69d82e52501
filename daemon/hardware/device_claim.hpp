// A claim on a device node the daemon drives (/dev/i2c-N): an exclusive
// flock(2) on the node itself. The kernel keeps two processes from holding a
// GPIO line; nothing keeps two from interleaving transfers on one I2C
// adapter, which would corrupt both their samples. Advisory, so it stops a
// second imufused (and any tool that also asks), not i2c-tools.
#pragma once

#include <string>

namespace imufuse::hardware {

class DeviceClaim {
 public:
  DeviceClaim() = default;
  ~DeviceClaim();
  DeviceClaim(DeviceClaim&& o) noexcept;
  DeviceClaim& operator=(DeviceClaim&& o) noexcept;
  DeviceClaim(const DeviceClaim&) = delete;
  DeviceClaim& operator=(const DeviceClaim&) = delete;

  // 0 when claimed, or when the node cannot be opened (the caller's own open
  // says why); EWOULDBLOCK when another process holds it. Never waits.
  int acquire(const std::string& path);

 private:
  int fd_ = -1;
};

}  // namespace imufuse::hardware
