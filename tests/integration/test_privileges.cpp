// imufused started by hand as root (issue 12): it becomes daemon.user once
// its devices are open, or refuses without one, or stays root with
// --allow-root. These tests need root (CI has it) and skip without.
#include <gtest/gtest.h>
#include <grp.h>
#include <pwd.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <thread>

#include "daemon_process.hpp"
#include "temp_dir.hpp"

using imufuse::test::DaemonProcess;
using imufuse::test::TempDir;
using imufuse::test::TestClient;
using json = nlohmann::json;
using namespace std::chrono_literals;
namespace fs = std::filesystem;

namespace {

#define SKIP_UNLESS_ROOT()                                                                  \
  do {                                                                                      \
    if (::geteuid() != 0) GTEST_SKIP() << "needs root: these tests are of a daemon started as root"; \
  } while (0)

struct Account {
  std::string name;
  uid_t uid;
  gid_t gid;
};

std::optional<Account> account(const char* name) {
  const passwd* pw = ::getpwnam(name);
  if (!pw) return std::nullopt;
  return Account{name, pw->pw_uid, pw->pw_gid};
}

// The four ids of a "Uid:" or "Gid:" line of /proc/PID/status (real,
// effective, saved, filesystem).
std::vector<long> ids(pid_t pid, const std::string& field) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(field + ":", 0) != 0) continue;
    std::istringstream s(line.substr(field.size() + 1));
    std::vector<long> v;
    long id = 0;
    while (s >> id) v.push_back(id);
    return v;
  }
  return {};
}

std::string config(const TempDir& d, const std::string& extra) {
  const std::string path = d.path("imufused.conf");
  imufuse::test::write_file(path, "[acquisition]\nbackend = \"sim\"\n" + extra);
  ::chmod(path.c_str(), 0644);
  return path;
}

// The VERSION line comes from the event loop, which runs only once start-up
// (and with it the drop) is over.
void expect_version(const DaemonProcess& p) {
  TestClient c(p.socket_path());
  auto v = c.line();
  ASSERT_TRUE(v) << p.log();
  EXPECT_EQ(json::parse(*v)["class"], "VERSION");
}

// A group the user is not in, for socket.group: only root could give the
// socket to it, so the group shows that it was applied before the drop.
std::optional<std::pair<std::string, gid_t>> group_not_of(const Account& a) {
  for (const char* name : {"daemon", "adm", "sys", "root"}) {
    const group* g = ::getgrnam(name);
    if (!g || g->gr_gid == a.gid) continue;
    bool member = false;
    for (char** m = g->gr_mem; *m; ++m) member |= a.name == *m;
    if (!member) return std::pair{std::string(name), g->gr_gid};
  }
  return std::nullopt;
}

}  // namespace

TEST(Privileges, RootWithoutTheUserToBecomeExits78NamingTheFix) {
  SKIP_UNLESS_ROOT();
  TempDir d;
  const std::string conf = config(d, "[daemon]\nuser = \"imufuse-test-no-such-user\"\n");
  DaemonProcess p(IMUFUSED_BIN, {"--config", conf}, d.dir().string(), {}, true, false, false);
  EXPECT_EQ(p.wait(10s), 78) << p.log();
  EXPECT_NE(p.log().find("<3>imufused: running as root: no user 'imufuse-test-no-such-user' to drop to; create it "
                         "(the package does), set daemon.user, or pass --allow-root"),
            std::string::npos)
      << p.log();
  // Refused before anything was touched.
  EXPECT_FALSE(fs::exists(p.socket_path()));
  EXPECT_FALSE(fs::exists(p.mirror_path()));
  EXPECT_FALSE(fs::exists(p.socket_path() + ".lock"));
}

TEST(Privileges, RootBecomesTheConfiguredUserAndStillServesAndCleansUp) {
  SKIP_UNLESS_ROOT();
  const auto nobody = account("nobody");
  if (!nobody) GTEST_SKIP() << "no user 'nobody' on this machine";
  TempDir d;
  // The user must make and remove the socket's and the mirror's entries here.
  ASSERT_EQ(::chown(d.dir().c_str(), nobody->uid, nobody->gid), 0) << std::strerror(errno);
  const auto grp = group_not_of(*nobody);
  const std::string conf =
      config(d, "[daemon]\nuser = \"nobody\"\n" + (grp ? "[socket]\ngroup = \"" + grp->first + "\"\n" : ""));
  DaemonProcess p(IMUFUSED_BIN, {"--config", conf}, d.dir().string(), {}, true, true, false);
  expect_version(p);

  EXPECT_EQ(ids(p.pid(), "Uid"), std::vector<long>(4, static_cast<long>(nobody->uid))) << p.log();
  EXPECT_EQ(ids(p.pid(), "Gid"), std::vector<long>(4, static_cast<long>(nobody->gid))) << p.log();
  EXPECT_NE(p.log().find("running as user 'nobody' (uid " + std::to_string(nobody->uid)), std::string::npos)
      << p.log();

  struct stat st{};
  ASSERT_EQ(::stat(p.socket_path().c_str(), &st), 0);
  EXPECT_EQ(st.st_uid, nobody->uid);
  if (grp) {
    EXPECT_EQ(st.st_gid, grp->second) << "socket.group = " << grp->first << " not applied: " << p.log();
  }
  ASSERT_EQ(::stat((p.mirror_path() + "/iio:device0/name").c_str(), &st), 0) << p.log();
  EXPECT_EQ(st.st_uid, nobody->uid);

  {
    TestClient c(p.socket_path());
    c.send("{\"cmd\":\"status\"}\n");
    auto s = c.line_of("STATUS");
    ASSERT_TRUE(s) << p.log();
    EXPECT_EQ(json::parse(*s)["backend"], "sim");
  }

  p.signal(SIGTERM);
  EXPECT_EQ(p.wait(10s), 0) << p.log();
  EXPECT_FALSE(fs::exists(p.socket_path())) << p.log();
  EXPECT_FALSE(fs::exists(p.mirror_path())) << p.log();
  EXPECT_FALSE(fs::exists(p.socket_path() + ".lock")) << p.log();
  EXPECT_FALSE(fs::exists(p.mirror_path() + ".lock")) << p.log();
}

TEST(Privileges, RootMakesMissingDirectoriesForTheUserAndRefusesOnesItCannotWrite) {
  SKIP_UNLESS_ROOT();
  const auto nobody = account("nobody");
  if (!nobody) GTEST_SKIP() << "no user 'nobody' on this machine";
  TempDir d;
  ASSERT_EQ(::chmod(d.dir().c_str(), 0755), 0);  // root's, but the user may pass through
  const std::string conf = config(d, "[daemon]\nuser = \"nobody\"\n");
  const std::string run = d.path("run");

  // A /run/imufuse that does not exist yet: made for the user, as
  // RuntimeDirectory= makes it for the service.
  {
    DaemonProcess p(IMUFUSED_BIN, {"--config", conf, "--socket", run + "/s.sock", "--mirror", run + "/iio"},
                    d.dir().string(), {}, false, false, false);
    for (int i = 0; i < 500 && !fs::exists(run + "/s.sock"); ++i) std::this_thread::sleep_for(20ms);
    TestClient c(run + "/s.sock");
    ASSERT_TRUE(c.line()) << p.log();
    struct stat st{};
    ASSERT_EQ(::stat(run.c_str(), &st), 0);
    EXPECT_EQ(st.st_uid, nobody->uid);
    EXPECT_EQ(st.st_mode & 07777, 0755u);
    p.signal(SIGTERM);
    EXPECT_EQ(p.wait(10s), 0) << p.log();
    EXPECT_FALSE(fs::exists(run + "/s.sock")) << p.log();
    EXPECT_FALSE(fs::exists(run + "/iio")) << p.log();
  }

  // One the user cannot write to: refused before anything is claimed.
  DaemonProcess p(IMUFUSED_BIN, {"--config", conf}, d.dir().string(), {}, true, false, false);
  EXPECT_EQ(p.wait(10s), 78) << p.log();
  EXPECT_NE(p.log().find("socket.path: " + d.dir().string() + " is not writable for user 'nobody'"), std::string::npos)
      << p.log();
  EXPECT_FALSE(fs::exists(p.socket_path() + ".lock"));
}

TEST(Privileges, AllowRootStaysRootWithOneWarning) {
  SKIP_UNLESS_ROOT();
  TempDir d;
  const std::string conf = config(d, "[daemon]\nuser = \"imufuse-test-no-such-user\"\n");
  DaemonProcess p(IMUFUSED_BIN, {"--config", conf, "--allow-root"}, d.dir().string());
  expect_version(p);
  EXPECT_EQ(ids(p.pid(), "Uid"), std::vector<long>(4, 0L)) << p.log();
  const std::string log = p.log();
  const std::string warning = "<4>running as root (--allow-root)";
  const auto first = log.find(warning);
  ASSERT_NE(first, std::string::npos) << log;
  EXPECT_EQ(log.find("running as root", first + warning.size()), std::string::npos) << log;
  p.signal(SIGTERM);
  EXPECT_EQ(p.wait(10s), 0) << p.log();
}
