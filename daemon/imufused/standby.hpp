// What imufused does, when started with --standby-on-error, if it cannot
// start (a config error, a missing GPIO chip or adapter): instead of exiting
// into a failed unit, which a socket-activated service would be restarted
// into until systemd's start limit fails the socket too, it stays up without
// sensors. It tells systemd READY with the reason as STATUS, keeps the
// watchdog fed, and answers every client on the socket with the VERSION
// greeting and then, for every command but `version`, an ERROR that names the
// config key and the fix. SIGHUP re-executes the daemon in place (same pid,
// same activated socket), which reads the config again: the reload a user
// runs once the board is configured. SIGTERM and SIGINT end it with status 0.
//
// The third user of Asio beside the daemon and its server: a stand-in for
// the Daemon object, with the same Server and sessions.
#pragma once

#include <utility>  // before Asio: Boost 1.74 uses std::exchange without it under C++20
#include <boost/asio.hpp>
#include <memory>
#include <string>
#include <vector>

#include "daemon_config.hpp"
#include "notifier.hpp"
#include "server.hpp"
#include "session_host.hpp"

namespace imufuse::daemon {

struct StandbyOptions {
  std::string reason;           // the start-up error, as logged
  config::SocketConfig socket;  // the config's, or the defaults when it did not parse
  int activated_fd = -1;        // systemd's socket (activation_socket()), or -1
  int sensors = 0;              // configured, for VERSION (0 when unknown)
  std::vector<std::string> argv;  // what SIGHUP re-executes
};

class Standby final : public SessionHost {
 public:
  // Throws std::runtime_error when the socket cannot be had (as the daemon would).
  explicit Standby(StandbyOptions options);
  ~Standby() override;

  // Runs until SIGTERM/SIGINT (returns 0). On SIGHUP it does not return
  // unless re-executing failed, which it logs and stays in standby.
  int run();

  // The message clients get: the reason and what to do about it.
  const std::string& message() const { return message_; }

  // SessionHost
  codec::VersionInfo version() const override;
  codec::StatusReport status() const override { return {}; }
  const OutputSample* latest() const override { return nullptr; }
  std::string apply_set(const codec::SetCommand&) override { return message_; }
  codec::FilterSettings settings() const override { return {}; }
  std::string unavailable() const override { return message_; }

 private:
  void pet_watchdog();
  void reexec();

  StandbyOptions options_;
  std::string message_;
  boost::asio::io_context io_;
  boost::asio::signal_set signals_;
  boost::asio::steady_timer watchdog_timer_;
  Notifier notifier_;
  std::unique_ptr<Server> server_;
};

// The message for a start-up error: what failed, where the config is, and
// the command that applies a fix.
std::string standby_message(const std::string& reason, const std::string& config_path);

}  // namespace imufuse::daemon
