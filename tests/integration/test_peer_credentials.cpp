// Who may `set`: uid 0, or a member of socket.admin_group, judged by the
// credentials the kernel holds for the peer (SO_PEERCRED, SO_PEERGROUPS).
#include <grp.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <string>
#include <vector>

#include "daemon_process.hpp"
#include "temp_dir.hpp"

using imufuse::test::DaemonProcess;
using imufuse::test::TempDir;
using imufuse::test::TestClient;
namespace fs = std::filesystem;

namespace {

constexpr uid_t kNobody = 65534;
constexpr gid_t kNogroup = 65534;

// The reply line to `command` of a client running as uid/gid with the
// supplementary `groups`, or "child failed: ..." when the child could not run.
std::string reply_as(const std::string& socket, uid_t uid, gid_t gid, const std::vector<gid_t>& groups,
                     const std::string& command, const std::string& reply_class) {
  int pipefd[2];
  if (::pipe(pipefd) != 0) return "child failed: pipe";
  const pid_t child = ::fork();
  if (child == 0) {
    ::close(pipefd[0]);
    if (::setgroups(groups.size(), groups.data()) != 0 || ::setgid(gid) != 0 || ::setuid(uid) != 0) _exit(2);
    try {
      TestClient c(socket);
      c.send(command);
      auto l = c.line_of(reply_class);
      const std::string out = l ? *l : "no " + reply_class;
      [[maybe_unused]] auto n = ::write(pipefd[1], out.data(), out.size());
    } catch (...) {
      _exit(3);
    }
    _exit(0);
  }
  ::close(pipefd[1]);
  int status = 0;
  ::waitpid(child, &status, 0);
  std::string out(4096, '\0');
  const auto n = ::read(pipefd[0], out.data(), out.size());
  ::close(pipefd[0]);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) return "child failed: status " + std::to_string(status);
  out.resize(n > 0 ? static_cast<std::size_t>(n) : 0);
  return out;
}

std::unique_ptr<DaemonProcess> start_with_admin_group(const TempDir& d, const std::string& group) {
  const std::string conf = d.path("imufused.conf");
  imufuse::test::write_file(conf, "[socket]\nmode = 0o666\nadmin_group = \"" + group + "\"\n");
  auto p = std::make_unique<DaemonProcess>(IMUFUSED_BIN, std::vector<std::string>{"--simulate", "--config", conf},
                                           d.dir().string());
  fs::permissions(d.dir(), fs::perms::all);  // let the unprivileged children reach the socket
  return p;
}

}  // namespace

TEST(PeerCredentials, ASupplementaryGroupTheKernelHoldsMakesAnAdmin) {
  const group* g = ::getgrnam("users");
  ASSERT_NE(g, nullptr) << "the test needs the group 'users' (gid 100 on Debian)";
  const gid_t users = g->gr_gid;
  TempDir d;
  auto p = start_with_admin_group(d, "users");
  const std::string set = "{\"cmd\":\"set\",\"gyro_bandwidth\":6}\n";
  // nobody is not in 'users' in the group database; the kernel's credentials say
  // it is, and those are what file access is checked with too.
  const std::string member = reply_as(p->socket_path(), kNobody, kNogroup, {users}, set, "SET");
  EXPECT_NE(member.find("\"gyro_bandwidth\":6"), std::string::npos) << member;
  const std::string primary = reply_as(p->socket_path(), kNobody, users, {}, set, "SET");
  EXPECT_NE(primary.find("\"class\":\"SET\""), std::string::npos) << primary;
  const std::string outsider = reply_as(p->socket_path(), kNobody, kNogroup, {}, set, "ERROR");
  EXPECT_NE(outsider.find("permission denied"), std::string::npos) << outsider;
}
