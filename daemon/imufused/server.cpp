#include "server.hpp"

#include <fcntl.h>
#include <grp.h>
#include <pwd.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <systemd/sd-daemon.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace imufuse::daemon {

namespace asio = boost::asio;
using stream = asio::local::stream_protocol;

namespace {

std::optional<gid_t> group_id(const std::string& name) {
  if (name.empty()) return std::nullopt;
  std::vector<char> buf(16384);
  group g{};
  group* out = nullptr;
  if (getgrnam_r(name.c_str(), &g, buf.data(), buf.size(), &out) != 0 || !out) return std::nullopt;
  return out->gr_gid;
}

// The peer's supplementary groups as the kernel holds them (SO_PEERGROUPS,
// Linux 4.13): the groups its file access is checked with, and no
// name-service lookup, which on LDAP or sssd could block this real-time
// thread for seconds. nullopt when the kernel does not have it.
std::optional<bool> peer_in_group(int fd, gid_t wanted) {
  std::vector<gid_t> groups(64);
  for (int tries = 0; tries < 4; ++tries) {
    auto len = static_cast<socklen_t>(groups.size() * sizeof(gid_t));
    if (::getsockopt(fd, SOL_SOCKET, SO_PEERGROUPS, groups.data(), &len) == 0) {
      groups.resize(len / sizeof(gid_t));
      return std::find(groups.begin(), groups.end(), wanted) != groups.end();
    }
    if (errno != ERANGE) return std::nullopt;
    groups.resize(len / sizeof(gid_t) + 1);  // the kernel said how many there are
  }
  return std::nullopt;
}

// The group database's view, for kernels without SO_PEERGROUPS.
bool in_group(uid_t uid, gid_t primary, gid_t wanted) {
  if (primary == wanted) return true;
  std::vector<char> buf(16384);
  passwd pw{};
  passwd* out = nullptr;
  if (getpwuid_r(uid, &pw, buf.data(), buf.size(), &out) != 0 || !out) return false;
  int n = 64;
  std::vector<gid_t> groups(static_cast<std::size_t>(n));
  if (getgrouplist(out->pw_name, primary, groups.data(), &n) < 0) {
    groups.resize(static_cast<std::size_t>(n));
    if (getgrouplist(out->pw_name, primary, groups.data(), &n) < 0) return false;
  }
  for (int i = 0; i < n; ++i)
    if (groups[static_cast<std::size_t>(i)] == wanted) return true;
  return false;
}

// A socket file left by a daemon that died: nobody answers on it. (Not
// blocking: a live daemon's full backlog must not hold up this one's start.)
bool stale_socket(const std::string& path) {
  int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  if (fd < 0) return false;
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::strncpy(addr.sun_path, path.c_str(), sizeof addr.sun_path - 1);
  const int r = ::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr);
  const int err = errno;
  ::close(fd);
  return r != 0 && err == ECONNREFUSED;
}

}  // namespace

int activation_socket() {
  // 0: leave LISTEN_FDS and LISTEN_PID set, for a standby daemon that
  // re-executes itself (same pid) to be activated again.
  const int n = sd_listen_fds(0);
  if (n <= 0) return -1;
  if (n > 1) throw std::runtime_error("socket: systemd passed " + std::to_string(n) + " sockets, expected one");
  if (sd_is_socket_unix(SD_LISTEN_FDS_START, SOCK_STREAM, 1, nullptr, 0) <= 0)
    throw std::runtime_error("socket: the socket systemd passed is not a listening AF_UNIX stream socket");
  return SD_LISTEN_FDS_START;
}

Server::Server(asio::io_context& io, SessionHost& host, const config::SocketConfig& config, int activated_fd)
    : io_(io), host_(host), config_(config), acceptor_(io), accept_timer_(io), path_(config.path) {
  if (auto gid = group_id(config.admin_group)) admin_gid_ = *gid;
  if (activated_fd >= 0) {
    // A copy: the caller keeps the original, which outlives a daemon that
    // fails to start (standby.hpp).
    const int fd = ::fcntl(activated_fd, F_DUPFD_CLOEXEC, 3);
    if (fd < 0) throw std::runtime_error(std::string("socket: duplicating systemd's socket: ") + std::strerror(errno));
    acceptor_.assign(stream(), fd);
    activated_ = true;
    path_ = "(socket activation)";
    return;
  }
  if (path_.size() >= sizeof(sockaddr_un::sun_path))
    throw std::runtime_error("socket.path: longer than " + std::to_string(sizeof(sockaddr_un::sun_path) - 1) +
                             " bytes: " + path_);
  PathLock::Failure why;
  if (!lock_.acquire(path_, &why)) throw std::runtime_error(why.describe("socket.path", path_));
}

void Server::listen() {
  if (!activated_) {
    struct stat st{};
    if (::lstat(path_.c_str(), &st) == 0) {
      // Ours by the lock: a socket file here is a dead daemon's, unless some
      // other program (or an imufused without the lock) is listening on it.
      if (!S_ISSOCK(st.st_mode)) throw std::runtime_error("socket.path: " + path_ + " exists and is not a socket");
      if (!stale_socket(path_)) throw std::runtime_error("socket.path: " + path_ + ": another program is listening");
      ::unlink(path_.c_str());
    }
    boost::system::error_code bec;
    acceptor_.open(stream(), bec);
    if (!bec) acceptor_.bind(stream::endpoint(path_), bec);
    if (bec) throw std::runtime_error("socket.path: cannot bind " + path_ + ": " + bec.message());
    created_file_ = true;
    acceptor_.listen(asio::socket_base::max_listen_connections, bec);
    if (bec) throw std::runtime_error("socket.path: cannot listen on " + path_ + ": " + bec.message());
    if (::chmod(path_.c_str(), config_.mode) != 0)
      log_warning("socket.mode: chmod %s: %s", path_.c_str(), std::strerror(errno));
    if (auto gid = group_id(config_.group); gid && ::chown(path_.c_str(), static_cast<uid_t>(-1), *gid) != 0)
      log_warning("socket.group: chown %s: %s", path_.c_str(), std::strerror(errno));
    else if (!config_.group.empty() && !gid)
      log_warning("socket.group: no group '%s'", config_.group.c_str());
  }
  accept();
}

Server::~Server() { shutdown(); }

PeerCredentials Server::credentials(stream::socket& s) const {
  PeerCredentials p;
  ucred cred{};
  socklen_t len = sizeof cred;
  if (::getsockopt(s.native_handle(), SOL_SOCKET, SO_PEERCRED, &cred, &len) == 0) {
    p.pid = cred.pid;
    p.uid = cred.uid;
    p.gid = cred.gid;
    const bool have_group = admin_gid_ != static_cast<gid_t>(-1);
    if (cred.uid == 0 || (have_group && cred.gid == admin_gid_)) {
      p.admin = true;
    } else if (have_group) {
      const auto member = peer_in_group(s.native_handle(), admin_gid_);
      p.admin = member ? *member : in_group(cred.uid, cred.gid, admin_gid_);
    }
  }
  return p;
}

void Server::accept() {
  const std::int64_t now = steady_now_ns();
  if (!accept_budget_.available(now)) {
    accept_timer_.expires_after(accept_budget_.wait(now));
    accept_timer_.async_wait([this](boost::system::error_code ec) {
      if (!ec && acceptor_.is_open()) accept();
    });
    return;
  }
  acceptor_.async_accept([this](boost::system::error_code ec, stream::socket socket) {
    if (ec == asio::error::operation_aborted) return;
    accept_budget_.spend();  // a failure too: EMFILE must not spin this thread
    if (ec) {
      log_warning("socket: accept failed: %s", ec.message().c_str());
      accept();
      return;
    }
    prune();
    PeerCredentials peer = credentials(socket);
    const auto idle = std::chrono::duration_cast<std::chrono::nanoseconds>(
        std::chrono::duration<double>(config_.idle_timeout_s));
    admit_or_refuse(std::make_shared<Session>(std::move(socket), host_, peer,
                                              static_cast<std::size_t>(config_.queue_depth), idle));
    accept();
  });
}

void Server::admit_or_refuse(std::shared_ptr<Session> session) {
  const PeerCredentials& peer = session->peer();
  std::size_t same_uid = 0;
  for (const auto& s : sessions_) same_uid += !s->peer().admin && s->peer().uid == peer.uid;
  const Admission a = admit(config_, sessions_.size(), same_uid, peer.admin);
  if (a != Admission::Admitted) {
    const std::string why = refusal_reason(a, config_, peer.uid);
    std::string msg;
    codec::encode_error(why, msg);
    session->send_message(std::move(msg));
    session->close_after_flush();
    if (refusal_log_.allow(steady_now_ns())) {
      const auto more = refusal_log_.suppressed();
      log_warning("refused a client (pid %d, uid %u): %s%s", static_cast<int>(peer.pid),
                  static_cast<unsigned>(peer.uid), why.c_str(),
                  more ? (" (and " + std::to_string(more) + " more since the last such line)").c_str() : "");
    }
    return;
  }
  log_debug("client connected: pid %d uid %u%s", static_cast<int>(peer.pid), static_cast<unsigned>(peer.uid),
            peer.admin ? " (admin)" : "");
  sessions_.push_back(session);
  session->start();
}

void Server::prune() {
  std::erase_if(sessions_, [this](const std::shared_ptr<Session>& s) {
    if (s->open()) return false;
    dropped_closed_ += s->dropped_total();
    return true;
  });
}

void Server::publish(const OutputSample& s) {
  SampleEncodings encoded(s);
  for (auto& session : sessions_) session->deliver(encoded, decimate_);
}

void Server::cork() {
  for (auto& session : sessions_) session->cork();
}

void Server::uncork() {
  for (auto& session : sessions_) session->uncork();
}

std::size_t Server::clients() const {
  std::size_t n = 0;
  for (const auto& s : sessions_) n += s->open();
  return n;
}

std::uint64_t Server::dropped_total() const {
  std::uint64_t n = dropped_closed_;
  for (const auto& s : sessions_) n += s->dropped_total();
  return n;
}

void Server::shutdown() {
  boost::system::error_code ec;
  accept_timer_.cancel();
  acceptor_.close(ec);
  for (auto& s : sessions_) s->close();
  sessions_.clear();
  if (created_file_) {
    ::unlink(path_.c_str());
    created_file_ = false;
  }
  lock_.release();  // after the unlink: until then the path is ours
}

}  // namespace imufuse::daemon
