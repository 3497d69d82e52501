// The daemon's signals, one rule for the Daemon and its Standby: SIGHUP
// calls on_reload and keeps listening; SIGTERM or SIGINT calls on_stop with
// the signal, once. Lives as long as its owner, which outlives the loop.
#pragma once

#include <utility>  // before Asio: Boost 1.74 uses std::exchange without it under C++20
#include <boost/asio/signal_set.hpp>
#include <csignal>
#include <functional>

namespace imufuse::daemon {

class SignalWatch {
 public:
  SignalWatch(boost::asio::signal_set& set, std::function<void()> on_reload, std::function<void(int)> on_stop)
      : set_(set), on_reload_(std::move(on_reload)), on_stop_(std::move(on_stop)) {
    set_.add(SIGTERM);
    set_.add(SIGINT);
    set_.add(SIGHUP);
    arm();
  }

 private:
  void arm() {
    set_.async_wait([this](const boost::system::error_code& ec, int sig) {
      if (ec) return;
      if (sig != SIGHUP) {
        on_stop_(sig);
        return;
      }
      on_reload_();
      arm();
    });
  }

  boost::asio::signal_set& set_;
  std::function<void()> on_reload_;
  std::function<void(int)> on_stop_;
};

}  // namespace imufuse::daemon
