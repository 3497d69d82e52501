// A NOTIFY_SOCKET for a daemon under test: collects every datagram it sends
// (READY=1, STATUS=, WATCHDOG=1, ...), as systemd would receive them.
#pragma once

#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <string>
#include <vector>

namespace imufuse::test {

class NotifyListener {
 public:
  explicit NotifyListener(const std::string& path) : path_(path) {
    fd_ = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    std::strncpy(a.sun_path, path.c_str(), sizeof a.sun_path - 1);
    bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a);
  }
  ~NotifyListener() { close(fd_); }
  // Messages received within `window`.
  std::vector<std::string> collect(std::chrono::milliseconds window) {
    std::vector<std::string> out;
    const auto end = std::chrono::steady_clock::now() + window;
    while (std::chrono::steady_clock::now() < end) {
      pollfd p{fd_, POLLIN, 0};
      if (poll(&p, 1, 20) <= 0) continue;
      char b[4096];
      ssize_t n = recv(fd_, b, sizeof b, 0);
      if (n > 0) out.emplace_back(b, static_cast<std::size_t>(n));
    }
    return out;
  }

 private:
  std::string path_;
  int fd_;
};

}  // namespace imufuse::test
