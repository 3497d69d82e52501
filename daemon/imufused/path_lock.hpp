// A claim on a path the daemon owns (the socket it binds, the mirror
// directory): an exclusive flock(2) on "PATH.lock" beside it, which also holds
// the owner's pid so that a second daemon can say whose it is. The kernel
// drops the lock when its holder dies, however it dies: a crash leaves a lock
// file that blocks nothing and is reused. The file is beside the path, not
// in it, so that removing the path (rm -rf of the mirror) does not remove the
// claim; both live in the service's RuntimeDirectory.
//
// Paired lifetime: acquire() before anything at the path is touched,
// release() after the last of it is removed (unlink, then unlock: see there).
#pragma once

#include <sys/types.h>

#include <string>

namespace imufuse::daemon {

class PathLock {
 public:
  struct Failure {
    std::string lock_path;
    pid_t holder = 0;  // the pid the lock file names; 0 when unknown
    int error = 0;     // errno when the lock file could not be used; 0 when another process holds it
    // "KEY: PATH is in use by another imufused (pid N, lock file L)", or why not.
    std::string describe(const char* key, const std::string& path) const;
  };

  PathLock() = default;
  ~PathLock() { release(); }
  PathLock(PathLock&& o) noexcept;
  PathLock& operator=(PathLock&& o) noexcept;
  PathLock(const PathLock&) = delete;
  PathLock& operator=(const PathLock&) = delete;

  // Takes the lock for `path` (creating the directory it is in), or fills
  // `why` and returns false. Never waits.
  bool acquire(const std::string& path, Failure* why);
  // Removes the lock file and drops the lock. Idempotent.
  void release();
  bool held() const { return fd_ >= 0; }
  const std::string& lock_path() const { return lock_path_; }

  // "PATH.lock", with PATH's trailing slashes dropped.
  static std::string lock_path_for(const std::string& path);

 private:
  int fd_ = -1;
  std::string lock_path_;
};

}  // namespace imufuse::daemon
