// The daemon's real-time cycle on the simulated source: it runs at the rate,
// hands samples off in order, takes retunes through its command queue, and
// allocates nothing once running.
#include <gtest/gtest.h>

#include <sched.h>

#include <thread>

#include "acquisition_loop.hpp"
#include "alloc_counter.hpp"
#include "daemon_config.hpp"
#include "imufuse/drivers/monotonic_clock.hpp"
#include "sim_source.hpp"

using namespace imufuse;
using namespace std::chrono_literals;

namespace {

struct Fixture {
  config::DaemonConfig config = config::simulated_default();
  std::unique_ptr<daemon::SimSource> source;
  fusion::Pipeline pipeline;
  std::atomic<int> wakes{0};

  Fixture() {
    config.realtime.priority = 0;  // a unit test needs no SCHED_FIFO
    config.realtime.lock_memory = false;
    config.rate_hz = 500;
    source = std::make_unique<daemon::SimSource>(config);
    source->start();
    EXPECT_EQ(pipeline.configure(config::to_pipeline_config(config)), fusion::PipelineError::None);
  }
  static void wake(void* self) { static_cast<Fixture*>(self)->wakes.fetch_add(1, std::memory_order_relaxed); }
};

// SimSource, noting what the loop tells it about its scheduling.
class PriorityNotingSource final : public daemon::AcquisitionSource {
 public:
  explicit PriorityNotingSource(daemon::AcquisitionSource& inner) : inner_(inner) {}
  void start() override { inner_.start(); }
  bool read(fusion::ArraySample& out, std::int64_t& s, std::int64_t& e) override { return inner_.read(out, s, e); }
  void follow_acquisition_priority(int priority) override {
    followed.fetch_add(1);
    priority_ = priority;
    policy_ = sched_getscheduler(0);
  }
  const std::vector<daemon::SensorInfo>& sensors() const override { return inner_.sensors(); }
  drivers::MpuCounters counters(int i) const override { return inner_.counters(i); }
  const char* name() const override { return "noting"; }
  std::atomic<int> followed{0};
  int priority_ = -1, policy_ = -1;

 private:
  daemon::AcquisitionSource& inner_;
};

}  // namespace

TEST(AcquisitionLoop, TellsTheSourceThePriorityOnlyWhenItGotSchedFifo) {
  Fixture f;
  {
    PriorityNotingSource noting(*f.source);
    daemon::AcquisitionLoop loop(noting, f.pipeline, f.config.rate_hz, f.config.realtime, &Fixture::wake, &f);
    loop.start();  // returns once the thread is set up
    loop.stop();
    EXPECT_FALSE(loop.realtime_scheduling());
    EXPECT_EQ(noting.followed.load(), 0) << "priority 0 is normal scheduling: no helper thread may be raised";
  }
  f.config.realtime.priority = 3;
  PriorityNotingSource noting(*f.source);
  daemon::AcquisitionLoop loop(noting, f.pipeline, f.config.rate_hz, f.config.realtime, &Fixture::wake, &f);
  loop.start();
  loop.stop();
  if (!loop.realtime_scheduling()) {
    EXPECT_EQ(noting.followed.load(), 0);
    GTEST_SKIP() << "SCHED_FIFO not permitted here; checked only that a refused thread raises nobody";
  }
  EXPECT_EQ(noting.followed.load(), 1);
  EXPECT_EQ(noting.priority_, 3);
  EXPECT_EQ(noting.policy_, SCHED_FIFO) << "called from the acquisition thread, after it was raised";
}

TEST(AcquisitionLoop, CycleDoesNotAllocateOnceRunning) {
  Fixture f;
  daemon::AcquisitionLoop loop(*f.source, f.pipeline, f.config.rate_hz, f.config.realtime, &Fixture::wake, &f);
  loop.start();
  daemon::OutputSample s;
  // Warm up: the thread exists, the first cycles ran.
  while (loop.stats().cycles.load() < 20) std::this_thread::sleep_for(1ms);
  const auto before = imufuse::test::allocation_count();
  const auto cycles_before = loop.stats().cycles.load();
  std::this_thread::sleep_for(300ms);  // ~150 cycles; this thread only sleeps
  const auto after = imufuse::test::allocation_count();
  const auto cycles = loop.stats().cycles.load() - cycles_before;
  loop.stop();
  EXPECT_GT(cycles, 100u);
  EXPECT_EQ(after, before) << "allocations during " << cycles << " cycles";
}

TEST(AcquisitionLoop, HandsOffInOrderAtTheRateAndTakesRetunes) {
  Fixture f;
  daemon::AcquisitionLoop loop(*f.source, f.pipeline, f.config.rate_hz, f.config.realtime, &Fixture::wake, &f);
  loop.start();
  std::this_thread::sleep_for(400ms);
  ASSERT_TRUE(loop.post({fusion::SensorType::Gyro, {fusion::FilterTuning::By::Bandwidth, 3.0}}));
  std::this_thread::sleep_for(100ms);
  loop.stop();
  daemon::OutputSample s;
  std::uint64_t n = 0, last = 0;
  std::int64_t first_t = 0, last_t = 0;
  while (loop.pop(s)) {
    if (n) {
      EXPECT_EQ(s.fused.seq, last + 1);
    } else {
      first_t = s.fused.t_ns;
    }
    last = s.fused.seq;
    last_t = s.fused.t_ns;
    EXPECT_LE(s.read_start_ns, s.read_end_ns);
    EXPECT_LE(s.read_end_ns, s.queued_ns);
    ++n;
  }
  // Cycles plus counted overruns keep the 500 Hz schedule, however loaded the
  // machine (this test runs without SCHED_FIFO).
  const double slots = static_cast<double>(n - 1 + loop.stats().overruns.load());
  EXPECT_NEAR(slots / (static_cast<double>(last_t - first_t) * 1e-9), 500, 25);
  EXPECT_EQ(static_cast<int>(n), f.wakes.load());
  EXPECT_EQ(loop.stats().read_failures.load(), 0u);
  EXPECT_DOUBLE_EQ(f.pipeline.bandwidth_hz(0), 3.0);  // the retune reached the cycle
  EXPECT_DOUBLE_EQ(f.pipeline.bandwidth_hz(3), 10.0);
  const auto j = loop.stats().jitter.summary();
  EXPECT_EQ(j.count, loop.stats().cycles.load());
  EXPECT_LE(j.p50_ns, j.p99_ns);
  EXPECT_LE(j.p99_ns, j.max_ns);
  // The run is far shorter than 8 s, the least the recent window holds: the
  // same cycles went into it.
  const auto recent =
      loop.stats().recent_jitter.summary(static_cast<std::int64_t>(imufuse::drivers::monotonic_ns())).counts;
  EXPECT_EQ(recent.count, j.count);
  EXPECT_EQ(recent.max_ns, j.max_ns);
}

TEST(JitterHistogram, PercentilesAtBinResolution) {
  daemon::JitterHistogram h;
  for (int i = 0; i < 98; ++i) h.add(10'500);   // 10.5 us
  h.add(-400'000);                              // early counts by magnitude
  h.add(5'000'000);                             // one 5 ms outlier
  auto s = h.summary();
  EXPECT_EQ(s.count, 100u);
  EXPECT_EQ(s.p50_ns, 11'000);     // upper edge of the 10 us bin
  EXPECT_EQ(s.p99_ns, 401'000);
  EXPECT_EQ(s.max_ns, 5'000'000);
}
