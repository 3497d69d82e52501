// The real-time acquisition thread (SPEC §4): every period it reads the
// sensors, runs the pipeline and hands the result to the I/O thread through a
// lock-free single-producer queue. Nothing in the cycle allocates, locks or
// blocks; errors are counters.
#pragma once

#include <atomic>
#include <boost/lockfree/spsc_queue.hpp>
#include <cstdint>
#include <pthread.h>

#include "acquisition_source.hpp"
#include "daemon_config.hpp"
#include "imufuse/fusion/pipeline.hpp"
#include "jitter_histogram.hpp"
#include "recent_histogram.hpp"

namespace imufuse::daemon {

// What status, top and the mirror show of a sensor's health: the pipeline's
// SensorHealth without its per-channel detail (a few bytes a sensor, copied
// with every sample so the I/O thread reads it without a lock).
struct HealthSnapshot {
  fusion::HealthState state = fusion::HealthState::Ok;
  fusion::HealthReason reason = fusion::HealthReason::None;
  fusion::HealthCounters counters{};
};

struct OutputSample {
  fusion::ArraySample input;       // sensor frame, as read (the IIO mirror's raw values)
  fusion::FusedSample fused;
  fusion::ArraySample calibrated;  // what `raw: true` clients get
  std::array<HealthSnapshot, fusion::kMaxSensors> health{};
  std::int64_t read_start_ns = 0;
  std::int64_t read_end_ns = 0;
  std::int64_t queued_ns = 0;      // when the cycle handed it off
};

// A retune sent from the I/O thread to the cycle.
struct TuningCommand {
  fusion::SensorType type = fusion::SensorType::Gyro;
  fusion::FilterTuning tuning{};
};

struct AcquisitionStats {
  std::atomic<std::uint64_t> cycles{0};         // progress: the watchdog watches this
  std::atomic<std::uint64_t> overruns{0};       // deadlines missed
  std::atomic<std::uint64_t> read_failures{0};
  std::atomic<std::uint64_t> queue_full{0};     // samples the I/O thread was too slow for
  std::atomic<std::int64_t> last_cycle_ns{0};   // read + fuse time of the last cycle
  JitterHistogram jitter;         // the daemon's whole life
  RecentHistogram recent_jitter;  // the last 8-10 s
};

class AcquisitionLoop {
 public:
  // Half a second at 1 kHz: ample for an I/O thread that is never that late,
  // and small, because mlockall makes every byte of it resident.
  static constexpr std::size_t kQueueDepth = 512;
  // The cycle's stack: it is locked too, so not the 8 MiB default.
  static constexpr std::size_t kStackBytes = 256 * 1024;

  // `wake` is called in the cycle after each hand-off; it must not block
  // (the daemon writes an eventfd).
  AcquisitionLoop(AcquisitionSource& source, fusion::Pipeline& pipeline, double rate_hz,
                  const config::RealtimeConfig& rt, void (*wake)(void*), void* wake_arg);
  ~AcquisitionLoop();

  void start();
  void stop();

  // I/O thread side.
  bool pop(OutputSample& out) { return queue_.pop(out); }
  bool post(const TuningCommand& c) { return commands_.push(c); }
  const AcquisitionStats& stats() const { return stats_; }
  // What the real-time set-up actually got (for status, the log and the
  // I/O thread's placement); settled when start() returns.
  bool realtime_scheduling() const { return fifo_; }
  bool memory_locked() const { return locked_; }
  int cpu() const { return cpu_; }  // -1: not pinned

 private:
  void run();
  void setup_thread();

  AcquisitionSource& source_;
  fusion::Pipeline& pipeline_;
  std::int64_t period_ns_;
  config::RealtimeConfig rt_;
  void (*wake_)(void*);
  void* wake_arg_;
  boost::lockfree::spsc_queue<OutputSample, boost::lockfree::capacity<kQueueDepth>> queue_;
  boost::lockfree::spsc_queue<TuningCommand, boost::lockfree::capacity<16>> commands_;
  AcquisitionStats stats_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> fifo_{false}, locked_{false};
  std::atomic<int> cpu_{-1};
  std::atomic<bool> set_up_{false};
  pthread_t thread_{};
  bool running_ = false;
};

}  // namespace imufuse::daemon
