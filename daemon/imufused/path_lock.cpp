#include "path_lock.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <utility>

namespace imufuse::daemon {

namespace {

pid_t read_pid(int fd) {
  char buf[24] = {};
  const ssize_t n = ::pread(fd, buf, sizeof buf - 1, 0);
  if (n <= 0) return 0;
  char* end = nullptr;
  const long pid = std::strtol(buf, &end, 10);
  return end != buf && pid > 0 ? static_cast<pid_t>(pid) : 0;
}

}  // namespace

std::string PathLock::Failure::describe(const char* key, const std::string& path) const {
  if (error != 0) return std::string(key) + ": cannot lock " + path + " (" + lock_path + "): " + std::strerror(error);
  std::string s = std::string(key) + ": " + path + " is in use by another imufused (";
  s += holder > 0 ? "pid " + std::to_string(holder) : std::string("pid unknown");
  return s + ", lock file " + lock_path + ")";
}

PathLock::PathLock(PathLock&& o) noexcept
    : fd_(std::exchange(o.fd_, -1)), lock_path_(std::move(o.lock_path_)) {}

PathLock& PathLock::operator=(PathLock&& o) noexcept {
  if (this != &o) {
    release();
    fd_ = std::exchange(o.fd_, -1);
    lock_path_ = std::move(o.lock_path_);
  }
  return *this;
}

std::string PathLock::lock_path_for(const std::string& path) {
  std::string p = path;
  while (p.size() > 1 && p.back() == '/') p.pop_back();
  return p + ".lock";
}

bool PathLock::acquire(const std::string& path, Failure* why) {
  release();
  const std::string lock = lock_path_for(path);
  why->lock_path = lock;
  std::error_code ec;
  std::filesystem::create_directories(std::filesystem::path(lock).parent_path(), ec);
  // A few rounds: the holder may be releasing it as we look (see release()).
  for (int round = 0; round < 8; ++round) {
    int fd = ::open(lock.c_str(), O_RDWR | O_CREAT | O_CLOEXEC | O_NOFOLLOW, 0644);
    if (fd < 0 && errno == EACCES) {
      // Left by a daemon of another user (one run as root with --allow-root,
      // killed): if nobody holds it, it is stale; unlink it while holding its
      // lock (as release() does) and make our own in the next round.
      const int stale = ::open(lock.c_str(), O_RDONLY | O_CLOEXEC | O_NOFOLLOW);
      if (stale >= 0 && ::flock(stale, LOCK_EX | LOCK_NB) == 0 && ::unlink(lock.c_str()) == 0) {
        ::close(stale);
        continue;
      }
      if (stale >= 0) {
        why->holder = read_pid(stale);
        ::close(stale);
        why->error = why->holder ? 0 : EACCES;
        return false;
      }
      errno = EACCES;
    }
    if (fd < 0) {
      why->error = errno;
      return false;
    }
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      const int err = errno;
      why->holder = err == EWOULDBLOCK ? read_pid(fd) : 0;
      why->error = err == EWOULDBLOCK ? 0 : err;
      ::close(fd);
      return false;
    }
    // Locked, but is it still the file at that path? A holder that released
    // it in between unlinked it first; then take the new one.
    struct stat held{}, named{};
    if (::fstat(fd, &held) != 0 || ::stat(lock.c_str(), &named) != 0 || held.st_dev != named.st_dev ||
        held.st_ino != named.st_ino) {
      ::close(fd);
      continue;
    }
    const std::string pid = std::to_string(::getpid()) + "\n";
    // Without the pid the lock holds all the same; a second daemon then says "pid unknown".
    [[maybe_unused]] const bool named_us =
        ::ftruncate(fd, 0) == 0 && ::pwrite(fd, pid.data(), pid.size(), 0) == static_cast<ssize_t>(pid.size());
    fd_ = fd;
    lock_path_ = lock;
    return true;
  }
  why->error = EAGAIN;
  return false;
}

void PathLock::release() {
  if (fd_ < 0) return;
  // Unlink while still holding it: whoever opens the path from now on makes
  // a new file and locks that; whoever opened the old one and gets its lock
  // once we close sees it is no longer the file at the path (acquire()).
  ::unlink(lock_path_.c_str());
  ::close(fd_);
  fd_ = -1;
}

}  // namespace imufuse::daemon
