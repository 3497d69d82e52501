#include "standby.hpp"

#include <fcntl.h>
#include <systemd/sd-daemon.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <filesystem>

#include "log.hpp"
#include "signal_watch.hpp"

namespace asio = boost::asio;

namespace imufuse::daemon {

std::string standby_message(const std::string& reason, const std::string& config_path) {
  std::string m = "imufused is not reading sensors (standby): ";
  m += reason;
  m += ". Fix it in ";
  m += config_path;
  m += " (imufused.conf(5); imufused --check-config checks it), then run: systemctl reload imufused";
  return m;
}

Standby::Standby(StandbyOptions options)
    : options_(std::move(options)), message_(options_.reason), signals_(io_), watchdog_timer_(io_) {
  server_ = std::make_unique<Server>(io_, *this, options_.socket, options_.activated_fd);
  server_->listen();
}

Standby::~Standby() {
  if (server_) server_->shutdown();
}

codec::VersionInfo Standby::version() const {
  codec::VersionInfo v;
  v.release = IMUFUSE_VERSION;
  v.sensors = options_.sensors;
  return v;  // rate 0: nothing is published
}

void Standby::pet_watchdog() {
  notifier_.watchdog();
  watchdog_timer_.expires_after(notifier_.watchdog_interval() / 2);
  watchdog_timer_.async_wait([this](const boost::system::error_code& ec) {
    if (!ec) pet_watchdog();
  });
}

void Standby::reexec() {
  notifier_.reloading();
  log_info("SIGHUP: starting again with the configuration as it is now");
  // The new image finds systemd's socket where sd_listen_fds() looks: fd 3,
  // inherited, with LISTEN_PID still this pid (exec keeps it).
  if (options_.activated_fd >= 0) {
    if (options_.activated_fd != SD_LISTEN_FDS_START && ::dup2(options_.activated_fd, SD_LISTEN_FDS_START) < 0) {
      log_error("SIGHUP: cannot keep systemd's socket: %s; staying in standby", std::strerror(errno));
      notifier_.reloaded();
      return;
    }
    ::fcntl(SD_LISTEN_FDS_START, F_SETFD, 0);
    ::setenv("LISTEN_PID", std::to_string(::getpid()).c_str(), 1);
    ::setenv("LISTEN_FDS", "1", 1);
  } else if (server_) {
    // Our own socket file: the new image binds it again.
    server_->shutdown();
    server_.reset();
  }
  std::vector<char*> argv;
  for (std::string& a : options_.argv) argv.push_back(a.data());
  argv.push_back(nullptr);
  // The binary's own path, not /proc/self/exe: the process name (comm) is
  // the file name executed, and `pidof imufused` must still find it.
  std::error_code ec;
  const std::string self = std::filesystem::read_symlink("/proc/self/exe", ec).string();
  ::execv(ec ? "/proc/self/exe" : self.c_str(), argv.data());
  log_error("SIGHUP: re-executing imufused failed: %s; staying in standby", std::strerror(errno));
  if (!server_) {
    server_ = std::make_unique<Server>(io_, *this, options_.socket, options_.activated_fd);
    server_->listen();
  }
  notifier_.reloaded();
}

int Standby::run() {
  SignalWatch watch(signals_, [this] { reexec(); }, [this](int sig) {
    log_info("signal %d: stopping (standby)", sig);
    notifier_.stopping();
    watchdog_timer_.cancel();
    if (server_) server_->shutdown();
    io_.stop();
  });
  notifier_.ready("not configured: " + message_);
  if (notifier_.watchdog_interval().count() > 0) pet_watchdog();
  log_warning("standby: %s", message_.c_str());
  io_.run();
  return 0;
}

}  // namespace imufuse::daemon
