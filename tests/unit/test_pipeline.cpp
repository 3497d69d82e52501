#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>

#include "alloc_counter.hpp"
#include "imufuse/fusion/pipeline.hpp"
#include "reference_kf.hpp"

using namespace imufuse::fusion;
using imufuse::test::ReferenceKalmanFilter;

namespace {

constexpr double kFs = 200;

PipelineConfig four_sensor_config() {
  PipelineConfig c;
  c.n_sensors = 4;
  c.rate_hz = kFs;
  const double gyro_n[4] = {1.885e-4, 1.66e-4, 1.85e-4, 1.80e-4};
  const double accel_n[4] = {0.0048, 0.0048, 0.0046, 0.0041};
  for (int i = 0; i < 4; ++i)
    for (int a = 0; a < 3; ++a) {
      c.noise_density[i][a] = gyro_n[i] * (1 + 0.1 * a);
      c.noise_density[i][3 + a] = accel_n[i];
    }
  c.gyro = {FilterTuning::By::Bandwidth, 10};
  c.accel = {FilterTuning::By::Bandwidth, 15};
  return c;
}

// Truth is a random walk around a non-zero level, so relative errors mean something.
struct Generator {
  std::mt19937_64 rng{7};
  std::normal_distribution<double> g;
  std::array<double, kChannels> x{0.5, -0.3, 1.0, 0.2, -0.1, 9.8};

  ArraySample next(const PipelineConfig& c, const std::array<std::array<double, kChannels>, kMaxSensors>* sigma,
                   const std::array<Eigen::MatrixXd, kChannels>* chol = nullptr) {
    ArraySample s;
    s.n_sensors = c.n_sensors;
    for (int ch = 0; ch < kChannels; ++ch) {
      x[ch] += 1e-3 * g(rng);
      Eigen::VectorXd e(c.n_sensors);
      for (int i = 0; i < c.n_sensors; ++i) e(i) = g(rng);
      if (chol) e = (*chol)[ch] * e;
      for (int i = 0; i < c.n_sensors; ++i) {
        double noise = chol ? e(i) : e(i) * (*sigma)[i][ch];
        s.sensor[i].channel(ch) = x[ch] + noise;
        s.sensor[i].valid = kAllChannels;
      }
    }
    return s;
  }
};

std::array<std::array<double, kChannels>, kMaxSensors> per_sample_sigma(const PipelineConfig& c) {
  std::array<std::array<double, kChannels>, kMaxSensors> s{};
  for (int i = 0; i < c.n_sensors; ++i)
    for (int ch = 0; ch < kChannels; ++ch) s[i][ch] = c.noise_density[i][ch] * std::sqrt(c.rate_hz);
  return s;
}

// Per-step process variance the info-form filter uses at bandwidth bw with
// fused variance r_t: Q = (2 pi bw)^2 r_t Ts, q = Q Ts.
double step_q(double bw, double r_t) {
  const double w = 2 * std::numbers::pi * bw;
  return w * w * r_t / (kFs * kFs);
}

void expect_matches_reference(PipelineConfig c, const std::array<Eigen::MatrixXd, kChannels>& r,
                              const std::array<Eigen::MatrixXd, kChannels>* chol) {
  c.gate.adaptive_noise = false;  // the identity holds for one R; adaptation would change it
  Pipeline p;
  ASSERT_EQ(p.configure(c), PipelineError::None);
  std::array<double, kChannels> q{};
  for (int ch = 0; ch < kChannels; ++ch) {
    const Eigen::VectorXd one = Eigen::VectorXd::Ones(c.n_sensors);
    const double r_t = 1.0 / (one.transpose() * r[ch].inverse() * one)(0);
    q[ch] = step_q(ch < 3 ? c.gyro.value : c.accel.value, r_t);
  }
  ReferenceKalmanFilter ref(c.n_sensors, r, q);
  Generator gen;
  const auto sigma = per_sample_sigma(c);
  double worst = 0, worst_variance = 0;
  for (int k = 0; k < 3000; ++k) {
    ArraySample s = gen.next(c, &sigma, chol);
    FusedSample a, b;
    p.process(s, a);
    ref.update(s, b);
    if (k < 500) continue;  // both converged long before this
    for (int ch = 0; ch < kChannels; ++ch) {
      worst = std::max(worst, std::abs(a.channel(ch) - b.channel(ch)) / std::abs(b.channel(ch)));
      // The variance it reports is the full filter's posterior P.
      worst_variance = std::max(worst_variance, std::abs(a.variance[ch] / ref.variance(ch) - 1));
    }
  }
  EXPECT_LE(worst, 1e-9);
  EXPECT_LE(worst_variance, 1e-9);
  char text[32];
  std::snprintf(text, sizeof text, "%.3g", worst);
  ::testing::Test::RecordProperty("worst_relative_difference", text);
}

}  // namespace

TEST(Pipeline, InfoFormEqualsFullKalmanFilterDiagonalR) {
  PipelineConfig c = four_sensor_config();
  std::array<Eigen::MatrixXd, kChannels> r;
  for (int ch = 0; ch < kChannels; ++ch) {
    r[ch] = Eigen::MatrixXd::Zero(4, 4);
    for (int i = 0; i < 4; ++i) r[ch](i, i) = std::pow(c.noise_density[i][ch], 2) * kFs;
  }
  expect_matches_reference(c, r, nullptr);
}

TEST(Pipeline, InfoFormEqualsFullKalmanFilterCorrelatedR) {
  PipelineConfig c = four_sensor_config();
  std::array<Eigen::MatrixXd, kChannels> r, chol;
  for (int ch = 0; ch < kChannels; ++ch) {
    Eigen::MatrixXd cov(4, 4);
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j)
        cov(i, j) = (i == j ? 1.0 : 0.3 + 0.05 * (i + j)) * c.noise_density[i][ch] * c.noise_density[j][ch];
    c.full_covariance[ch] = true;
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j) c.covariance[ch][i * 4 + j] = cov(i, j);
    r[ch] = cov * kFs;
    chol[ch] = r[ch].llt().matrixL();
  }
  expect_matches_reference(c, r, &chol);
}

TEST(Pipeline, ProcessDoesNotAllocateAfterWarmUp) {
  PipelineConfig c = four_sensor_config();
  c.lever_arm = true;
  c.gate.outlier_sigma = 6;
  for (int ch = 0; ch < kChannels; ++ch) {  // full R: exercises the LDLT path too
    c.full_covariance[ch] = true;
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j)
        c.covariance[ch][i * 4 + j] = (i == j ? 1.0 : 0.2) * c.noise_density[i][ch] * c.noise_density[j][ch];
  }
  Pipeline p;
  ASSERT_EQ(p.configure(c), PipelineError::None);
  Generator gen;
  const auto sigma = per_sample_sigma(c);
  std::vector<ArraySample> samples;
  for (int k = 0; k < 2000; ++k) {
    samples.push_back(gen.next(c, &sigma));
    if (k % 7 == 0) samples.back().sensor[k % 4].valid = 0;  // the valid set keeps changing
  }
  FusedSample out;
  p.process(samples[0], out);
  const auto before = imufuse::test::allocation_count();
  for (const auto& s : samples) p.process(s, out);
  EXPECT_EQ(imufuse::test::allocation_count(), before);
  EXPECT_GT(p.channel_fusion(0).recomputations(), 100u);  // the changing-set path was exercised
}

TEST(Pipeline, MissingChannelsAndUsedMask) {
  PipelineConfig c = four_sensor_config();
  Pipeline p;
  ASSERT_EQ(p.configure(c), PipelineError::None);
  ArraySample s;
  s.n_sensors = 4;
  for (int i = 0; i < 4; ++i) {
    s.sensor[i].gyro = {1, 1, 1};
    s.sensor[i].accel = {0, 0, 9.8};
    s.sensor[i].valid = kGyroChannels;  // no accelerometer data at all
  }
  s.sensor[2].valid = 0;                 // sensor 2 dead
  FusedSample out;
  p.process(s, out);
  EXPECT_EQ(out.valid, kGyroChannels);
  EXPECT_EQ(out.used, 0b1011u);
  EXPECT_EQ(out.used_per_channel[0], 0b1011u);
  EXPECT_EQ(out.used_per_channel[3], 0u);
  EXPECT_DOUBLE_EQ(out.gyro[0], 1.0);
  EXPECT_GT(out.variance[0], 0);
  EXPECT_TRUE(std::isnan(out.variance[3]));  // no output, no variance
  EXPECT_EQ(out.seq, 0u);
  p.process(s, out);
  EXPECT_EQ(out.seq, 1u);
}

TEST(Pipeline, CalibrationAppliedBeforeFusion) {
  PipelineConfig c = four_sensor_config();
  c.n_sensors = 1;
  c.method = Method::Average;
  // Sensor mounted rotated 90 deg about z: sensor x = array y.
  c.calibration[0].gyro.matrix = {0, -1, 0, 1, 0, 0, 0, 0, 1};
  c.calibration[0].gyro.bias = {0.1, 0, 0};
  c.calibration[0].gyro.scale = {2, 1, 1};
  Pipeline p;
  ASSERT_EQ(p.configure(c), PipelineError::None);
  ArraySample s;
  s.n_sensors = 1;
  s.sensor[0].gyro = {0.3, 0.0, 0.0};
  s.sensor[0].valid = kAllChannels;
  FusedSample out;
  p.process(s, out);
  // M (s .* x - b) = R90 * (0.5, 0, 0) = (0, 0.5, 0)
  EXPECT_NEAR(out.gyro[0], 0.0, 1e-15);
  EXPECT_NEAR(out.gyro[1], 0.5, 1e-15);
}

TEST(Pipeline, StuckAndSaturatedSensorsAreGatedOut) {
  PipelineConfig c = four_sensor_config();
  c.method = Method::Average;
  c.gate.stuck_samples = 10;
  c.gate.gyro_full_scale = 34.9;
  Pipeline p;
  ASSERT_EQ(p.configure(c), PipelineError::None);
  Generator gen;
  const auto sigma = per_sample_sigma(c);
  FusedSample out;
  for (int k = 0; k < 50; ++k) {
    ArraySample s = gen.next(c, &sigma);
    s.sensor[1].gyro = {0.25, 0.25, 0.25};  // frozen
    s.sensor[3].gyro[2] = 34.9;             // on the rail
    p.process(s, out);
    if (k >= 9) {
      EXPECT_EQ(out.used_per_channel[0] & 0b10u, 0u) << k;
    } else {
      EXPECT_NE(out.used_per_channel[0] & 0b10u, 0u) << k;
    }
    EXPECT_EQ(out.used_per_channel[2] & 0b1000u, 0u);
    EXPECT_NE(out.used_per_channel[0] & 0b1000u, 0u);
  }
  EXPECT_EQ(p.health(1).counters.stuck, 3u * 41u);
  EXPECT_EQ(p.health(1).state, HealthState::Excluded);
  EXPECT_EQ(p.health(1).reason, HealthReason::Stuck);
  EXPECT_EQ(p.health(3).counters.saturated, 50u);
  EXPECT_EQ(p.health(3).channel[2].reason, HealthReason::Saturated);
}

TEST(Pipeline, OutlierGateDropsABiasedSensor) {
  PipelineConfig c = four_sensor_config();
  c.gate.outlier_sigma = 8;
  Pipeline p;
  ASSERT_EQ(p.configure(c), PipelineError::None);
  Generator gen;
  const auto sigma = per_sample_sigma(c);
  FusedSample out;
  // A constant offset from the start is a calibration matter (the health
  // model learns it); a jump once the checks are armed is a fault.
  for (int k = 0; k < 700; ++k) {
    ArraySample s = gen.next(c, &sigma);
    if (k >= 500) s.sensor[0].gyro[0] += 0.5;  // ~190 sigma off
    p.process(s, out);
    EXPECT_EQ(out.used_per_channel[0], k >= 500 ? 0b1110u : 0b1111u) << k;
  }
  EXPECT_EQ(p.health(0).counters.outlier, 200u);
}

TEST(Pipeline, LeverArmBringsAccelerometersToTheCentre) {
  PipelineConfig c = four_sensor_config();
  c.method = Method::Average;
  c.lever_arm = true;
  c.gate.stuck_samples = 0;  // the test feeds the very same sample again and again
  const Vec3 pos[4] = {{0.02, 0, 0}, {-0.02, 0, 0}, {0, 0.02, 0}, {0.01, 0.01, 0}};
  for (int i = 0; i < 4; ++i) c.calibration[i].position = pos[i];
  Pipeline p;
  ASSERT_EQ(p.configure(c), PipelineError::None);
  const double w = 150 * std::numbers::pi / 180;  // about z
  FusedSample out;
  for (int k = 0; k < 100; ++k) {
    ArraySample s;
    s.n_sensors = 4;
    for (int i = 0; i < 4; ++i) {
      s.sensor[i].gyro = {0, 0, w};
      // a_i = a_c + w x (w x p): centripetal -w^2 p in the xy plane.
      s.sensor[i].accel = {-w * w * pos[i][0], -w * w * pos[i][1], 9.8};
      s.sensor[i].valid = kAllChannels;
    }
    p.process(s, out);
  }
  EXPECT_NEAR(out.accel[0], 0.0, 1e-12);
  EXPECT_NEAR(out.accel[1], 0.0, 1e-12);
  EXPECT_NEAR(out.accel[2], 9.8, 1e-12);
  EXPECT_NEAR(p.calibrated().sensor[2].accel[1], 0.0, 1e-12);
}

TEST(Pipeline, RejectsBadConfiguration) {
  Pipeline p;
  PipelineConfig c = four_sensor_config();
  c.n_sensors = 0;
  EXPECT_EQ(p.configure(c), PipelineError::SensorCount);
  c = four_sensor_config();
  c.noise_density[2][4] = 0;
  EXPECT_EQ(p.configure(c), PipelineError::NoiseDensity);
  c = four_sensor_config();
  c.gyro.value = 150;  // above Nyquist at 200 Hz
  EXPECT_EQ(p.configure(c), PipelineError::FilterTuning);
  c = four_sensor_config();
  c.full_covariance[0] = true;  // all zeros: not positive definite
  EXPECT_EQ(p.configure(c), PipelineError::Covariance);
}

TEST(Pipeline, SetTuningRetunesWithoutAJump) {
  PipelineConfig c = four_sensor_config();
  Pipeline p;
  ASSERT_EQ(p.configure(c), PipelineError::None);
  Generator gen;
  const auto sigma = per_sample_sigma(c);
  FusedSample out;
  for (int k = 0; k < 300; ++k) p.process(gen.next(c, &sigma), out);
  const double before = out.gyro[0];
  ASSERT_TRUE(p.set_tuning(SensorType::Gyro, {FilterTuning::By::Bandwidth, 2}));
  EXPECT_DOUBLE_EQ(p.bandwidth_hz(0), 2);
  EXPECT_DOUBLE_EQ(p.bandwidth_hz(3), 15);
  p.process(gen.next(c, &sigma), out);
  EXPECT_NEAR(out.gyro[0], before, 0.01);
  EXPECT_FALSE(p.set_tuning(SensorType::Accel, {FilterTuning::By::Bandwidth, 500}));
  EXPECT_DOUBLE_EQ(p.bandwidth_hz(3), 15);
}

TEST(Pipeline, RotatedMountWithAMissingAxisInvalidatesWhatItMixesInto) {
  PipelineConfig c = four_sensor_config();
  c.n_sensors = 1;
  c.method = Method::Average;
  c.calibration[0].gyro.matrix = {0, -1, 0, 1, 0, 0, 0, 0, 1};  // array x = -sensor y
  Pipeline p;
  ASSERT_EQ(p.configure(c), PipelineError::None);
  ArraySample s;
  s.n_sensors = 1;
  s.sensor[0].gyro = {0.3, kNaN, 0.2};
  s.sensor[0].valid = 0b101;  // sensor y missing
  FusedSample out;
  p.process(s, out);
  EXPECT_EQ(out.valid, 0b110);  // array x (from sensor y) is gone; y and z are fine
  EXPECT_DOUBLE_EQ(out.gyro[1], 0.3);
  EXPECT_DOUBLE_EQ(out.gyro[2], 0.2);
}
