#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "imufuse/fusion/steady_state_filter.hpp"

using namespace imufuse::fusion;

namespace {

// Iterates the scalar Riccati recursion of x' = w, z = x + v to its fixed point.
double riccati_gain(double q, double r) {
  double p = 1e6;
  for (int k = 0; k < 100000; ++k) {
    double prior = p + q;
    double next = prior * r / (prior + r);
    if (std::abs(next - p) <= 1e-16 * next) break;
    p = next;
  }
  double prior = p + q;
  return prior / (prior + r);
}

}  // namespace

TEST(SteadyStateFilter, ExactGainIsTheRiccatiFixedPoint) {
  for (double q : {1e-6, 1e-3, 0.1, 10.0})
    for (double r : {1e-4, 1.0, 50.0}) {
      const double fs = 200;
      // q here is per step: Q = q * fs.
      EXPECT_NEAR(steady_state_gain(q * fs, r, fs, Discretization::Exact), riccati_gain(q, r), 1e-10)
          << "q=" << q << " r=" << r;
    }
}

TEST(SteadyStateFilter, PaperAndExactAgreeAsKcTsGoesToZero) {
  const double fs = 1000, r = 1e-4;
  double previous = 1e9;
  for (double bw : {50.0, 10.0, 2.0, 0.4, 0.08}) {
    const double q = bandwidth_to_process_noise(bw, r, fs);
    const double ke = steady_state_gain(q, r, fs, Discretization::Exact);
    const double kp = steady_state_gain(q, r, fs, Discretization::Paper);
    const double rel = std::abs(ke - kp) / ke;
    EXPECT_LT(rel, previous) << "bw=" << bw;  // shrinks with Kc*Ts
    previous = rel;
  }
  EXPECT_LT(previous, 1e-3);
  // Both tend to Kc * Ts = 2 pi BW / fs.
  const double bw = 0.08;
  const double q = bandwidth_to_process_noise(bw, r, fs);
  EXPECT_NEAR(steady_state_gain(q, r, fs, Discretization::Exact) / (2 * std::numbers::pi * bw / fs),
              1.0, 1e-3);
}

TEST(SteadyStateFilter, BandwidthAndProcessNoiseRoundTrip) {
  const double fs = 200, r = 3.2e-6;
  for (double bw : {0.5, 5.0, 20.0, 60.0}) {
    const double q = bandwidth_to_process_noise(bw, r, fs);
    EXPECT_NEAR(process_noise_to_bandwidth(q, r, fs), bw, 1e-12 * bw);
  }
}

TEST(SteadyStateFilter, PaperTable4ProcessNoiseFromBandwidth) {
  // The paper's Table 4: with the z-gyro ARWs of Table 1 (deg/sqrt(s)) fused,
  // BW = 5 Hz is Q = 0.0259 deg^2/s^3 and BW = 60 Hz is 3.7318.
  const double n[4] = {0.0126, 0.0087, 0.0100, 0.0108};
  double info = 0;
  for (double v : n) info += 1 / (v * v);
  const double fs = 200, r_t = fs / info;  // per-sample variance, deg^2/s^2
  EXPECT_NEAR(bandwidth_to_process_noise(5, r_t, fs), 0.0259, 0.00005);
  EXPECT_NEAR(bandwidth_to_process_noise(60, r_t, fs), 3.7318, 0.0005);
}

TEST(SteadyStateFilter, OutputIsThePosteriorWithoutDelay) {
  SteadyStateFilter f;
  ASSERT_TRUE(f.configure({FilterTuning::By::Bandwidth, 10}, Discretization::Exact, 200));
  f.set_measurement_variance(1e-4);
  const double k = f.gain();
  ASSERT_GT(k, 0);
  ASSERT_LT(k, 1);
  EXPECT_EQ(f.update(0.0), 0.0);  // first sample initialises
  // Step: the posterior already moves on the sample of the step.
  double x = 0;
  for (int i = 1; i <= 5; ++i) {
    x = f.update(1.0);
    EXPECT_NEAR(x, 1 - std::pow(1 - k, i), 1e-15);
  }
}

TEST(SteadyStateFilter, TunedQuantityStaysWhenRtChanges) {
  const double fs = 200;
  SteadyStateFilter by_bw;
  ASSERT_TRUE(by_bw.configure({FilterTuning::By::Bandwidth, 10}, Discretization::Exact, fs));
  by_bw.set_measurement_variance(1e-4);
  const double k1 = by_bw.gain();
  const double q1 = by_bw.process_noise();
  by_bw.set_measurement_variance(4e-4);  // a sensor dropped out
  EXPECT_DOUBLE_EQ(by_bw.bandwidth_hz(), 10);
  EXPECT_NEAR(by_bw.process_noise(), 4 * q1, 1e-12 * q1);
  // With the bandwidth fixed the gain depends on BW * Ts only.
  EXPECT_NEAR(by_bw.gain(), k1, 1e-14);

  SteadyStateFilter by_q;
  ASSERT_TRUE(by_q.configure({FilterTuning::By::ProcessNoise, q1}, Discretization::Exact, fs));
  by_q.set_measurement_variance(1e-4);
  EXPECT_NEAR(by_q.bandwidth_hz(), 10, 1e-9);
  by_q.set_measurement_variance(4e-4);
  EXPECT_DOUBLE_EQ(by_q.process_noise(), q1);
  EXPECT_NEAR(by_q.bandwidth_hz(), 5, 1e-9);  // BW ~ sqrt(Q / R_T)
  EXPECT_LT(by_q.gain(), k1);
}

TEST(SteadyStateFilter, RetuneKeepsTheState) {
  SteadyStateFilter f;
  ASSERT_TRUE(f.configure({FilterTuning::By::Bandwidth, 5}, Discretization::Exact, 200));
  f.set_measurement_variance(1e-4);
  for (int i = 0; i < 100; ++i) f.update(2.5);
  const double before = f.state();
  ASSERT_TRUE(f.retune({FilterTuning::By::Bandwidth, 20}));
  EXPECT_EQ(f.state(), before);
  EXPECT_DOUBLE_EQ(f.bandwidth_hz(), 20);
  EXPECT_FALSE(f.retune({FilterTuning::By::Bandwidth, -1}));
  EXPECT_DOUBLE_EQ(f.bandwidth_hz(), 20);
}

TEST(SteadyStateFilter, RejectsBadTuning) {
  SteadyStateFilter f;
  EXPECT_FALSE(f.configure({FilterTuning::By::Bandwidth, 0}, Discretization::Exact, 200));
  EXPECT_FALSE(f.configure({FilterTuning::By::Bandwidth, 100}, Discretization::Exact, 200));
  EXPECT_FALSE(f.configure({FilterTuning::By::ProcessNoise, -1}, Discretization::Exact, 200));
  EXPECT_FALSE(f.configure({FilterTuning::By::Bandwidth, NAN}, Discretization::Exact, 200));
  EXPECT_FALSE(f.configure({FilterTuning::By::Bandwidth, 10}, Discretization::Exact, 0));
  EXPECT_TRUE(f.configure({FilterTuning::By::None, 0}, Discretization::Exact, 200));
  f.set_measurement_variance(1.0);
  EXPECT_EQ(f.gain(), 1.0);
}

// The variance the filter reports is the error it really makes when the
// world is its model: a random walk of Q seen through white noise r. Both
// discretizations, at a gain near the paper's and a fast one.
TEST(SteadyStateFilter, PosteriorVarianceIsTheErrorVarianceOnItsOwnModel) {
  const double fs = 200, r = 4e-4;
  for (Discretization d : {Discretization::Exact, Discretization::Paper}) {
    for (double bw : {1.0, 20.0}) {
      SteadyStateFilter f;
      ASSERT_TRUE(f.configure({FilterTuning::By::Bandwidth, bw}, d, fs));
      f.set_measurement_variance(r);
      const double q = f.process_noise() / fs;
      std::mt19937_64 rng(7);
      std::normal_distribution<double> walk(0, std::sqrt(q)), noise(0, std::sqrt(r));
      double x = 0, sum2 = 0;
      const int settle = 20000, n = 400000;
      for (int k = 0; k < settle + n; ++k) {
        x += walk(rng);
        const double e = f.update(x + noise(rng)) - x;
        if (k >= settle) sum2 += e * e;
      }
      const double measured = sum2 / n;
      // 400 000 correlated errors: a few per cent of sampling spread.
      EXPECT_NEAR(measured / f.posterior_variance(), 1.0, 0.05)
          << (d == Discretization::Exact ? "exact" : "paper") << " " << bw << " Hz";
      EXPECT_LT(f.posterior_variance(), r);  // filtering helps
      if (d == Discretization::Exact) {
        EXPECT_NEAR(f.posterior_variance(), f.gain() * r, 1e-12 * r);
      }
    }
  }
}

TEST(SteadyStateFilter, PassThroughVarianceIsTheMeasurementsAndUnsetIsNaN) {
  SteadyStateFilter f;
  ASSERT_TRUE(f.configure({FilterTuning::By::None, 0}, Discretization::Exact, 200));
  EXPECT_TRUE(std::isnan(f.posterior_variance()));
  f.set_measurement_variance(2.5e-3);
  EXPECT_DOUBLE_EQ(f.posterior_variance(), 2.5e-3);
}
