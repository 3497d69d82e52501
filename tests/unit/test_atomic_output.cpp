// AtomicOutput: an output file appears whole or not at all.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

#include "atomic_output.hpp"
#include "temp_dir.hpp"

namespace fs = std::filesystem;
using imufuse::test::read_file;
using imufuse::test::TempDir;
using imufuse::tools::AtomicOutput;
using imufuse::tools::commit_all;

namespace {

std::vector<std::string> names_in(const TempDir& d) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(d.dir())) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

}  // namespace

TEST(AtomicOutput, TheTargetAppearsOnlyOnCommit) {
  TempDir d;
  const std::string target = d.path("out.csv");
  {
    AtomicOutput out;
    ASSERT_TRUE(out.open(target)) << out.error();
    ASSERT_TRUE(out.write("a,b\n"));
    ASSERT_TRUE(out.write("1,2\n"));
    EXPECT_FALSE(fs::exists(target));
    const auto names = names_in(d);
    ASSERT_EQ(names.size(), 1u);
    EXPECT_EQ(names[0].rfind("out.csv.tmp-", 0), 0u) << names[0];  // next to the target
    ASSERT_TRUE(out.commit()) << out.error();
  }
  EXPECT_EQ(read_file(target), "a,b\n1,2\n");
  EXPECT_EQ(names_in(d), std::vector<std::string>{"out.csv"});
}

TEST(AtomicOutput, AnOutputNotCommittedLeavesNothingAndKeepsTheOldFile) {
  TempDir d;
  const std::string target = d.path("out.csv");
  {
    AtomicOutput out;
    ASSERT_TRUE(out.open(target));
    ASSERT_TRUE(out.write("partial"));
  }
  EXPECT_TRUE(names_in(d).empty());
  imufuse::test::write_file(target, "old\n");
  {
    AtomicOutput out;
    ASSERT_TRUE(out.open(target));
    ASSERT_TRUE(out.write("new, cut short"));
  }
  EXPECT_EQ(read_file(target), "old\n");
  EXPECT_EQ(names_in(d), std::vector<std::string>{"out.csv"});
}

TEST(AtomicOutput, ModeIsWhatOpenWouldGiveOrThatOfTheReplacedFile) {
  TempDir d;
  const mode_t mask = ::umask(027);
  {
    AtomicOutput out;
    ASSERT_TRUE(out.open(d.path("new.csv")));
    ASSERT_TRUE(out.commit());
  }
  imufuse::test::write_file(d.path("old.csv"), "x");
  ::chmod(d.path("old.csv").c_str(), 0604);
  {
    AtomicOutput out;
    ASSERT_TRUE(out.open(d.path("old.csv")));
    ASSERT_TRUE(out.commit());
  }
  ::umask(mask);
  EXPECT_EQ(fs::status(d.path("new.csv")).permissions(), fs::perms(0640));
  EXPECT_EQ(fs::status(d.path("old.csv")).permissions(), fs::perms(0604));
}

TEST(AtomicOutput, ASymbolicLinkIsWrittenThrough) {
  TempDir d;
  imufuse::test::write_file(d.path("real.csv"), "old");
  fs::create_symlink(d.path("real.csv"), d.path("link.csv"));
  AtomicOutput out;
  ASSERT_TRUE(out.open(d.path("link.csv")));
  ASSERT_TRUE(out.write("new"));
  ASSERT_TRUE(out.commit()) << out.error();
  EXPECT_TRUE(fs::is_symlink(d.path("link.csv")));
  EXPECT_EQ(read_file(d.path("real.csv")), "new");
}

// /dev/null, a FIFO, a terminal: written in place, never replaced.
TEST(AtomicOutput, ANonRegularTargetIsWrittenInPlace) {
  AtomicOutput out;
  ASSERT_TRUE(out.open("/dev/null")) << out.error();
  ASSERT_TRUE(out.write("gone"));
  ASSERT_TRUE(out.commit()) << out.error();
  EXPECT_TRUE(fs::is_character_file("/dev/null"));
  AtomicOutput full;
  ASSERT_TRUE(full.open("/dev/full"));
  EXPECT_FALSE(full.write("x"));
  EXPECT_NE(full.error().find("/dev/full"), std::string::npos) << full.error();
}

TEST(AtomicOutput, ErrorsNameTheTarget) {
  TempDir d;
  AtomicOutput out;
  EXPECT_FALSE(out.open(d.path("no/such/dir/a.csv")));
  EXPECT_EQ(out.error(), "cannot create " + d.path("no/such/dir/a.csv") + ": No such file or directory");
  EXPECT_FALSE(out.open(d.dir().string()));
  EXPECT_NE(out.error().find("Is a directory"), std::string::npos) << out.error();
  EXPECT_TRUE(names_in(d).empty());
}

TEST(AtomicOutput, CommitAllIsAllOrNone) {
  TempDir d;
  {
    AtomicOutput a, b, unused;
    ASSERT_TRUE(a.open(d.path("a.csv")));
    ASSERT_TRUE(b.open(d.path("b.csv")));
    ASSERT_TRUE(a.write("a"));
    ASSERT_TRUE(b.write("b"));
    std::string err;
    ASSERT_TRUE(commit_all({&a, &b, &unused}, &err)) << err;
  }
  EXPECT_EQ(names_in(d), (std::vector<std::string>{"a.csv", "b.csv"}));
  fs::remove(d.path("a.csv"));
  fs::remove(d.path("b.csv"));
  {
    // The second one's directory goes away before the commit: its rename
    // fails, and the first one is taken back.
    fs::create_directory(d.path("sub"));
    AtomicOutput a, b;
    ASSERT_TRUE(a.open(d.path("a.csv")));
    ASSERT_TRUE(b.open(d.path("sub/b.csv")));
    ASSERT_TRUE(a.write("a"));
    ASSERT_TRUE(b.write("b"));
    ASSERT_TRUE(b.prepare());
    for (const auto& e : fs::directory_iterator(d.path("sub"))) fs::remove(e.path());
    fs::remove(d.path("sub"));
    std::string err;
    EXPECT_FALSE(commit_all({&a, &b}, &err));
    EXPECT_NE(err.find("sub/b.csv"), std::string::npos) << err;
  }
  EXPECT_TRUE(names_in(d).empty());
}

// SIGINT, SIGTERM and SIGHUP remove the temporary file, and the process
// still dies of the signal.
TEST(AtomicOutputDeathTest, AStopSignalRemovesTheTemporaryFile) {
  // "fast": the child is forked here and so writes into this test's directory.
  GTEST_FLAG_SET(death_test_style, "fast");
  for (int sig : {SIGINT, SIGTERM, SIGHUP}) {
    TempDir d;
    EXPECT_EXIT(
        {
          // The child of a death test may inherit an ignored signal.
          ::signal(sig, SIG_DFL);
          AtomicOutput out;
          if (!out.open(d.path("out.csv")) || !out.write("half a li")) _exit(1);
          ::raise(sig);
          _exit(2);
        },
        ::testing::KilledBySignal(sig), "");
    EXPECT_TRUE(names_in(d).empty()) << sig;
  }
}
