#include "device_clock.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <random>
#include <vector>

using imufuse::daemon::DeviceClock;

namespace {

// A device sampling at 200 Hz on a clock `ppm` off the host's, its frames
// arriving after a latency drawn by `latency(rng)`. Records, per sample, the
// mapped stamp and the true sampling instant on the host's clock.
struct Mapped {
  std::vector<std::int64_t> stamp, truth, arrival;
};

template <class Latency>
Mapped simulate(double ppm, int samples, std::uint32_t first_us, Latency latency, std::uint64_t seed = 1) {
  std::mt19937_64 rng(seed);
  DeviceClock clock;
  Mapped r;
  const std::int64_t host0 = 1'000'000'000'000;  // an arbitrary CLOCK_MONOTONIC origin
  for (int k = 0; k < samples; ++k) {
    const std::int64_t device_ns = static_cast<std::int64_t>(k) * 5'000'000;
    const auto t_us = static_cast<std::uint32_t>(first_us + static_cast<std::uint64_t>(device_ns / 1000));
    const std::int64_t truth = host0 + static_cast<std::int64_t>(static_cast<double>(device_ns) * (1 + ppm * 1e-6));
    const std::int64_t arrival = truth + latency(rng);
    r.stamp.push_back(clock.map(t_us, arrival));
    r.truth.push_back(truth);
    r.arrival.push_back(arrival);
  }
  return r;
}

// A USB serial adapter: mostly a fraction of a millisecond, the latency
// timer's 16 ms now and then.
std::int64_t usb_latency(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0, 1);
  const double x = u(rng);
  if (x < 0.05) return static_cast<std::int64_t>(16e6 * u(rng));
  return 150'000 + static_cast<std::int64_t>(850'000 * u(rng));
}

}  // namespace

TEST(DeviceClock, StampsFollowTheDevicesSamplingNotTheLinksBursts) {
  const Mapped r = simulate(30, 20000, 12345, usb_latency);
  // After the first seconds, each stamp is within 0.2 ms of the instant the
  // device sampled, where the arrival times are off by up to 16 ms.
  std::int64_t worst = 0, worst_arrival = 0;
  for (std::size_t k = 400; k < r.stamp.size(); ++k) {
    worst = std::max(worst, std::abs(r.stamp[k] - r.truth[k] - 150'000));
    worst_arrival = std::max(worst_arrival, r.arrival[k] - r.truth[k]);
  }
  EXPECT_LT(worst, 200'000);
  EXPECT_GT(worst_arrival, 10'000'000) << "the simulated link does burst";
  // Consecutive stamps 5 ms apart: nearly all to within the envelope's rise
  // in one sample (1 us), the rest to within what it can have risen before
  // a frame with the link's least latency pulls it down again.
  std::size_t close = 0;
  for (std::size_t k = 401; k < r.stamp.size(); ++k) {
    const std::int64_t gap = r.stamp[k] - r.stamp[k - 1];
    ASSERT_GE(gap, 5'000'000 - 250'000) << k;
    ASSERT_LE(gap, 5'000'000 + 250'000) << k;
    close += std::abs(gap - 5'000'000) <= 1'200;
  }
  EXPECT_GE(close, (r.stamp.size() - 401) * 95 / 100);
}

TEST(DeviceClock, AStampIsNeverAfterItsArrivalAndNeverGoesBack) {
  for (double ppm : {-150.0, -50.0, 0.0, 50.0, 150.0}) {
    const Mapped r = simulate(ppm, 20000, 0, usb_latency, 7);
    for (std::size_t k = 0; k < r.stamp.size(); ++k) {
      ASSERT_LE(r.stamp[k], r.arrival[k]) << ppm << " ppm, sample " << k;
      if (k > 0) {
        ASSERT_GT(r.stamp[k], r.stamp[k - 1]) << ppm << " ppm, sample " << k;
      }
    }
    // And it keeps up with a clock this far off: 100 s later still within 1 ms.
    EXPECT_LT(std::abs(r.stamp.back() - r.truth.back()), 1'000'000) << ppm << " ppm";
  }
}

TEST(DeviceClock, TheDevicesMicrosecondClockWrapsUnseen) {
  // 2^32 us is 71.6 min; start 10 s before the wrap and run 20 s past it.
  const std::uint32_t first = 0xFFFFFFFFU - 10'000'000U;
  const Mapped r = simulate(0, 6000, first, [](std::mt19937_64&) { return std::int64_t{300'000}; });
  for (std::size_t k = 1; k < r.stamp.size(); ++k) ASSERT_EQ(r.stamp[k] - r.stamp[k - 1], 5'000'000) << k;
}

TEST(DeviceClock, AStartAgainTakesTheNewClockFromItsFirstFrame) {
  DeviceClock c;
  c.map(1'000'000, 50'000'000'000);
  c.map(1'005'000, 50'005'000'000);
  // Reset: its clock is at 0 again, 2 s of host time later.
  c.restart();
  EXPECT_EQ(c.map(0, 52'000'300'000), 52'000'300'000);
  EXPECT_EQ(c.map(5000, 52'005'300'000), 52'005'300'000);
  // Unannounced, a stamp far before the last is taken the same way, and counted.
  EXPECT_EQ(c.map(100, 53'000'000'000), 53'000'000'000);
  EXPECT_EQ(c.steps(), 1U);
}

TEST(DeviceClock, AClockFarSlowerThanACrystalIsSteppedForwardAndCounted) {
  // 1 % slow (an RC oscillator): the envelope cannot rise that fast, the
  // lag passes 100 ms, and after 2 s of that the estimate is taken again.
  const Mapped r = simulate(10000, 4000, 0, [](std::mt19937_64&) { return std::int64_t{200'000}; });
  DeviceClock c;
  std::uint64_t steps = 0;
  for (std::size_t k = 0; k < r.stamp.size(); ++k) {
    c.map(static_cast<std::uint32_t>(k * 5000), r.arrival[k]);
    steps = c.steps();
  }
  EXPECT_GE(steps, 1U);
  for (std::size_t k = 1; k < r.stamp.size(); ++k) ASSERT_GT(r.stamp[k], r.stamp[k - 1]);
  for (std::size_t k = 0; k < r.stamp.size(); ++k) ASSERT_LE(r.arrival[k] - r.stamp[k], 200'000'000) << k;
}
