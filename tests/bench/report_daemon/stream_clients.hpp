// report_daemon's JSON clients of the daemon: each watches the stream in a
// thread of its own, counts the samples and DROPPED it gets and records
// sample -> client latency (CLOCK_MONOTONIC at recv - t_ns) in a window.
#pragma once

#include <atomic>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <thread>
#include <vector>

namespace imufuse::report {

class StreamClient;  // one client; stream_clients.cpp

// N clients, each in a thread; stopped and joined when this goes away.
class ClientGroup {
 public:
  // Connects n clients to `socket` and starts them watching in JSON; each
  // reserves room for `reserve_each` latencies and runs at SCHED_FIFO
  // `priority` if that is above 0. Throws if a client cannot connect.
  ClientGroup(const std::string& socket, int n, std::size_t reserve_each, int priority);
  ~ClientGroup();
  ClientGroup(const ClientGroup&) = delete;
  ClientGroup& operator=(const ClientGroup&) = delete;

  // Latencies are kept only of the samples whose t_ns is in [from, to)
  // (CLOCK_MONOTONIC ns); none until this is called.
  void set_window(std::int64_t from, std::int64_t to);
  void stop();
  // Throws if a client failed (refused, disconnected, bad line).
  void check() const;
  std::uint64_t samples() const;
  std::uint64_t dropped() const;
  std::vector<std::int64_t> pooled_latency_ns() const;  // sorted
  std::size_t size() const { return clients_.size(); }

 private:
  std::vector<std::unique_ptr<StreamClient>> clients_;
  std::vector<std::thread> threads_;
  std::atomic<bool> stop_{false};
  std::atomic<std::int64_t> from_{std::numeric_limits<std::int64_t>::max()};
  std::atomic<std::int64_t> to_{std::numeric_limits<std::int64_t>::max()};
};

}  // namespace imufuse::report
