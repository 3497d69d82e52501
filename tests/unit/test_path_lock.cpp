// The claim a daemon holds on its socket and mirror paths (path_lock.hpp).
#include <gtest/gtest.h>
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
