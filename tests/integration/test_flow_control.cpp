// Flow control of commands (docs/protocol.md, "Flow control"): a client that
// floods commands is read at the command rate, and one that never reads its
// replies stops being read. Neither loses a command or a reply.
#include <gtest/gtest.h>
#include <linux/sockios.h>
#include <sys/ioctl.h>

#include <chrono>
#include <string>
#include <thread>

#include "daemon_process.hpp"
#include "temp_dir.hpp"

using imufuse::test::DaemonProcess;
using imufuse::test::TempDir;
using imufuse::test::TestClient;
using namespace std::chrono_literals;

namespace {

// The session's budget (session.hpp): 1000 commands/s, bursts of 32.
constexpr int kPerSecond = 1000, kBurst = 32;

std::string repeated(const std::string& line, int n) {
  std::string s;
  for (int i = 0; i < n; ++i) s += line;
  return s;
}

// Bytes this client has written that the server has not read yet.
int unread_by_server(const TestClient& c) {
  int n = -1;
  EXPECT_EQ(::ioctl(c.fd(), SIOCOUTQ, &n), 0);
  return n;
}

}  // namespace

TEST(FlowControl, AFloodOfCommandsIsAnsweredInFullAtTheCommandRate) {
  TempDir d;
  DaemonProcess p(IMUFUSED_BIN, {"--simulate"}, d.dir().string());
  TestClient c(p.socket_path());
  ASSERT_TRUE(c.line_of("VERSION"));
  constexpr int kCommands = 600;
  const auto t0 = std::chrono::steady_clock::now();
  c.send(repeated("{\"cmd\":\"version\"}\n", kCommands));
  int answered = 0;
  while (answered < kCommands && c.line_of("VERSION", 5s)) ++answered;
  const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(answered, kCommands);
  // A lower bound only: a loaded machine can make it slower, never faster.
  const double least = static_cast<double>(kCommands - kBurst) / kPerSecond;
  EXPECT_GE(took, 0.95 * least) << "600 commands answered in " << took << " s";
}

TEST(FlowControl, AClientThatDoesNotReadItsRepliesStopsBeingRead) {
  TempDir d;
  DaemonProcess p(IMUFUSED_BIN, {"--simulate"}, d.dir().string());
  TestClient c(p.socket_path());
  ASSERT_TRUE(c.line_of("VERSION"));
  constexpr int kCommands = 3000;  // 51 kB: fits the socket buffer, so send() does not block
  c.send(repeated("{\"cmd\":\"status\"}\n", kCommands));
  // At the command rate the server could read all of it in 3 s. It must stop
  // once the replies it holds for this client reach the limit.
  std::this_thread::sleep_for(4500ms);
  const int unread = unread_by_server(c);
  EXPECT_GT(unread, 0) << "the server read every command although its replies were not read";
  int answered = 0;
  while (answered < kCommands && c.line_of("STATUS", 5s)) ++answered;
  EXPECT_EQ(answered, kCommands);
  EXPECT_EQ(unread_by_server(c), 0);
}
