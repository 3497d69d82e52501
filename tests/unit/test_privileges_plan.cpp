// daemon.user and what a daemon started as root decides from it (issue 12):
// the parsing and privileges_plan(); the drop itself is in
// tests/integration/test_privileges.cpp.
#include <gtest/gtest.h>

#include <pwd.h>
#include <sys/wait.h>
#include <unistd.h>

#include "daemon_config.hpp"
#include "privileges.hpp"

using imufuse::config::ConfigError;
using imufuse::config::parse_config;
using imufuse::daemon::PrivilegePlan;
using imufuse::daemon::privileges_plan;

namespace {

std::string error_of(const std::string& text) {
  try {
    parse_config(text, "t.conf");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

std::string plan_error(const imufuse::config::DaemonConfig& c) {
  try {
    privileges_plan(c, false);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(DaemonUserConfig, DefaultsToThePackagesUser) {
  EXPECT_EQ(parse_config("", "t.conf").daemon.user, "imufuse");
  EXPECT_EQ(imufuse::config::simulated_default().daemon.user, "imufuse");
  EXPECT_EQ(parse_config("[daemon]\nuser = \"sensors\"\n", "t.conf").daemon.user, "sensors");
}

TEST(DaemonUserConfig, ErrorsNameTheKey) {
  EXPECT_EQ(error_of("[daemon]\nuser = \"\"\n"),
            "t.conf:2:8: daemon.user: must name a user (the one a daemon started as root becomes)");
  EXPECT_EQ(error_of("[daemon]\nuser = 7\n"), "t.conf:2:8: daemon.user: expected a string");
  EXPECT_EQ(error_of("[daemon]\ngroup = \"x\"\n"), "t.conf:2:1: daemon.group: unknown key");
}

TEST(PrivilegesPlan, NotRootDoesNothingWhateverTheConfigSays) {
  auto not_root_ignores_the_config = [] {
    imufuse::config::DaemonConfig c;
    c.daemon.user = "imufuse-test-no-such-user";
    return privileges_plan(c, false).kind == PrivilegePlan::Kind::NotRoot &&
           privileges_plan(c, true).kind == PrivilegePlan::Kind::NotRoot;
  };
  if (::geteuid() != 0) {
    EXPECT_TRUE(not_root_ignores_the_config());
    return;
  }
  // As root (CI), ask the question in a child that has become nobody.
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    const bool dropped = ::setresgid(65534, 65534, 65534) == 0 && ::setresuid(65534, 65534, 65534) == 0;
    ::_exit(!dropped ? 2 : not_root_ignores_the_config() ? 0 : 1);
  }
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0) << "1: a plan other than NotRoot; 2: could not become nobody";
}

TEST(PrivilegesPlan, RootDropsToTheUserRefusesWithoutOneOrStaysWhenAllowed) {
  if (::geteuid() != 0) GTEST_SKIP() << "needs root: the plan of a daemon started as root";
  imufuse::config::DaemonConfig c;
  c.daemon.user = "imufuse-test-no-such-user";
  EXPECT_EQ(plan_error(c),
            "running as root: no user 'imufuse-test-no-such-user' to drop to; create it (the package does), set "
            "daemon.user, or pass --allow-root");
  EXPECT_EQ(privileges_plan(c, true).kind, PrivilegePlan::Kind::StayRoot);
  c.daemon.user = "root";
  EXPECT_EQ(plan_error(c),
            "running as root: daemon.user = 'root' is root itself; name an unprivileged user, or pass --allow-root");
  const passwd* nobody = ::getpwnam("nobody");
  if (!nobody) GTEST_SKIP() << "no user 'nobody' on this machine";
  c.daemon.user = "nobody";
  const PrivilegePlan p = privileges_plan(c, false);
  EXPECT_EQ(p.kind, PrivilegePlan::Kind::Drop);
  EXPECT_EQ(p.user, "nobody");
  EXPECT_EQ(p.uid, nobody->pw_uid);
  EXPECT_EQ(p.gid, nobody->pw_gid);
}
