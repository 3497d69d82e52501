#include "stream_clients.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cstring>
#include <stdexcept>
#include <string_view>

#include "report_util.hpp"

namespace imufuse::report {

// One JSON client in its own thread: a blocking recv loop that stamps
// CLOCK_MONOTONIC as soon as recv returns and, for every IMU line in what it
// got, records now - t_ns when t_ns falls inside the measurement window.
class StreamClient {
 public:
  StreamClient(const std::string& path, std::size_t reserve) {
    fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (fd_ < 0) throw std::runtime_error(std::string("socket: ") + std::strerror(errno));
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    std::strncpy(a.sun_path, path.c_str(), sizeof a.sun_path - 1);
    if (::connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
      const int e = errno;
      ::close(fd_);
      throw std::runtime_error("connect " + path + ": " + std::strerror(e));
    }
    timeval tv{0, 100000};  // so the thread sees the stop flag
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    const char watch[] = "{\"cmd\":\"watch\",\"format\":\"json\"}\n";
    if (::send(fd_, watch, sizeof watch - 1, MSG_NOSIGNAL) != static_cast<ssize_t>(sizeof watch - 1)) {
      ::close(fd_);
      throw std::runtime_error("send watch failed");
    }
    latency_ns_.reserve(reserve);
  }
  ~StreamClient() {
    if (fd_ >= 0) ::close(fd_);
  }
  StreamClient(const StreamClient&) = delete;
  StreamClient& operator=(const StreamClient&) = delete;

  void run(const std::atomic<bool>& stop, const std::atomic<std::int64_t>& from, const std::atomic<std::int64_t>& to,
           int priority) {
    if (priority > 0) {
      sched_param sp{};
      sp.sched_priority = priority;
      if (int e = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp)) {
        error_ = std::string("client SCHED_FIFO: ") + std::strerror(e);
        return;
      }
    }
    std::vector<char> buf(1 << 16);
    std::string pending;
    while (!stop.load(std::memory_order_relaxed)) {
      const ssize_t n = ::recv(fd_, buf.data(), buf.size(), 0);
      const std::int64_t now = mono_ns();
      if (n < 0) {
        if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) continue;
        error_ = std::string("recv: ") + std::strerror(errno);
        return;
      }
      if (n == 0) {
        error_ = "the daemon closed the connection" + (last_other_.empty() ? "" : " after " + last_other_);
        return;
      }
      pending.append(buf.data(), static_cast<std::size_t>(n));
      const std::int64_t lo = from.load(std::memory_order_relaxed), hi = to.load(std::memory_order_relaxed);
      std::size_t pos = 0;
      for (std::size_t nl; (nl = pending.find('\n', pos)) != std::string::npos; pos = nl + 1)
        handle(std::string_view(pending).substr(pos, nl - pos), now, lo, hi);
      pending.erase(0, pos);
    }
  }

  const std::vector<std::int64_t>& latency_ns() const { return latency_ns_; }
  std::uint64_t samples() const { return samples_; }
  std::uint64_t dropped() const { return dropped_; }
  const std::string& error() const { return error_; }

 private:
  void handle(std::string_view line, std::int64_t now, std::int64_t lo, std::int64_t hi) {
    static constexpr std::string_view kImu = "{\"class\":\"IMU\"", kDropped = "{\"class\":\"DROPPED\"",
                                      kTns = "\"t_ns\":", kCount = "\"count\":";
    if (line.starts_with(kImu)) {
      ++samples_;
      const std::size_t at = line.find(kTns);
      std::int64_t t = 0;
      if (at == std::string_view::npos ||
          std::from_chars(line.data() + at + kTns.size(), line.data() + line.size(), t).ec != std::errc()) {
        error_ = "an IMU line without t_ns";
        return;
      }
      if (t >= lo && t < hi) latency_ns_.push_back(now - t);
    } else if (line.starts_with(kDropped)) {
      const std::size_t at = line.find(kCount);
      std::uint64_t c = 0;
      if (at != std::string_view::npos) std::from_chars(line.data() + at + kCount.size(), line.data() + line.size(), c);
      dropped_ += c;
    } else {
      last_other_ = std::string(line.substr(0, 200));
    }
  }

  int fd_ = -1;
  std::vector<std::int64_t> latency_ns_;
  std::uint64_t samples_ = 0, dropped_ = 0;
  std::string error_, last_other_;
};

ClientGroup::ClientGroup(const std::string& socket, int n, std::size_t reserve_each, int priority) {
  for (int i = 0; i < n; ++i) clients_.push_back(std::make_unique<StreamClient>(socket, reserve_each));
  for (auto& c : clients_)
    threads_.emplace_back([this, p = c.get(), priority] { p->run(stop_, from_, to_, priority); });
}

ClientGroup::~ClientGroup() { stop(); }

void ClientGroup::set_window(std::int64_t from, std::int64_t to) {
  to_.store(to);
  from_.store(from);
}

void ClientGroup::stop() {
  stop_.store(true);
  for (auto& t : threads_)
    if (t.joinable()) t.join();
}

void ClientGroup::check() const {
  for (std::size_t i = 0; i < clients_.size(); ++i)
    if (!clients_[i]->error().empty())
      throw std::runtime_error(fmt("client %zu of %zu: %s", i + 1, clients_.size(), clients_[i]->error().c_str()));
}

std::uint64_t ClientGroup::samples() const {
  std::uint64_t n = 0;
  for (const auto& c : clients_) n += c->samples();
  return n;
}

std::uint64_t ClientGroup::dropped() const {
  std::uint64_t n = 0;
  for (const auto& c : clients_) n += c->dropped();
  return n;
}

std::vector<std::int64_t> ClientGroup::pooled_latency_ns() const {
  std::vector<std::int64_t> all;
  for (const auto& c : clients_) all.insert(all.end(), c->latency_ns().begin(), c->latency_ns().end());
  std::sort(all.begin(), all.end());
  return all;
}

}  // namespace imufuse::report
