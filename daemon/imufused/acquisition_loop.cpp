#include "acquisition_loop.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/prctl.h>
#include <time.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>

#include "imufuse/drivers/monotonic_clock.hpp"
#include "log.hpp"
#include "thread_policy.hpp"

namespace imufuse::daemon {
namespace {

std::int64_t now_ns() { return static_cast<std::int64_t>(drivers::monotonic_ns()); }

timespec to_timespec(std::int64_t ns) {
  return timespec{static_cast<time_t>(ns / 1000000000LL), static_cast<long>(ns % 1000000000LL)};
}

// Touch the stack the cycle will use now, so no page fault happens later.
void prefault_stack() {
  volatile char buf[64 * 1024];
  for (std::size_t i = 0; i < sizeof buf; i += 4096) buf[i] = 0;
}

}  // namespace

AcquisitionLoop::AcquisitionLoop(AcquisitionSource& source, fusion::Pipeline& pipeline, double rate_hz,
                                 const config::RealtimeConfig& rt, void (*wake)(void*), void* wake_arg)
    : source_(source),
      pipeline_(pipeline),
      period_ns_(static_cast<std::int64_t>(std::llround(1e9 / rate_hz))),
      rt_(rt),
      wake_(wake),
      wake_arg_(wake_arg) {}

AcquisitionLoop::~AcquisitionLoop() { stop(); }

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
// A sanitizer's shadow memory is terabytes of reservation: locking it all is
// neither possible nor wanted in a test build.
constexpr bool kSanitizerBuild = true;
#else
constexpr bool kSanitizerBuild = false;
#endif

void AcquisitionLoop::start() {
  if (rt_.lock_memory && kSanitizerBuild) {
    log_info("realtime.lock_memory: skipped in a sanitizer build");
  } else if (rt_.lock_memory) {
    // Before the thread exists, so its stack is locked too (MCL_FUTURE).
    if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) {
      locked_ = true;
    } else {
      log_warning("realtime.lock_memory: mlockall failed (%s); page faults may add latency",
                  std::strerror(errno));
    }
  }
  stop_ = false;
  pthread_attr_t attr;
  pthread_attr_init(&attr);
  pthread_attr_setstacksize(&attr, kStackBytes);
  const int e = pthread_create(
      &thread_, &attr, [](void* self) -> void* {
        static_cast<AcquisitionLoop*>(self)->run();
        return nullptr;
      },
      this);
  pthread_attr_destroy(&attr);
  if (e != 0) throw std::runtime_error(std::string("cannot start the acquisition thread: ") + std::strerror(e));
  running_ = true;
  set_up_.wait(false);  // the I/O thread's placement depends on what this one got
}

void AcquisitionLoop::stop() {
  if (!running_) return;
  stop_ = true;
  source_.interrupt();
  pthread_join(thread_, nullptr);
  running_ = false;
}

void AcquisitionLoop::setup_thread() {
  pthread_setname_np(pthread_self(), "imufused-rt");
  fifo_ = make_current_thread_fifo(rt_.priority, "realtime.priority", "acquisition");
  if (fifo_) source_.follow_acquisition_priority(rt_.priority);
  // The default CPU is for a real-time pair; without SCHED_FIFO two normal
  // threads on one CPU would only compete, so leave the choice to the kernel.
  const int cpu = rt_.cpu ? *rt_.cpu : fifo_ ? rt_.acquisition_cpu() : -1;
  if (pin_current_thread(cpu, "realtime.cpu", "acquisition")) cpu_ = cpu;
  // Normal threads get 50 us of timer slack; a sample clock wants none.
  prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL);
  prefault_stack();
  set_up_.store(true);
  set_up_.notify_all();
}

void AcquisitionLoop::run() {
  setup_thread();
  OutputSample out;
  fusion::ArraySample& in = out.input;
  std::int64_t next = now_ns() + period_ns_;
  const bool self_paced = source_.paces_itself();
  std::int64_t last_woke = 0;
  while (!stop_.load(std::memory_order_relaxed)) {
    std::int64_t woke;
    if (self_paced) {
      // read() waits for the data-ready edges; jitter is the spread of the
      // sensors' own period as this thread sees it.
      woke = now_ns();
      if (last_woke) {
        const std::int64_t gap = woke - last_woke;
        stats_.jitter.add(gap - period_ns_);
        stats_.recent_jitter.add(gap - period_ns_, woke);
        // A data-ready edge missed while the last cycle ran late.
        if (gap > period_ns_ * 3 / 2)
          stats_.overruns.fetch_add(static_cast<std::uint64_t>((gap + period_ns_ / 2) / period_ns_ - 1),
                                    std::memory_order_relaxed);
      }
      last_woke = woke;
    } else {
      const timespec ts = to_timespec(next);
      while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
      }
      woke = now_ns();
      stats_.jitter.add(woke - next);
      stats_.recent_jitter.add(woke - next, woke);
    }

    TuningCommand cmd;
    while (commands_.pop(cmd)) {
      pipeline_.set_tuning(cmd.type, cmd.tuning);
      source_.retune(cmd.type, cmd.tuning);
    }

    if (!source_.read(in, out.read_start_ns, out.read_end_ns)) {
      stats_.read_failures.fetch_add(1, std::memory_order_relaxed);
    } else {
      pipeline_.process(in, out.fused);
      source_.device_fused(out.fused);
      out.calibrated = pipeline_.calibrated();
      for (int i = 0; i < in.n_sensors; ++i) {
        const fusion::SensorHealth& h = pipeline_.health(i);
        out.health[static_cast<std::size_t>(i)] = {h.state, h.reason, h.counters};
      }
      out.queued_ns = now_ns();
      if (!queue_.push(out)) stats_.queue_full.fetch_add(1, std::memory_order_relaxed);
      stats_.last_cycle_ns.store(out.queued_ns - woke, std::memory_order_relaxed);
      wake_(wake_arg_);
    }
    stats_.cycles.fetch_add(1, std::memory_order_relaxed);

    next += period_ns_;
    const std::int64_t done = now_ns();
    if (!self_paced && done >= next) {
      // Missed deadlines: count them and pick up the schedule, rather than
      // firing a burst of late cycles.
      const std::int64_t missed = (done - next) / period_ns_ + 1;
      stats_.overruns.fetch_add(static_cast<std::uint64_t>(missed), std::memory_order_relaxed);
      next += missed * period_ns_;
    }
  }
}

}  // namespace imufuse::daemon
