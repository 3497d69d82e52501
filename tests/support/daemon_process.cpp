#include "daemon_process.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <thread>

namespace imufuse::test {

namespace {

bool try_connect(const std::string& path) {
  int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_un a{};
  a.sun_family = AF_UNIX;
  std::strncpy(a.sun_path, path.c_str(), sizeof a.sun_path - 1);
  const bool ok = ::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
  ::close(fd);
  return ok;
}

}  // namespace

DaemonProcess::DaemonProcess(const std::string& binary, std::vector<std::string> args, const std::string& dir,
                             std::map<std::string, std::string> env, bool add_paths, bool wait_for_socket,
                             bool allow_root)
    : socket_(dir + "/imufused.sock"), mirror_(dir + "/iio"), log_path_(dir + "/imufused.log") {
  if (add_paths) {
    args.insert(args.end(), {"--socket", socket_, "--mirror", mirror_});
  }
  // As root without it, imufused would become the user `imufuse`, or refuse
  // where there is none (issue 12). Also through a launcher (taskset,
  // systemd-socket-activate): the options at the end are imufused's.
  const auto is_imufused = [](const std::string& a) { return std::filesystem::path(a).filename() == "imufused"; };
  if (allow_root && ::geteuid() == 0 && (is_imufused(binary) || std::any_of(args.begin(), args.end(), is_imufused)) &&
      std::find(args.begin(), args.end(), "--allow-root") == args.end())
    args.push_back("--allow-root");
  std::vector<std::string> argv_s{binary};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  pid_ = ::fork();
  if (pid_ < 0) throw std::runtime_error("fork failed");
  if (pid_ == 0) {
    // A test that aborts (a failed ASSERT in a sanitizer run, a ctest
    // timeout) must not leave this child running into the next test.
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (::getppid() == 1) ::_exit(127);
    int log = ::open(log_path_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(log, 2);
    ::dup2(log, 1);
    for (const auto& [k, v] : env) ::setenv(k.c_str(), v.c_str(), 1);
    std::vector<char*> argv;
    for (auto& a : argv_s) argv.push_back(a.data());
    argv.push_back(nullptr);
    ::execv(argv[0], argv.data());
    _exit(127);
  }
  if (!wait_for_socket) return;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (std::chrono::steady_clock::now() < deadline) {
    if (try_connect(socket_)) return;
    int status = 0;
    if (::waitpid(pid_, &status, WNOHANG) == pid_) {
      exited_ = true;
      throw std::runtime_error("imufused exited at start-up: " + log());
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  // No destructor runs for a throwing constructor: end the child here.
  ::kill(pid_, SIGKILL);
  ::waitpid(pid_, nullptr, 0);
  exited_ = true;
  throw std::runtime_error("imufused did not open its socket: " + log());
}

DaemonProcess::~DaemonProcess() {
  if (!exited_ && pid_ > 0) {
    ::kill(pid_, SIGKILL);
    ::waitpid(pid_, nullptr, 0);
  }
}

void DaemonProcess::signal(int sig) const { ::kill(pid_, sig); }

std::optional<int> DaemonProcess::wait(std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    int status = 0;
    if (::waitpid(pid_, &status, WNOHANG) == pid_) {
      exited_ = true;
      return WIFEXITED(status) ? WEXITSTATUS(status) : -WTERMSIG(status);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return std::nullopt;
}

std::string DaemonProcess::log() const {
  std::ifstream in(log_path_);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

TestClient::TestClient(const std::string& path) {
  fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_un a{};
  a.sun_family = AF_UNIX;
  std::strncpy(a.sun_path, path.c_str(), sizeof a.sun_path - 1);
  if (::connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0)
    throw std::runtime_error("connect " + path + ": " + std::strerror(errno));
}

TestClient::~TestClient() {
  if (fd_ >= 0) ::close(fd_);
}

void TestClient::send(const std::string& text) {
  std::size_t off = 0;
  while (off < text.size()) {
    ssize_t n = ::send(fd_, text.data() + off, text.size() - off, MSG_NOSIGNAL);
    if (n <= 0) return;
    off += static_cast<std::size_t>(n);
  }
}

bool TestClient::fill(std::chrono::steady_clock::time_point deadline) {
  if (eof_) return false;
  const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
  if (left.count() <= 0) return false;
  pollfd p{fd_, POLLIN, 0};
  if (::poll(&p, 1, static_cast<int>(left.count())) <= 0) return false;
  char b[65536];
  ssize_t n = ::recv(fd_, b, sizeof b, 0);
  if (n <= 0) {
    eof_ = true;
    return false;
  }
  buf_.append(b, static_cast<std::size_t>(n));
  return true;
}

std::optional<std::string> TestClient::line(std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    auto nl = buf_.find('\n');
    if (nl != std::string::npos) {
      std::string l = buf_.substr(0, nl);
      buf_.erase(0, nl + 1);
      return l;
    }
    if (!fill(deadline)) return std::nullopt;
  }
}

std::optional<std::string> TestClient::line_of(const std::string& cls, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  const std::string tag = "\"class\":\"" + cls + "\"";
  while (std::chrono::steady_clock::now() < deadline) {
    auto l = line(std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now()));
    if (!l) return std::nullopt;
    if (l->find(tag) != std::string::npos) return l;
  }
  return std::nullopt;
}

std::string TestClient::bytes(std::size_t n, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (buf_.size() < n && fill(deadline)) {
  }
  std::string out = buf_.substr(0, std::min(n, buf_.size()));
  buf_.erase(0, out.size());
  return out;
}

bool TestClient::closed_by_peer(std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!eof_ && std::chrono::steady_clock::now() < deadline) {
    if (!fill(deadline)) continue;
    buf_.clear();
  }
  return eof_;
}

}  // namespace imufuse::test
