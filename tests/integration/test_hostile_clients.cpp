// Clients that misbehave on purpose (issue 12, "Hostile clients"): they hold
// connections open and say nothing, send garbage, a megabyte with no newline,
// shut down half the connection or die in the middle of a command. Through
// all of it the daemon stays up, a watching client loses no sample, admins
// can still get in, and every descriptor the daemon opened for them is closed
// again (/proc/PID/fd).
#include <grp.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "daemon_process.hpp"
#include "temp_dir.hpp"

using imufuse::test::DaemonProcess;
using imufuse::test::TempDir;
using imufuse::test::TestClient;
using json = nlohmann::json;
using namespace std::chrono_literals;
namespace fs = std::filesystem;

namespace {

constexpr uid_t kNobody = 65534;
constexpr uid_t kOtherUser = 65533;  // a second unprivileged uid; it needs no passwd entry

// mode 0666: the unprivileged children must reach the socket. queue_depth
// 4000 (20 s at 200 Hz): "loses nothing" is about the daemon, not about this
// test's reader thread, which a loaded machine may hold up for a second.
std::unique_ptr<DaemonProcess> start(const TempDir& d, const std::string& extra_socket_keys = "") {
  const std::string conf = d.path("imufused.conf");
  imufuse::test::write_file(conf, "[socket]\nmode = 0o666\nqueue_depth = 4000\n" + extra_socket_keys);
  auto p = std::make_unique<DaemonProcess>(IMUFUSED_BIN, std::vector<std::string>{"--simulate", "--config", conf},
                                           d.dir().string());
  fs::permissions(d.dir(), fs::perms::all);
  return p;
}

bool eventually(const std::function<bool()>& ok, std::chrono::seconds within = 20s) {
  const auto end = std::chrono::steady_clock::now() + within;
  while (std::chrono::steady_clock::now() < end) {
    if (ok()) return true;
    std::this_thread::sleep_for(20ms);
  }
  return ok();
}

// The descriptors a client could leak: every one but the mirror's. The
// mirror keeps the files of one update open and closes them together at its
// end (one close_range), so their number depends on when it is looked at.
int open_fds(const DaemonProcess& p) {
  const std::string fd_dir = "/proc/" + std::to_string(p.pid()) + "/fd";
  const std::string mirror = fs::weakly_canonical(p.mirror_path()).string() + "/";
  int n = 0;
  std::error_code ec;
  for (auto it = fs::directory_iterator(fd_dir, ec); !ec && it != fs::end(it); it.increment(ec)) {
    std::error_code link_ec;
    const std::string target = fs::read_symlink(it->path(), link_ec).string();
    if (link_ec) continue;  // closed since the directory was read
    if (target.rfind(mirror, 0) == 0) continue;
    ++n;
  }
  return n;
}

// The daemon's descriptors come back to `baseline` once the hostile clients
// are gone: none leaked.
void expect_no_fd_leak(const DaemonProcess& p, int baseline) {
  EXPECT_TRUE(eventually([&] { return open_fds(p) == baseline; }))
      << "the daemon holds " << open_fds(p) << " descriptors (the mirror's not counted), " << baseline << " before";
}

void expect_still_serves(const DaemonProcess& p) {
  TestClient c(p.socket_path());
  c.send("{\"cmd\":\"status\"}\n");
  EXPECT_TRUE(c.line_of("STATUS", 10000ms)) << p.log();
}

// A client that watches for the whole test on its own thread and records
// every break in `seq` and every DROPPED.
class Watcher {
 public:
  explicit Watcher(const std::string& socket) : client_(socket) {
    client_.send("{\"cmd\":\"watch\"}\n");
    if (!client_.line_of("WATCH")) throw std::runtime_error("watch not acknowledged");
    thread_ = std::thread([this] { run(); });
  }
  ~Watcher() { stop(); }

  void stop() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
  }
  // Waits until it has read `more` samples beyond what it has now.
  bool reads_on(std::int64_t more) {
    const std::int64_t target = samples_ + more;
    return eventually([&] { return samples_ >= target || ended_; }) && !ended_;
  }
  std::int64_t samples() const { return samples_; }
  std::int64_t gaps() const { return gaps_; }
  std::int64_t dropped() const { return dropped_; }
  bool ended() const { return ended_; }

 private:
  void run() {
    std::int64_t prev = -1;
    while (!stop_) {
      auto l = client_.line(5000ms);
      if (!l) {
        ended_ = true;  // 5 s without a sample: the stream stopped
        return;
      }
      if (l->find("\"class\":\"DROPPED\"") != std::string::npos) {
        dropped_ += json::parse(*l)["count"].get<std::int64_t>();
        continue;
      }
      const auto at = l->find("\"seq\":");
      if (at == std::string::npos) continue;
      const std::int64_t seq = std::stoll(l->substr(at + 6));
      if (prev >= 0 && seq != prev + 1) ++gaps_;
      prev = seq;
      ++samples_;
    }
  }

  TestClient client_;
  std::thread thread_;
  std::atomic<bool> stop_{false}, ended_{false};
  std::atomic<std::int64_t> samples_{0}, gaps_{0}, dropped_{0};
};

void expect_lost_nothing(Watcher& w) {
  EXPECT_TRUE(w.reads_on(100)) << "the watching client's stream stopped";
  w.stop();
  EXPECT_FALSE(w.ended());
  EXPECT_EQ(w.gaps(), 0);
  EXPECT_EQ(w.dropped(), 0);
}

// Runs `body` in a child process as `uid` (groups cleared). The child reports
// one line with `say`; when `hold` is set, `say` then blocks until the parent
// calls release(), so what the child has open stays open until then.
class ChildAs {
 public:
  using Say = std::function<void(const std::string&)>;
  ChildAs(uid_t uid, const std::function<void(const Say&)>& body, bool hold = false) {
    int report[2], release[2];
    if (::pipe(report) != 0 || ::pipe(release) != 0) throw std::runtime_error("pipe");
    pid_ = ::fork();
    if (pid_ == 0) {
      ::close(report[0]);
      ::close(release[1]);
      const Say say = [&](const std::string& line) {
        const std::string out = line + "\n";
        [[maybe_unused]] auto n = ::write(report[1], out.data(), out.size());
        char c;
        if (hold) [[maybe_unused]] auto m = ::read(release[0], &c, 1);  // returns when the parent closes its end
      };
      if (::setgroups(0, nullptr) != 0 || ::setgid(uid) != 0 || ::setuid(uid) != 0) _exit(2);
      try {
        body(say);
      } catch (const std::exception& e) {
        say(std::string("child failed: ") + e.what());
      }
      _exit(0);
    }
    ::close(report[1]);
    ::close(release[0]);
    report_ = report[0];
    release_ = release[1];
  }
  ~ChildAs() {
    release();
    if (pid_ > 0) ::waitpid(pid_, nullptr, 0);
    ::close(report_);
  }
  // The child's line, or "" on timeout.
  std::string report(std::chrono::seconds timeout = 60s) {
    std::string out;
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (out.find('\n') == std::string::npos && std::chrono::steady_clock::now() < end) {
      pollfd p{report_, POLLIN, 0};
      if (::poll(&p, 1, 100) <= 0) continue;
      char b[512];
      const auto n = ::read(report_, b, sizeof b);
      if (n <= 0) break;
      out.append(b, static_cast<std::size_t>(n));
    }
    if (auto nl = out.find('\n'); nl != std::string::npos) out.resize(nl);
    return out;
  }
  void release() {
    if (release_ >= 0) ::close(release_);
    release_ = -1;
  }

 private:
  pid_t pid_ = -1;
  int report_ = -1, release_ = -1;
};

std::string reply_as(uid_t uid, const std::string& socket, const std::string& command, const std::string& cls) {
  ChildAs child(uid, [&](const ChildAs::Say& say) {
    TestClient c(socket);
    c.send(command);
    auto l = c.line_of(cls, 10000ms);
    say(l ? *l : "no " + cls);
  });
  return child.report();
}

}  // namespace

// The finding: 200 idle connections took all 64 slots, and then
// `status` and root's `set` were refused with "too many clients".
TEST(HostileClients, IdleConnectionsFromOneUidLockNobodyOut) {
  TempDir d;
  auto p = start(d);
  Watcher watcher(p->socket_path());  // subscribed before the flood
  ASSERT_TRUE(watcher.reads_on(20));
  // nobody opens 200 connections, says nothing and holds them.
  ChildAs flood(
      kNobody,
      [&](const ChildAs::Say& say) {
        std::vector<std::unique_ptr<TestClient>> held;
        for (int i = 0; i < 200; ++i) held.push_back(std::make_unique<TestClient>(p->socket_path()));
        int greeted = 0, refused = 0;
        for (auto& c : held) {
          auto l = c->line(20000ms);
          if (l && l->find("\"class\":\"VERSION\"") != std::string::npos) ++greeted;
          else if (l && l->find("too many") != std::string::npos) ++refused;
        }
        say(std::to_string(greeted) + " " + std::to_string(refused));  // and hold them until released
      },
      true);
  const std::string counts = flood.report();
  ASSERT_FALSE(counts.empty() || counts.find("failed") != std::string::npos) << counts;
  const int greeted = std::stoi(counts), refused = std::stoi(counts.substr(counts.find(' ') + 1));
  EXPECT_EQ(greeted + refused, 200) << counts;
  EXPECT_LE(greeted, 16) << "socket.max_clients_per_uid (default 16) did not hold";

  // Root (an admin) gets in, for status and for set.
  {
    TestClient admin(p->socket_path());
    ASSERT_TRUE(admin.line_of("VERSION")) << p->log();
    admin.send("{\"cmd\":\"status\"}\n");
    EXPECT_TRUE(admin.line_of("STATUS")) << p->log();
    admin.send("{\"cmd\":\"set\",\"gyro_bandwidth\":8}\n");
    const auto ack = admin.line_of("SET");
    ASSERT_TRUE(ack) << p->log();
    EXPECT_EQ(json::parse(*ack)["gyro_bandwidth"], 8.0);
  }
  // So does another, unprivileged user: one uid cannot take every slot.
  const std::string other = reply_as(kOtherUser, p->socket_path(), "{\"cmd\":\"status\"}\n", "STATUS");
  EXPECT_NE(other.find("\"class\":\"STATUS\""), std::string::npos) << other;
  expect_lost_nothing(watcher);
  flood.release();
}

TEST(HostileClients, AConnectionThatSaysNothingIsClosedAfterTheIdleTimeout) {
  TempDir d;
  auto p = start(d, "idle_timeout = 2\n");
  TestClient silent(p->socket_path()), watching(p->socket_path()), talking(p->socket_path()),
      unwatched(p->socket_path());
  ASSERT_TRUE(silent.line_of("VERSION")) << p->log();
  watching.send("{\"cmd\":\"watch\"}\n");
  ASSERT_TRUE(watching.line_of("WATCH"));
  unwatched.send("{\"cmd\":\"watch\",\"decimate\":1000}\n{\"cmd\":\"unwatch\"}\n");
  ASSERT_TRUE(unwatched.line_of("WATCH"));
  // One that keeps sending commands stays, for longer than the timeout.
  const auto until = std::chrono::steady_clock::now() + 5s;
  while (std::chrono::steady_clock::now() < until) {
    talking.send("{\"cmd\":\"version\"}\n");
    ASSERT_TRUE(talking.line_of("VERSION")) << "a client sending commands was closed";
    std::this_thread::sleep_for(100ms);
  }
  // The silent one is told why, then closed.
  const auto why = silent.line_of("ERROR", 30000ms);
  ASSERT_TRUE(why) << p->log();
  EXPECT_NE(why->find("socket.idle_timeout"), std::string::npos) << *why;
  EXPECT_TRUE(silent.closed_by_peer(10s));
  // So is one that stopped watching and then said nothing.
  EXPECT_TRUE(unwatched.line_of("ERROR", 30000ms));
  EXPECT_TRUE(unwatched.closed_by_peer(10s));
  // And a watch goes on: 2 s more of samples.
  for (int i = 0; i < 400; ++i) ASSERT_TRUE(watching.line_of("IMU")) << i;
}

TEST(HostileClients, RandomBytes) {
  TempDir d;
  auto p = start(d);
  Watcher watcher(p->socket_path());
  ASSERT_TRUE(watcher.reads_on(20));
  const int baseline = open_fds(*p);
  std::mt19937 rng(12);
  for (int k = 0; k < 20; ++k) {
    TestClient c(p->socket_path());
    std::string junk(16384, '\0');
    for (char& b : junk) b = static_cast<char>(rng());
    c.send(junk);
    // Lines of random bytes are errors, and the connection stays (unless one
    // ran past 4096 bytes, which random bytes with a '\n' in every 256 hardly do).
    c.send("\n{\"cmd\":\"status\"}\n");
    if (!c.line_of("STATUS", 20000ms)) {
      EXPECT_TRUE(c.closed_by_peer(1s)) << "neither a reply nor a close";
    }
  }
  // And junk from clients that leave without reading a reply.
  for (int k = 0; k < 20; ++k) {
    TestClient c(p->socket_path());
    std::string junk(65536, '\0');
    for (char& b : junk) b = static_cast<char>(rng());
    ::send(c.fd(), junk.data(), junk.size(), MSG_DONTWAIT | MSG_NOSIGNAL);
  }
  expect_no_fd_leak(*p, baseline);
  expect_still_serves(*p);
  expect_lost_nothing(watcher);
}

TEST(HostileClients, AMegabyteWithNoNewline) {
  TempDir d;
  auto p = start(d);
  Watcher watcher(p->socket_path());
  ASSERT_TRUE(watcher.reads_on(20));
  const int baseline = open_fds(*p);
  {
    TestClient c(p->socket_path());
    ASSERT_TRUE(c.line_of("VERSION"));
    const std::string mb(1 << 20, 'a');
    std::size_t sent = 0;
    const auto end = std::chrono::steady_clock::now() + 20s;
    while (sent < mb.size() && std::chrono::steady_clock::now() < end) {
      const auto n = ::send(c.fd(), mb.data() + sent, mb.size() - sent, MSG_DONTWAIT | MSG_NOSIGNAL);
      if (n > 0) sent += static_cast<std::size_t>(n);
      else if (errno == EAGAIN) std::this_thread::sleep_for(5ms);
      else break;  // the server closed: expected once it has seen 4097 bytes
    }
    const auto e = c.line_of("ERROR", 20000ms);
    ASSERT_TRUE(e) << p->log();
    EXPECT_NE(e->find("4096"), std::string::npos) << *e;
    EXPECT_TRUE(c.closed_by_peer(10s));
  }
  expect_no_fd_leak(*p, baseline);
  expect_still_serves(*p);
  expect_lost_nothing(watcher);
}

TEST(HostileClients, HalfOpenConnections) {
  TempDir d;
  auto p = start(d);
  Watcher watcher(p->socket_path());
  ASSERT_TRUE(watcher.reads_on(20));
  const int baseline = open_fds(*p);
  // 30 clients shut down their sending side and never read, nor close.
  std::vector<std::unique_ptr<TestClient>> half;
  for (int i = 0; i < 30; ++i) {
    half.push_back(std::make_unique<TestClient>(p->socket_path()));
    if (i % 2) half.back()->send("{\"cmd\":\"sta");  // some mid-command
    ASSERT_EQ(::shutdown(half.back()->fd(), SHUT_WR), 0);
  }
  // The daemon closes its end of every one while they still hold theirs.
  expect_no_fd_leak(*p, baseline);
  expect_still_serves(*p);
  expect_lost_nothing(watcher);
}

TEST(HostileClients, AClientKilledMidWrite) {
  TempDir d;
  auto p = start(d);
  Watcher watcher(p->socket_path());
  ASSERT_TRUE(watcher.reads_on(20));
  const int baseline = open_fds(*p);
  for (int k = 0; k < 10; ++k) {
    int ready[2];
    ASSERT_EQ(::pipe(ready), 0);
    const pid_t child = ::fork();
    if (child == 0) {
      ::close(ready[0]);
      try {
        TestClient c(p->socket_path());
        c.send(k % 2 ? "{\"cmd\":\"set\",\"gyro_band" : "{\"cmd\":\"watch\",\"format\":\"bin");
        [[maybe_unused]] auto n = ::write(ready[1], "x", 1);
        for (;;) ::pause();  // until SIGKILL
      } catch (...) {
        _exit(3);
      }
    }
    ::close(ready[1]);
    char c;
    ASSERT_EQ(::read(ready[0], &c, 1), 1) << "the child could not connect";
    ::close(ready[0]);
    ::kill(child, SIGKILL);
    int status = 0;
    ::waitpid(child, &status, 0);
    ASSERT_TRUE(WIFSIGNALED(status));
  }
  expect_no_fd_leak(*p, baseline);
  expect_still_serves(*p);
  expect_lost_nothing(watcher);
}
