#include "listener_process.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <sstream>
#include <stdexcept>
#include <thread>

namespace imufuse::test {

std::optional<ListenedImu> parse_listened(const std::string& line) {
  std::istringstream in(line);
  std::string tag;
  std::int64_t sec = 0, nanosec = 0;
  ListenedImu m;
  in >> tag >> sec >> nanosec >> m.frame_id;
  for (double& v : m.gyro) in >> v;
  for (double& v : m.accel) in >> v;
  for (double& v : m.gyro_var) in >> v;
  for (double& v : m.accel_var) in >> v;
  in >> m.orientation_cov0;
  if (!in || tag != "imu") return std::nullopt;
  m.stamp_ns = sec * 1'000'000'000 + nanosec;
  return m;
}

ListenerProcess::ListenerProcess(const std::string& binary, const std::vector<std::string>& args) {
  int p[2];
  if (::pipe2(p, O_CLOEXEC) != 0) throw std::runtime_error("pipe");
  pid_ = ::fork();
  if (pid_ < 0) throw std::runtime_error("fork");
  if (pid_ == 0) {
    // A test that aborts (a failed ASSERT in a sanitizer run, a ctest
    // timeout) must not leave this child running into the next test.
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (::getppid() == 1) ::_exit(127);
    ::dup2(p[1], 1);
    ::setenv("CYCLONEDDS_URI", "file://" IMUFUSE_DDS_LOOPBACK_XML, 1);
    std::vector<char*> argv{const_cast<char*>(binary.c_str())};
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    ::execv(binary.c_str(), argv.data());
    ::_exit(127);
  }
  ::close(p[1]);
  fd_ = p[0];
}

ListenerProcess::~ListenerProcess() {
  if (!exited_) {
    ::kill(pid_, SIGKILL);
    ::kill(pid_, SIGCONT);
    ::waitpid(pid_, nullptr, 0);
  }
  ::close(fd_);
}

std::optional<std::string> ListenerProcess::line(std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    if (const auto nl = buf_.find('\n'); nl != std::string::npos) {
      std::string l = buf_.substr(0, nl);
      buf_.erase(0, nl + 1);
      return l;
    }
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) return std::nullopt;
    pollfd pfd{fd_, POLLIN, 0};
    if (::poll(&pfd, 1, static_cast<int>(left.count())) <= 0) continue;
    char chunk[4096];
    const ssize_t n = ::read(fd_, chunk, sizeof chunk);
    if (n <= 0) return std::nullopt;  // it ended
    buf_.append(chunk, static_cast<std::size_t>(n));
  }
}

void ListenerProcess::signal(int sig) const { ::kill(pid_, sig); }

int ListenerProcess::wait(std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!exited_) {
    if (::waitpid(pid_, &status_, WNOHANG) == pid_) {
      exited_ = true;
      break;
    }
    if (std::chrono::steady_clock::now() > deadline) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, &status_, 0);
      exited_ = true;
      return -1;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return WIFEXITED(status_) ? WEXITSTATUS(status_) : -1;
}

}  // namespace imufuse::test
