// Test harness: runs the real imufused binary on a private socket and mirror
// directory, and talks to it like a client would (blocking POSIX sockets with
// timeouts; product code goes through Asio, a test harness need not).
#pragma once

#include <sys/types.h>

#include <chrono>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace imufuse::test {

class DaemonProcess {
 public:
  // Starts `binary` with `args` (the socket and mirror options are added
  // unless `add_paths` is false) and `env` added to the environment, then
  // waits until the socket accepts. Throws on failure. Run as root (CI),
  // imufused gets --allow-root too, as the tests' daemon stays root, unless
  // `allow_root` is false (the tests of the drop itself); also when started
  // through a launcher named in `binary` (taskset, systemd-socket-activate).
  DaemonProcess(const std::string& binary, std::vector<std::string> args, const std::string& dir,
                std::map<std::string, std::string> env = {}, bool add_paths = true, bool wait_for_socket = true,
                bool allow_root = true);
  ~DaemonProcess();

  const std::string& socket_path() const { return socket_; }
  const std::string& mirror_path() const { return mirror_; }
  pid_t pid() const { return pid_; }
  void signal(int sig) const;
  // Waits for the exit; returns the exit status, or -signal, or nullopt on timeout.
  std::optional<int> wait(std::chrono::milliseconds timeout);
  // Everything the daemon wrote to stderr so far.
  std::string log() const;

 private:
  pid_t pid_ = -1;
  std::string socket_, mirror_, log_path_;
  bool exited_ = false;
};

class TestClient {
 public:
  explicit TestClient(const std::string& socket_path);
  ~TestClient();
  void send(const std::string& text);
  // Next '\n'-terminated line (without it), or nullopt on timeout / EOF.
  std::optional<std::string> line(std::chrono::milliseconds timeout = std::chrono::milliseconds(3000));
  // Next line whose "class" is `cls`, skipping others.
  std::optional<std::string> line_of(const std::string& cls,
                                     std::chrono::milliseconds timeout = std::chrono::milliseconds(3000));
  // Exactly n raw bytes, or fewer on timeout / EOF.
  std::string bytes(std::size_t n, std::chrono::milliseconds timeout = std::chrono::milliseconds(3000));
  // True when the server closed the connection within the timeout.
  bool closed_by_peer(std::chrono::milliseconds timeout);
  int fd() const { return fd_; }

 private:
  bool fill(std::chrono::steady_clock::time_point deadline);
  int fd_ = -1;
  std::string buf_;
  bool eof_ = false;
};

}  // namespace imufuse::test
