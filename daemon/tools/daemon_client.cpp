#include "daemon_client.hpp"

#include <utility>  // before Asio: Boost 1.74 uses std::exchange without it under C++20
#include <boost/asio.hpp>

#include <poll.h>
#include <signal.h>

#include <array>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>

#include "client_messages.hpp"
#include "commands.hpp"

namespace imufuse::tools {

namespace asio = boost::asio;
using Local = asio::local::stream_protocol;
using Clock = std::chrono::steady_clock;

namespace {

volatile std::sig_atomic_t g_stop = 0;
bool g_catching = false;
sigset_t g_wait_mask;  // the signal mask while waiting: the stop signals let through

void on_stop_signal(int) { g_stop = 1; }

ClientError connect_error(const std::string& path, const boost::system::error_code& ec) {
  switch (ec.value()) {
    case ENOENT:
    case ENOTDIR:
      return {"imufused is not running (no socket at " + path + ")", kExitUnavailable};
    case ECONNREFUSED:
      return {"imufused is not running (nothing listens on " + path + ")", kExitUnavailable};
    case EACCES:
    case EPERM:
      return {"permission denied on " + path + " (the socket is open to the daemon's group only)", kExitNoPerm};
    default:
      return {"cannot connect to imufused at " + path + ": " + ec.message(), kExitUnavailable};
  }
}

int remaining_ms(Clock::time_point deadline) {
  if (deadline == Clock::time_point::max()) return -1;
  const auto left = std::chrono::ceil<std::chrono::milliseconds>(deadline - Clock::now()).count();
  return left > 0 ? static_cast<int>(left) : 0;
}

}  // namespace

void catch_stop_signals() {
  if (g_catching) return;
  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0;  // no SA_RESTART: the wait has to return to look at the flag
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  std::signal(SIGPIPE, SIG_IGN);
  sigset_t stop;
  sigemptyset(&stop);
  sigaddset(&stop, SIGINT);
  sigaddset(&stop, SIGTERM);
  // Blocked everywhere but inside ppoll, which unblocks them atomically: a
  // signal that comes between the flag check and the wait is not lost.
  sigprocmask(SIG_BLOCK, &stop, &g_wait_mask);
  sigdelset(&g_wait_mask, SIGINT);
  sigdelset(&g_wait_mask, SIGTERM);
  g_catching = true;
}

bool stop_requested() { return g_stop != 0; }

void add_socket_option(po::options_description& desc, std::string& path) {
  desc.add_options()("socket", po::value(&path)->default_value(IMUFUSE_DEFAULT_SOCKET), "imufused's socket");
}

struct DaemonClient::Impl {
  asio::io_context io;
  Local::socket socket{io};
  codec::FrameSplitter splitter;
  std::array<char, 65536> buf{};
  const char* cmd = "";
  std::string path;
  codec::VersionInfo version;
  int extra_fd = -1;
  bool closed = false;
  std::uint64_t dropped = 0;
};

DaemonClient::DaemonClient(const char* cmd, const std::string& socket_path) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.cmd = cmd;
  m.path = socket_path;
  Local::endpoint ep;
  try {
    ep = Local::endpoint(socket_path);
  } catch (const boost::system::system_error&) {
    throw ClientError("--socket: path too long for a Unix socket: " + socket_path, kExitUsage);
  }
  boost::system::error_code ec;
  m.socket.connect(ep, ec);
  if (ec) throw connect_error(socket_path, ec);

  std::string_view msg;
  switch (next(msg, kReplyTimeoutMs)) {
    case Event::Line:
      break;
    case Event::Timeout:
      throw ClientError("no greeting from imufused at " + socket_path + " within " +
                            std::to_string(kReplyTimeoutMs / 1000) + " s",
                        kExitUnavailable);
    case Event::Stopped:
      throw ClientError("interrupted", 128 + SIGINT);
    default:
      throw ClientError("imufused at " + socket_path + " closed the connection at once", kExitUnavailable);
  }
  if (std::string e = error_message(msg); !e.empty())
    throw ClientError("imufused refused the connection: " + e, kExitUnavailable);
  VersionReply v;
  std::string err;
  if (!parse_version(msg, v, err)) throw ClientError(socket_path + ": " + err, kExitProtocol);
  if (v.proto_major != IMUFUSE_PROTO_MAJOR)
    throw ClientError("imufused at " + socket_path + " speaks protocol " + std::to_string(v.proto_major) +
                          ", this imufuse speaks " + std::to_string(IMUFUSE_PROTO_MAJOR),
                      kExitProtocol);
  m.version = v.info;
}

DaemonClient::~DaemonClient() = default;

const codec::VersionInfo& DaemonClient::version() const { return impl_->version; }
const std::string& DaemonClient::socket_path() const { return impl_->path; }
std::uint64_t DaemonClient::dropped() const { return impl_->dropped; }
void DaemonClient::also_wait_on(int fd) { impl_->extra_fd = fd; }

void DaemonClient::send(std::string_view command) {
  std::string line(command);
  line += '\n';
  boost::system::error_code ec;
  asio::write(impl_->socket, asio::buffer(line), ec);
  if (ec) throw ClientError("lost the connection to imufused (" + impl_->path + "): " + ec.message(), kExitUnavailable);
}

DaemonClient::Event DaemonClient::next(std::string_view& msg, int timeout_ms) {
  Impl& m = *impl_;
  const auto deadline =
      timeout_ms < 0 ? Clock::time_point::max() : Clock::now() + std::chrono::milliseconds(timeout_ms);
  for (;;) {
    switch (m.splitter.next(msg)) {
      case codec::FrameSplitter::Status::Frame: return Event::Frame;
      case codec::FrameSplitter::Status::Line: return Event::Line;
      case codec::FrameSplitter::Status::Error:
        throw ClientError("lost sync with imufused's stream: " + m.splitter.error(), kExitProtocol);
      case codec::FrameSplitter::Status::Incomplete: break;
    }
    if (m.closed) return Event::Closed;
    if (g_stop) return Event::Stopped;

    std::array<pollfd, 2> fds{{{m.socket.native_handle(), POLLIN, 0}, {m.extra_fd, POLLIN, 0}}};
    const int left = remaining_ms(deadline);
    timespec ts{left / 1000, (left % 1000) * 1000000L};
    const int r = ::ppoll(fds.data(), m.extra_fd >= 0 ? 2 : 1, left < 0 ? nullptr : &ts,
                          g_catching ? &g_wait_mask : nullptr);
    if (r < 0) {
      if (errno == EINTR) continue;
      throw ClientError(std::string("waiting for imufused: ") + std::strerror(errno), kExitSoftware);
    }
    if (r == 0) {
      if (left == 0 || Clock::now() >= deadline) return Event::Timeout;
      continue;
    }
    if (fds[1].revents) return Event::Input;
    if (fds[0].revents) {
      boost::system::error_code ec;
      const std::size_t n = m.socket.read_some(asio::buffer(m.buf), ec);
      if (ec) {
        // The stream ends: EOF, or the daemon went away. What was read stays
        // in the splitter and is returned first.
        m.closed = true;
        continue;
      }
      m.splitter.feed(std::string_view(m.buf.data(), n));
    }
  }
}

std::string DaemonClient::request(std::string_view command, std::string_view reply_class, int timeout_ms) {
  // The keyboard is not read while waiting for a reply; without this a key
  // press would make next() return at once, over and over.
  const int extra = std::exchange(impl_->extra_fd, -1);
  struct Restore {
    Impl& m;
    int fd;
    ~Restore() { m.extra_fd = fd; }
  } restore{*impl_, extra};

  send(command);
  const auto deadline = Clock::now() + std::chrono::milliseconds(timeout_ms);
  for (;;) {
    std::string_view msg;
    std::string line;
    switch (next(msg, remaining_ms(deadline))) {
      case Event::Line:
        line = msg;
        break;
      case Event::Frame: {
        const codec::Frame f = codec::decode_frame(msg);
        const auto* j = std::get_if<codec::JsonFrame>(&f);
        if (!j) continue;  // a sample frame of a running binary watch
        line = j->message;
        break;
      }
      case Event::Timeout:
        throw ClientError("no reply from imufused (" + impl_->path + ") within " +
                              std::to_string(timeout_ms / 1000) + " s",
                          kExitUnavailable);
      case Event::Stopped:
        throw ClientError("interrupted", 128 + SIGINT);
      case Event::Input:
        continue;
      case Event::Closed:
        throw ClientError("imufused (" + impl_->path + ") closed the connection", kExitUnavailable);
    }
    const std::string cls = codec::message_class(line);
    // A greeting with rate 0 is a daemon in standby (it could not start):
    // its ERROR says why and what to fix, whatever was asked.
    if (cls == "ERROR" && impl_->version.rate_hz == 0) throw ClientError(error_message(line), kExitUnavailable);
    if (cls == reply_class || cls == "ERROR") return line;
    consume_notice(line);
  }
}

void DaemonClient::watch(const codec::WatchCommand& w) {
  const std::string reply = request(watch_command(w), "WATCH");
  if (std::string e = error_message(reply); !e.empty())
    throw ClientError("imufused refused the stream: " + e, kExitProtocol);
}

bool DaemonClient::consume_notice(std::string_view line) {
  std::uint64_t n = 0;
  if (parse_dropped(line, n)) {
    impl_->dropped += n;
    std::fprintf(stderr, "imufuse %s: imufused dropped %llu samples (this client read too slowly)\n", impl_->cmd,
                 static_cast<unsigned long long>(n));
    return true;
  }
  if (std::string e = error_message(line); !e.empty()) throw ClientError("imufused: " + e, kExitProtocol);
  return false;
}

bool DaemonClient::sample_from_line(std::string_view line, codec::DecodedSample& out) {
  std::string err;
  if (codec::parse_sample_json(line, out, err)) return true;
  if (codec::message_class(line) == "IMU") throw ClientError("bad IMU message: " + err, kExitProtocol);
  consume_notice(line);
  return false;
}

DaemonClient::SampleEvent DaemonClient::next_sample(codec::DecodedSample& out, std::string_view& line,
                                                    int timeout_ms) {
  switch (next(line, timeout_ms)) {
    case Event::Line: return sample_from_line(line, out) ? SampleEvent::Sample : SampleEvent::Message;
    case Event::Frame: throw ClientError("a binary frame in a JSON stream", kExitProtocol);
    case Event::Timeout: return SampleEvent::Timeout;
    case Event::Closed: return SampleEvent::Closed;
    case Event::Stopped: return SampleEvent::Stopped;
    case Event::Input: return SampleEvent::Input;
  }
  return SampleEvent::Closed;
}

}  // namespace imufuse::tools
