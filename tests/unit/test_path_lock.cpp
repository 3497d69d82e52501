// The claim a daemon holds on its socket and mirror paths (path_lock.hpp).
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>

#include "path_lock.hpp"
#include "temp_dir.hpp"

using imufuse::daemon::PathLock;
using imufuse::test::TempDir;
namespace fs = std::filesystem;

TEST(PathLock, ASecondClaimFailsNamingTheHolder) {
  TempDir d;
  const std::string path = d.path("run/iio");
  PathLock first, second;
  PathLock::Failure why;
  ASSERT_TRUE(first.acquire(path, &why)) << why.describe("mirror.path", path);
  EXPECT_EQ(first.lock_path(), path + ".lock");
  EXPECT_TRUE(fs::exists(path + ".lock"));
  EXPECT_FALSE(fs::exists(path)) << "the claim does not touch the path itself";
  // flock locks belong to the open file: a second open in this process conflicts as another process would.
  EXPECT_FALSE(second.acquire(path + "/", &why));
  EXPECT_EQ(why.holder, ::getpid());
  EXPECT_EQ(why.error, 0);
  EXPECT_EQ(why.describe("mirror.path", path), "mirror.path: " + path + " is in use by another imufused (pid " +
                                                   std::to_string(::getpid()) + ", lock file " + path + ".lock)");
  first.release();
  EXPECT_FALSE(fs::exists(path + ".lock"));
  EXPECT_TRUE(second.acquire(path, &why));
}

TEST(PathLock, ALockFileLeftByADeadHolderIsTakenOver) {
  TempDir d;
  const std::string path = d.path("imufused.sock");
  const pid_t child = ::fork();
  if (child == 0) {
    PathLock l;
    PathLock::Failure why;
    if (!l.acquire(path, &why)) _exit(1);
    _exit(0);  // dies holding it: no release, the kernel drops the lock
  }
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  ASSERT_TRUE(fs::exists(path + ".lock"));
  PathLock l;
  PathLock::Failure why;
  EXPECT_TRUE(l.acquire(path, &why)) << why.describe("socket.path", path);
}

TEST(PathLock, AnUnusableLockFileIsAnError) {
  TempDir d;
  fs::create_directories(d.path("x.lock/"));  // a directory where the lock file goes
  PathLock l;
  PathLock::Failure why;
  EXPECT_FALSE(l.acquire(d.path("x"), &why));
  EXPECT_NE(why.error, 0);
  EXPECT_NE(why.describe("socket.path", d.path("x")).find("cannot lock"), std::string::npos);
}

// A daemon run as root (--allow-root) and killed leaves a root-owned lock
// file in the runtime directory; the service's user must still start. As
// root, ask in a child that has become nobody; otherwise there is no second
// user to own the file, and nothing to show.
TEST(PathLock, AStaleLockFileOfAnotherUserIsTakenOver) {
  if (::geteuid() != 0) GTEST_SKIP() << "needs root, to own the stale file as another user than the claimant";
  TempDir d;
  ASSERT_EQ(::chmod(d.dir().c_str(), 0755), 0);  // nobody must reach the runtime directory in it
  const std::string dir = d.path("run");
  fs::create_directories(dir);
  ASSERT_EQ(::chown(dir.c_str(), 65534, 65534), 0);
  const std::string path = dir + "/iio";
  {
    PathLock root_held;
    PathLock::Failure why;
    ASSERT_TRUE(root_held.acquire(path, &why));
    // The file stays (as after a kill): copy it aside and back once released.
    fs::copy_file(path + ".lock", d.path("stale"));
  }
  fs::rename(d.path("stale"), path + ".lock");
  ASSERT_EQ(::chmod((path + ".lock").c_str(), 0644), 0);  // root's, and not writable for nobody
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    if (::setresgid(65534, 65534, 65534) != 0 || ::setresuid(65534, 65534, 65534) != 0) ::_exit(2);
    PathLock l;
    PathLock::Failure why;
    ::_exit(l.acquire(path, &why) ? 0 : 1);
  }
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0) << "1: not taken over; 2: could not become nobody";
}
