// The Unix-socket server: accepts clients on the configured path or on the
// socket systemd passed (sd_listen_fds), reads each peer's credentials, admits
// it or not (admission.hpp), and fans every published sample out to the
// sessions. A path it binds itself it first claims with a PathLock, so that a
// second daemon neither binds nor unlinks it.
#pragma once

#include <utility>  // before Asio: Boost 1.74 uses std::exchange without it under C++20
#include <boost/asio.hpp>
#include <memory>
#include <string>
#include <vector>

#include "admission.hpp"
#include "daemon_config.hpp"
#include "log.hpp"
#include "path_lock.hpp"
#include "session.hpp"
#include "session_host.hpp"
#include "token_bucket.hpp"

namespace imufuse::daemon {

// The listening socket systemd passed (socket activation), checked, or -1
// when there is none. Throws std::runtime_error when what was passed is not
// one listening AF_UNIX stream socket.
int activation_socket();

class Server {
 public:
  // Takes (a copy of) activated_fd, systemd's socket, or without one claims
  // socket.path (PathLock) without touching it yet: the first thing the
  // daemon does, before its sensors. Throws std::runtime_error naming
  // socket.path on failure, and when another daemon holds it.
  Server(boost::asio::io_context& io, SessionHost& host, const config::SocketConfig& config, int activated_fd);
  ~Server();

  // Binds the claimed path (replacing a stale socket file) and starts
  // accepting. Throws std::runtime_error naming socket.path.
  void listen();

  void publish(const OutputSample& s);
  // Around the samples of one wake-up: each client gets them in one write.
  void cork();
  void uncork();
  void set_decimate(std::uint32_t d) { decimate_ = d; }
  std::uint32_t decimate() const { return decimate_; }
  std::size_t clients() const;
  std::uint64_t dropped_total() const;
  bool activated() const { return activated_; }
  const std::string& path() const { return path_; }

  // Stops accepting, closes every session, removes the socket file (unless
  // systemd owns it), then gives up the claim on its path.
  void shutdown();

 private:
  void accept();
  PeerCredentials credentials(boost::asio::local::stream_protocol::socket& s) const;
  void prune();
  void admit_or_refuse(std::shared_ptr<Session> session);

  boost::asio::io_context& io_;
  SessionHost& host_;
  config::SocketConfig config_;
  boost::asio::local::stream_protocol::acceptor acceptor_;
  // Connections are taken at up to 200/s (bursts of 128), the rest wait in
  // the listen backlog: reconnecting must not get round the command limit,
  // nor keep the real-time I/O thread busy with accepts and refusals.
  TokenBucket accept_budget_{200, 128};
  boost::asio::steady_timer accept_timer_;
  std::vector<std::shared_ptr<Session>> sessions_;
  std::string path_;
  bool activated_ = false;
  bool created_file_ = false;
  PathLock lock_;
  // Anyone may connect as often as the accept rate allows: refusals are
  // logged once per 10 s at most.
  LogThrottle refusal_log_{10'000'000'000};
  gid_t admin_gid_ = static_cast<gid_t>(-1);
  std::uint32_t decimate_ = 1;
  std::uint64_t dropped_closed_ = 0;  // drops of sessions already gone
};

}  // namespace imufuse::daemon
