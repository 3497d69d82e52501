// Flow control of commands and connections (docs/protocol.md, "Flow
// control"): a client that floods commands is read at the command rate, one
// that never reads its replies stops being read, and connections are taken
// at the accept rate. None of them loses a command or a reply.
#include <gtest/gtest.h>
#include <linux/sockios.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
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

// What the kernel charges the sender for one send of `bytes` on a Unix
// stream socket (the skb's truesize, which SIOCOUTQ counts), measured on a
// socket pair nobody reads.
int skb_charge(const std::string& bytes) {
  int sv[2];
  if (::socketpair(AF_UNIX, SOCK_STREAM, 0, sv) != 0) return -1;
  int charge = -1;
  if (::send(sv[0], bytes.data(), bytes.size(), MSG_DONTWAIT) == static_cast<ssize_t>(bytes.size()))
    ::ioctl(sv[0], SIOCOUTQ, &charge);
  ::close(sv[0]);
  ::close(sv[1]);
  return charge;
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
  const std::string one = "{\"cmd\":\"status\"}\n";
  c.send(one);
  const auto first = c.line_of("STATUS");
  ASSERT_TRUE(first);
  const std::size_t reply_bytes = first->size() + 1;
  // 3000 commands in 100 sends: SIOCOUTQ counts what the server has not read
  // in whole sends (the kernel's charge per skb), so this is its resolution.
  constexpr int kSends = 100, kPerSend = 30, kCommands = kSends * kPerSend;
  const std::string chunk = repeated(one, kPerSend);
  const int charge = skb_charge(chunk);
  ASSERT_GT(charge, 0);
  for (int i = 0; i < kSends; ++i)  // never blocking: a server that stopped reading must fail this test, not hang it
    ASSERT_EQ(::send(c.fd(), chunk.data(), chunk.size(), MSG_DONTWAIT), static_cast<ssize_t>(chunk.size())) << i;
  // At the command rate the server could read all of it in 3 s. It must stop
  // once the replies the socket has not taken reach the limit.
  std::this_thread::sleep_for(4500ms);
  const int unread = unread_by_server(c);
  ASSERT_GT(unread, 0) << "the server read every command although its replies were not read";
  // What it did read: at most the 64 replies it may hold, those in its last
  // write (64 KiB) and those the socket buffer took. That buffer is
  // net.core.wmem_default, which a send may overshoot by one skb of up to half
  // of it; replies vary in length (STATUS has grown to ~1.1 kB with each
  // sensor's health, and its numbers change width), so count them 20 % shorter
  // than the first.
  const int unread_sends = (unread + charge - 1) / charge;
  const std::size_t read_commands = static_cast<std::size_t>(kSends - unread_sends) * kPerSend;
  std::size_t wmem = 212992;
  if (std::FILE* f = std::fopen("/proc/sys/net/core/wmem_default", "r")) {
    if (std::fscanf(f, "%zu", &wmem) != 1) wmem = 212992;
    std::fclose(f);
  }
  const std::size_t most = 64 + (65536 + wmem * 3 / 2) * 10 / (reply_bytes * 8) + kPerSend;
  EXPECT_LE(read_commands, most) << "replies of " << reply_bytes << " bytes, wmem_default " << wmem;
  int answered = 0;
  while (answered < kCommands && c.line_of("STATUS", 5s)) ++answered;
  EXPECT_EQ(answered, kCommands);
  EXPECT_EQ(unread_by_server(c), 0);
}

TEST(FlowControl, AfterTheClientShutsDownItsSideItGetsEveryReplyThenTheEnd) {
  TempDir d;
  DaemonProcess p(IMUFUSED_BIN, {"--simulate"}, d.dir().string());
  TestClient c(p.socket_path());
  ASSERT_TRUE(c.line_of("VERSION"));
  c.send(repeated("{\"cmd\":\"version\"}\n", 100));  // beyond one burst: some wait for the budget
  ASSERT_EQ(::shutdown(c.fd(), SHUT_WR), 0);              // what `socat` does at the end of its input
  int answered = 0;
  while (answered < 100 && c.line_of("VERSION", 5s)) ++answered;
  EXPECT_EQ(answered, 100);
  EXPECT_TRUE(c.closed_by_peer(5s));
}

TEST(FlowControl, AWatchGoesOnAfterTheClientShutsDownItsSide) {
  TempDir d;
  DaemonProcess p(IMUFUSED_BIN, {"--simulate"}, d.dir().string());
  TestClient c(p.socket_path());
  ASSERT_TRUE(c.line_of("VERSION"));
  c.send("{\"cmd\":\"watch\"}\n");
  ASSERT_TRUE(c.line_of("WATCH"));
  ASSERT_EQ(::shutdown(c.fd(), SHUT_WR), 0);
  std::this_thread::sleep_for(300ms);  // long past the EOF
  int samples = 0;
  while (samples < 100 && c.line_of("IMU", 3s)) ++samples;
  EXPECT_EQ(samples, 100);
}

TEST(FlowControl, ConnectionsAreTakenAtTheAcceptRate) {
  // The server's accept budget (server.hpp): 200/s, bursts of 128.
  TempDir d;
  DaemonProcess p(IMUFUSED_BIN, {"--simulate"}, d.dir().string());
  constexpr int kConnections = 400;
  const auto t0 = std::chrono::steady_clock::now();
  int greeted = 0;
  for (int i = 0; i < kConnections; ++i) {
    TestClient c(p.socket_path());  // connect, get VERSION, close
    greeted += c.line_of("VERSION", 10s).has_value();
  }
  const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(greeted, kConnections);
  const double least = static_cast<double>(kConnections - 128) / 200;  // a lower bound only, as above
  EXPECT_GE(took, 0.95 * least) << kConnections << " connections in " << took << " s";
  TestClient after(p.socket_path());  // and the server still serves
  ASSERT_TRUE(after.line_of("VERSION"));
  after.send("{\"cmd\":\"status\"}\n");
  EXPECT_TRUE(after.line_of("STATUS"));
}
