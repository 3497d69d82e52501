#include "device_claim.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <utility>

namespace imufuse::hardware {

DeviceClaim::~DeviceClaim() {
  if (fd_ >= 0) ::close(fd_);
}

DeviceClaim::DeviceClaim(DeviceClaim&& o) noexcept : fd_(std::exchange(o.fd_, -1)) {}

DeviceClaim& DeviceClaim::operator=(DeviceClaim&& o) noexcept {
  if (this != &o) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = std::exchange(o.fd_, -1);
  }
  return *this;
}

int DeviceClaim::acquire(const std::string& path) {
  // A descriptor of its own: flock conflicts are per node, whichever
  // descriptor the transfers go through.
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NOCTTY | O_NONBLOCK);
  if (fd < 0) return 0;
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    const int err = errno;
    ::close(fd);
    return err == EWOULDBLOCK ? EWOULDBLOCK : 0;
  }
  if (fd_ >= 0) ::close(fd_);
  fd_ = fd;
  return 0;
}

}  // namespace imufuse::hardware
