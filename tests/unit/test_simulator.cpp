// The array simulator against values worked out here from the model's
// definitions (Table 1 of the paper, N*sqrt(fs), w^2*r, ...), never against
// numbers the simulator itself produced.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "imufuse/fusion/allan.hpp"
#include "imufuse/fusion/array_simulator.hpp"

using namespace imufuse::fusion;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr double kG = 9.80665;

// Sensors without any error: outputs equal the kinematics exactly.
SimulatorConfig ideal_config(int n) {
  SimulatorConfig cfg;
  cfg.sensors.assign(n, SensorModel{});
  cfg.quantize = false;
  return cfg;
}

// The paper's oscillating test (§4-3): 45 deg/s amplitude, 4 s period, about z.
SimulatorConfig paper_oscillation(bool square) {
  SimulatorConfig cfg = ideal_config(1);
  cfg.profile.kind = MotionProfile::Kind::Oscillate;
  cfg.profile.amplitude = 45 * kDeg;
  cfg.profile.period_s = 4;
  cfg.profile.square = square;
  return cfg;
}

template <class F>
void simulate(const SimulatorConfig& cfg, int samples, F&& each) {
  EXPECT_EQ(ArraySimulator::config_error(cfg), nullptr);
  ArraySimulator sim(cfg);
  ArraySample s;
  Truth t;
  for (int k = 0; k < samples; ++k) {
    sim.next(s, t);
    each(k, s, t);
  }
}

std::vector<double> channel_series(const SimulatorConfig& cfg, int samples, int sensor, int c) {
  std::vector<double> out;
  out.reserve(samples);
  simulate(cfg, samples,
           [&](int, const ArraySample& s, const Truth&) { out.push_back(s.sensor[sensor].channel(c)); });
  return out;
}

double mean(const std::vector<double>& v) {
  double sum = 0;
  for (double x : v) sum += x;
  return sum / v.size();
}

double covariance(const std::vector<double>& a, const std::vector<double>& b) {
  const double ma = mean(a), mb = mean(b);
  double sum = 0;
  for (std::size_t k = 0; k < a.size(); ++k) sum += (a[k] - ma) * (b[k] - mb);
  return sum / (a.size() - 1);
}

double stddev(const std::vector<double>& v) { return std::sqrt(covariance(v, v)); }

double correlation(const std::vector<double>& a, const std::vector<double>& b) {
  return covariance(a, b) / (stddev(a) * stddev(b));
}

// Runs a healthy and a faulted copy of the same array side by side.
template <class F>
void simulate_pair(const SimulatorConfig& base, const Fault& fault, int samples, F&& each) {
  SimulatorConfig faulty = base;
  faulty.faults.push_back(fault);
  ASSERT_EQ(ArraySimulator::config_error(faulty), nullptr);
  ArraySimulator a(base), b(faulty);
  ArraySample sa, sb;
  Truth ta, tb;
  for (int k = 0; k < samples; ++k) {
    a.next(sa, ta);
    b.next(sb, tb);
    each(k, sa, sb);
  }
}

bool same(double a, double b) { return (std::isnan(a) && std::isnan(b)) || a == b; }

bool same_sensor(const SensorSample& a, const SensorSample& b) {
  for (int c = 0; c < kChannels; ++c)
    if (!same(a.channel(c), b.channel(c))) return false;
  return a.valid == b.valid && a.temp_valid == b.temp_valid && same(a.temp, b.temp);
}

// Table 1 of the paper, deg/sqrt(s) (gyro x, y, z) and m/s^2/sqrt(s) (accel z).
constexpr double kTable1[4][4] = {{0.0108, 0.0107, 0.0126, 0.0048},
                                  {0.0095, 0.0094, 0.0087, 0.0048},
                                  {0.0106, 0.0111, 0.0100, 0.0046},
                                  {0.0103, 0.0103, 0.0108, 0.0048}};

double table1_density(int sensor, int c) {
  return c < 3 ? kTable1[sensor][c] * kDeg : kTable1[sensor][3];
}

SimulatorConfig paper_config() {
  SimulatorConfig cfg;
  cfg.sensors = paper_table1_sensors();
  return cfg;
}

}  // namespace

TEST(Simulator, PaperTable1InSiUnits) {
  std::vector<SensorModel> s = paper_table1_sensors();
  ASSERT_EQ(s.size(), 4u);
  // SPEC §1: 0.0108 deg/sqrt(s) = 1.885e-4 rad/s/sqrt(Hz).
  EXPECT_NEAR(s[0].gyro.noise_density[0], 1.885e-4, 1e-7);
  EXPECT_NEAR(s[0].gyro.noise_density[2], 0.0126 * kDeg, 1e-12);
  EXPECT_DOUBLE_EQ(s[2].accel.noise_density[0], 0.0046);
  EXPECT_DOUBLE_EQ(s[2].accel.noise_density[1], 0.0046);
  EXPECT_DOUBLE_EQ(s[2].accel.noise_density[2], 0.0046);
  EXPECT_EQ(s[3].gyro.bias_instability[0], 0.0);
}

TEST(Simulator, SameSeedSameOutputDifferentSeedDifferent) {
  SimulatorConfig cfg = paper_config();
  cfg.correlation = 0.3;
  cfg.sensors[1].gyro.bias_instability = {1e-4, 1e-4, 1e-4};
  cfg.sensors[2].accel.random_walk = {1e-3, 1e-3, 1e-3};
  cfg.seed = 42;
  const int n = 2000;
  auto collect = [&](const SimulatorConfig& c) {
    std::vector<double> v;
    simulate(c, n, [&](int, const ArraySample& s, const Truth&) {
      for (int i = 0; i < 4; ++i) {
        for (int ch = 0; ch < kChannels; ++ch) v.push_back(s.sensor[i].channel(ch));
        v.push_back(s.sensor[i].temp);
      }
    });
    return v;
  };
  const std::vector<double> a = collect(cfg), b = collect(cfg);
  EXPECT_EQ(a, b);
  cfg.seed = 43;
  const std::vector<double> c = collect(cfg);
  ASSERT_EQ(a.size(), c.size());
  std::size_t differ = 0;
  for (std::size_t k = 0; k < a.size(); ++k) differ += a[k] != c[k];
  // Quantisation can make a few values coincide; almost all must differ.
  EXPECT_GT(differ, a.size() * 9 / 10);
}

TEST(Simulator, SampleTimesAreKOverRate) {
  SimulatorConfig cfg = ideal_config(1);
  simulate(cfg, 500, [&](int k, const ArraySample& s, const Truth&) {
    ASSERT_EQ(s.t_ns, static_cast<std::int64_t>(k) * 5'000'000);
    ASSERT_EQ(s.n_sensors, 1);
  });
}

TEST(Simulator, WhiteNoiseSigmaIsDensityTimesSqrtRate) {
  for (bool quantize : {false, true}) {
    SimulatorConfig cfg = paper_config();
    cfg.quantize = quantize;
    const int n = 60000;
    std::vector<std::vector<double>> series(4 * kChannels);
    simulate(cfg, n, [&](int, const ArraySample& s, const Truth&) {
      for (int i = 0; i < 4; ++i)
        for (int c = 0; c < kChannels; ++c) series[i * kChannels + c].push_back(s.sensor[i].channel(c));
    });
    for (int i = 0; i < 4; ++i)
      for (int c = 0; c < kChannels; ++c) {
        const double expected = table1_density(i, c) * std::sqrt(200.0);
        // 60000 samples: the estimate's own spread is 0.3 %; quantisation adds ~0.7 %.
        EXPECT_NEAR(stddev(series[i * kChannels + c]) / expected, 1.0, quantize ? 0.03 : 0.015)
            << "sensor " << i << " channel " << c << " quantize " << quantize;
      }
  }
}

TEST(Simulator, CorrelationRhoRecoveredForEveryPair) {
  SimulatorConfig cfg = ideal_config(4);
  for (SensorModel& m : cfg.sensors) m.gyro.noise_density = m.accel.noise_density = {1e-3, 2e-3, 3e-3};
  cfg.sensors[2].gyro.noise_density[1] = 5e-3;  // unequal sensors keep the same rho
  cfg.correlation = 0.6;
  const int n = 40000;
  std::vector<std::vector<double>> gy(4), gx0;
  std::vector<double> sensor0_x;
  simulate(cfg, n, [&](int, const ArraySample& s, const Truth&) {
    for (int i = 0; i < 4; ++i) gy[i].push_back(s.sensor[i].gyro[1]);
    sensor0_x.push_back(s.sensor[0].gyro[0]);
  });
  for (int i = 0; i < 4; ++i)
    for (int j = i + 1; j < 4; ++j) EXPECT_NEAR(correlation(gy[i], gy[j]), 0.6, 0.02) << i << "," << j;
  // Correlation is between sensors, never between axes.
  EXPECT_NEAR(correlation(gy[0], sensor0_x), 0.0, 0.02);
}

TEST(Simulator, FullyCorrelatedSensorsShareTheirNoise) {
  SimulatorConfig cfg = ideal_config(3);
  for (SensorModel& m : cfg.sensors) m.gyro.noise_density = {1e-3, 1e-3, 1e-3};
  cfg.correlation = 1.0;
  const std::vector<double> a = channel_series(cfg, 5000, 0, 2);
  const std::vector<double> c = channel_series(cfg, 5000, 2, 2);
  EXPECT_GT(correlation(a, c), 0.9999);
  EXPECT_NEAR(stddev(c) / (1e-3 * std::sqrt(200.0)), 1.0, 0.05);
}

TEST(Simulator, FullCovarianceRecovered) {
  SimulatorConfig cfg = ideal_config(3);
  const double nd[3] = {1e-3, 2e-3, 1.5e-3};
  const double rho[3][3] = {{1, 0.5, -0.3}, {0.5, 1, 0.2}, {-0.3, 0.2, 1}};
  const int c = channel_index(SensorType::Gyro, 2);
  std::vector<double> r(9);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) r[i * 3 + j] = rho[i][j] * nd[i] * nd[j];
  cfg.white_covariance[c] = r;
  const int n = 40000;
  std::vector<std::vector<double>> z(3);
  std::vector<double> other;
  simulate(cfg, n, [&](int, const ArraySample& s, const Truth&) {
    for (int i = 0; i < 3; ++i) z[i].push_back(s.sensor[i].gyro[2]);
    other.push_back(s.sensor[1].gyro[0]);
  });
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      // Sample covariance / fs estimates R_ij (units^2/Hz).
      const double measured = covariance(z[i], z[j]) / 200.0;
      EXPECT_NEAR(measured, r[i * 3 + j], 0.02 * nd[i] * nd[j]) << i << "," << j;
    }
  // The other channels keep their (zero) noise densities.
  EXPECT_EQ(stddev(other), 0.0);
}

TEST(Simulator, QuantisesToSixteenBitCounts) {
  SimulatorConfig cfg = ideal_config(1);
  cfg.quantize = true;
  cfg.profile.kind = MotionProfile::Kind::Constant;
  cfg.profile.rate = 100.003 * kDeg;
  const double gyro_lsb = 2000.0 * kDeg / 32768.0;
  const double accel_lsb = 4.0 * kG / 32768.0;
  simulate(cfg, 3, [&](int, const ArraySample& s, const Truth& t) {
    const double g = s.sensor[0].gyro[2], a = s.sensor[0].accel[2];
    EXPECT_NEAR(g / gyro_lsb, std::round(g / gyro_lsb), 1e-9);
    EXPECT_LE(std::abs(g - t.gyro[2]), gyro_lsb / 2 + 1e-15);
    EXPECT_NE(g, t.gyro[2]);
    EXPECT_NEAR(a / accel_lsb, std::round(a / accel_lsb), 1e-9);
    EXPECT_LE(std::abs(a - kG), accel_lsb / 2 + 1e-15);
  });
}

TEST(Simulator, SaturatesAtFullScale) {
  SimulatorConfig cfg = ideal_config(1);
  cfg.quantize = true;
  cfg.profile.kind = MotionProfile::Kind::Constant;
  const double gyro_lsb = 2000.0 * kDeg / 32768.0;
  for (double rate : {2500.0, -2500.0}) {
    cfg.profile.rate = rate * kDeg;
    simulate(cfg, 1, [&](int, const ArraySample& s, const Truth& t) {
      EXPECT_DOUBLE_EQ(t.gyro[2], rate * kDeg);
      // s16 counts: +32767 and -32768.
      EXPECT_DOUBLE_EQ(s.sensor[0].gyro[2], rate > 0 ? 32767 * gyro_lsb : -2000.0 * kDeg);
    });
  }
  cfg.profile = MotionProfile{};
  cfg.gravity = 50.0;
  simulate(cfg, 1, [&](int, const ArraySample& s, const Truth&) {
    EXPECT_DOUBLE_EQ(s.sensor[0].accel[2], 32767 * (4.0 * kG / 32768.0));
  });
  cfg.quantize = false;
  simulate(cfg, 1, [&](int, const ArraySample& s, const Truth&) {
    EXPECT_DOUBLE_EQ(s.sensor[0].accel[2], 4.0 * kG);
  });
}

TEST(Simulator, StaticProfileTruthIsGravityOnZ) {
  SimulatorConfig cfg = ideal_config(2);
  simulate(cfg, 10, [&](int, const ArraySample& s, const Truth& t) {
    EXPECT_EQ(t.gyro, (Vec3{0, 0, 0}));
    EXPECT_EQ(t.accel, (Vec3{0, 0, kG}));
    EXPECT_EQ(s.sensor[1].gyro, t.gyro);
    EXPECT_EQ(s.sensor[1].accel, t.accel);
  });
}

TEST(Simulator, ConstantRateTruth) {
  SimulatorConfig cfg = ideal_config(1);
  cfg.profile.kind = MotionProfile::Kind::Constant;
  cfg.profile.rate = 30 * kDeg;
  simulate(cfg, 400, [&](int, const ArraySample&, const Truth& t) {
    EXPECT_EQ(t.gyro, (Vec3{0, 0, 30 * kDeg}));
    EXPECT_EQ(t.accel, (Vec3{0, 0, kG}));
  });
  // About a horizontal axis gravity turns in the array frame: after 1.5 s at
  // 30 deg/s about x the array has turned 45 deg.
  cfg.profile.axis = 0;
  simulate(cfg, 301, [&](int k, const ArraySample&, const Truth& t) {
    if (k != 300) return;
    EXPECT_EQ(t.gyro, (Vec3{30 * kDeg, 0, 0}));
    EXPECT_NEAR(t.accel[0], 0, 1e-12);
    EXPECT_NEAR(t.accel[1], kG * std::sqrt(0.5), 1e-9);
    EXPECT_NEAR(t.accel[2], kG * std::sqrt(0.5), 1e-9);
  });
}

TEST(Simulator, SineOscillationTruth) {
  SimulatorConfig cfg = paper_oscillation(false);
  simulate(cfg, 1600, [&](int k, const ArraySample&, const Truth& t) {
    const double time = k / 200.0;
    EXPECT_NEAR(t.gyro[2], 45 * kDeg * std::sin(2 * std::numbers::pi * time / 4), 1e-12);
  });
  // About y: after half a period the angle is the integral 4A/pi = 1 rad.
  cfg.profile.axis = 1;
  simulate(cfg, 401, [&](int k, const ArraySample&, const Truth& t) {
    if (k != 400) return;
    EXPECT_NEAR(t.accel[0], -kG * std::sin(1.0), 1e-9);
    EXPECT_NEAR(t.accel[2], kG * std::cos(1.0), 1e-9);
  });
}

TEST(Simulator, SquareOscillationTruth) {
  SimulatorConfig cfg = paper_oscillation(true);
  simulate(cfg, 1600, [&](int k, const ArraySample& s, const Truth& t) {
    const double expected = (k % 800) < 400 ? 45 * kDeg : -45 * kDeg;
    EXPECT_DOUBLE_EQ(t.gyro[2], expected) << k;
    EXPECT_DOUBLE_EQ(s.sensor[0].gyro[2], expected);
  });
}

TEST(Simulator, LeverArmCentripetalTerm) {
  SimulatorConfig cfg = ideal_config(2);
  cfg.sensors[0].position = {0.02, 0, 0};
  cfg.profile.kind = MotionProfile::Kind::Constant;
  cfg.profile.rate = 150 * kDeg;
  simulate(cfg, 20, [&](int, const ArraySample& s, const Truth& t) {
    // SPEC §2: 150 deg/s at 2 cm is 0.14 m/s^2, pointing at the axis.
    const double w = 150 * kDeg;
    EXPECT_NEAR(s.sensor[0].accel[0], -0.137, 0.001);
    EXPECT_NEAR(s.sensor[0].accel[0], -w * w * 0.02, 1e-12);
    EXPECT_NEAR(s.sensor[0].accel[1], 0, 1e-12);
    EXPECT_DOUBLE_EQ(s.sensor[0].accel[2], kG);
    EXPECT_EQ(s.sensor[1].accel, t.accel);
  });
}

TEST(Simulator, LeverArmTangentialTermUsesAnalyticAngularAcceleration) {
  SimulatorConfig cfg = paper_oscillation(false);
  cfg.sensors[0].position = {0.02, 0, 0};
  const double a = 45 * kDeg;
  simulate(cfg, 201, [&](int k, const ArraySample& s, const Truth&) {
    if (k == 0) {  // w = 0, w' = A * 2pi / P about z: tangential along +y
      EXPECT_NEAR(s.sensor[0].accel[1], a * 2 * std::numbers::pi / 4 * 0.02, 1e-12);
      EXPECT_NEAR(s.sensor[0].accel[0], 0, 1e-12);
    }
    if (k == 200) {  // t = 1 s: w = A, w' = 0
      EXPECT_NEAR(s.sensor[0].accel[1], 0, 1e-12);
      EXPECT_NEAR(s.sensor[0].accel[0], -a * a * 0.02, 1e-12);
    }
  });
  // The ideal square wave has no angular acceleration between its edges.
  cfg.profile.square = true;
  simulate(cfg, 1600, [&](int, const ArraySample& s, const Truth&) {
    EXPECT_NEAR(s.sensor[0].accel[1], 0, 1e-12);
    EXPECT_NEAR(s.sensor[0].accel[0], -a * a * 0.02, 1e-12);
  });
}

TEST(Simulator, ScaleErrorAndConstantBias) {
  SimulatorConfig cfg = ideal_config(1);
  cfg.sensors[0].gyro.scale_error = {0, 0, 0.01};
  cfg.sensors[0].gyro.bias = {0.001, 0, 0.002};
  cfg.sensors[0].accel.scale_error = {0, 0, -0.02};
  cfg.profile.kind = MotionProfile::Kind::Constant;
  cfg.profile.rate = 100 * kDeg;
  simulate(cfg, 5, [&](int, const ArraySample& s, const Truth&) {
    EXPECT_DOUBLE_EQ(s.sensor[0].gyro[0], 0.001);
    EXPECT_DOUBLE_EQ(s.sensor[0].gyro[2], 1.01 * 100 * kDeg + 0.002);
    EXPECT_DOUBLE_EQ(s.sensor[0].accel[2], 0.98 * kG);
  });
}

TEST(Simulator, RandomWalkStepsHaveSigmaKOverSqrtRate) {
  SimulatorConfig cfg = ideal_config(1);
  cfg.sensors[0].accel.random_walk = {0, 2e-3, 0};
  const std::vector<double> y = channel_series(cfg, 40000, 0, channel_index(SensorType::Accel, 1));
  std::vector<double> steps;
  for (std::size_t k = 1; k < y.size(); ++k) steps.push_back(y[k] - y[k - 1]);
  EXPECT_NEAR(stddev(steps) / (2e-3 / std::sqrt(200.0)), 1.0, 0.02);
  EXPECT_NEAR(mean(steps), 0.0, 5 * 2e-3 / std::sqrt(200.0) / std::sqrt(40000.0));
}

TEST(Simulator, TemperatureIsConstantWithMpu9150Quantisation) {
  SimulatorConfig cfg = ideal_config(2);
  cfg.sensors[1].temp_c = 31.0;
  std::vector<double> t1;
  simulate(cfg, 4000, [&](int, const ArraySample& s, const Truth&) {
    ASSERT_TRUE(s.sensor[1].temp_valid);
    const double raw = (s.sensor[1].temp - 36.53) * 340.0;
    EXPECT_NEAR(raw, std::round(raw), 1e-6);
    t1.push_back(s.sensor[1].temp);
  });
  EXPECT_NEAR(mean(t1), 31.0, 0.01);
  EXPECT_GT(stddev(t1), 0.0);
  EXPECT_LT(stddev(t1), 0.1);
}

TEST(Simulator, DeadFaultClearsValidFromTAndLeavesOtherSensorsUntouched) {
  SimulatorConfig base = paper_config();
  base.correlation = 0.2;
  simulate_pair(base, {1, Fault::Kind::Dead, 0, 1.0}, 400,
                [&](int k, const ArraySample& sa, const ArraySample& sb) {
                  for (int i : {0, 2, 3}) ASSERT_TRUE(same_sensor(sa.sensor[i], sb.sensor[i])) << k;
                  if (k < 200) {
                    ASSERT_TRUE(same_sensor(sa.sensor[1], sb.sensor[1])) << k;
                  } else {
                    ASSERT_EQ(sb.sensor[1].valid, 0) << k;
                    ASSERT_FALSE(sb.sensor[1].temp_valid);
                    ASSERT_TRUE(std::isnan(sb.sensor[1].gyro[0]));
                    ASSERT_TRUE(std::isnan(sb.sensor[1].accel[2]));
                  }
                });
}

TEST(Simulator, StuckFaultFreezesValueFromT) {
  SensorSample frozen;
  int changed = 0;
  simulate_pair(paper_config(), {2, Fault::Kind::Stuck, 0, 0.5}, 300,
                [&](int k, const ArraySample& sa, const ArraySample& sb) {
                  if (k == 100) frozen = sa.sensor[2];
                  if (k <= 100) {
                    ASSERT_TRUE(same_sensor(sa.sensor[2], sb.sensor[2])) << k;
                  } else {
                    ASSERT_TRUE(same_sensor(sb.sensor[2], frozen)) << k;
                    ASSERT_EQ(sb.sensor[2].valid, kAllChannels);
                    changed += sa.sensor[2].gyro[0] != frozen.gyro[0];
                  }
                  ASSERT_TRUE(same_sensor(sa.sensor[3], sb.sensor[3]));
                });
  EXPECT_GT(changed, 150);  // the healthy sensor kept moving
}

TEST(Simulator, BiasFaultAddsValueToEveryChannelFromT) {
  SimulatorConfig base = paper_config();
  base.quantize = false;
  simulate_pair(base, {0, Fault::Kind::Bias, 0.5, 1.0}, 400,
                [&](int k, const ArraySample& sa, const ArraySample& sb) {
                  const double expected = k < 200 ? 0.0 : 0.5;
                  for (int c = 0; c < kChannels; ++c)
                    ASSERT_NEAR(sb.sensor[0].channel(c) - sa.sensor[0].channel(c), expected, 1e-12)
                        << k << " " << c;
                  ASSERT_TRUE(same_sensor(sa.sensor[1], sb.sensor[1]));
                });
}

TEST(Simulator, NoiseFaultMultipliesWhiteNoise) {
  SimulatorConfig base = paper_config();
  base.quantize = false;
  simulate_pair(base, {3, Fault::Kind::Noise, 3.4, 0.0}, 200,
                [&](int, const ArraySample& sa, const ArraySample& sb) {
                  for (int c = 0; c < kChannels; ++c) {
                    const double truth = c == 5 ? kG : 0.0;
                    ASSERT_NEAR(sb.sensor[3].channel(c) - truth, 3.4 * (sa.sensor[3].channel(c) - truth),
                                1e-12);
                  }
                  ASSERT_TRUE(same_sensor(sa.sensor[0], sb.sensor[0]));
                });
}

TEST(Simulator, StepFaultOnOneChannelLeavesTheOthersAlone) {
  SimulatorConfig base = paper_config();
  base.quantize = false;
  Fault step{2, Fault::Kind::Step, 0.01, 1.0};
  step.channel = channel_index(SensorType::Gyro, 1);
  simulate_pair(base, step, 400, [&](int k, const ArraySample& sa, const ArraySample& sb) {
    for (int c = 0; c < kChannels; ++c) {
      const double expected = k >= 200 && c == step.channel ? 0.01 : 0.0;
      ASSERT_NEAR(sb.sensor[2].channel(c) - sa.sensor[2].channel(c), expected, 1e-12) << k << " " << c;
    }
    ASSERT_TRUE(same_sensor(sa.sensor[0], sb.sensor[0]));
  });
}

TEST(Simulator, RampFaultGrowsAtValuePerSecond) {
  SimulatorConfig base = paper_config();
  base.quantize = false;
  Fault ramp{1, Fault::Kind::Ramp, 0.2, 0.5};  // 0.2 m/s^2 per s on accel z only
  ramp.channel = channel_index(SensorType::Accel, 2);
  simulate_pair(base, ramp, 400, [&](int k, const ArraySample& sa, const ArraySample& sb) {
    const double t = k / 200.0;
    for (int c = 0; c < kChannels; ++c) {
      const double expected = c == ramp.channel && t >= 0.5 ? 0.2 * (t - 0.5) : 0.0;
      ASSERT_NEAR(sb.sensor[1].channel(c) - sa.sensor[1].channel(c), expected, 1e-12) << k << " " << c;
    }
  });
  // Every channel at once when channel is -1, like bias.
  ramp.channel = -1;
  simulate_pair(base, ramp, 300, [&](int k, const ArraySample& sa, const ArraySample& sb) {
    const double t = k / 200.0;
    for (int c = 0; c < kChannels; ++c)
      ASSERT_NEAR(sb.sensor[1].channel(c) - sa.sensor[1].channel(c), t >= 0.5 ? 0.2 * (t - 0.5) : 0.0, 1e-12);
  });
}

TEST(Simulator, FaultChannelIsChecked) {
  SimulatorConfig cfg = paper_config();
  cfg.faults.push_back({0, Fault::Kind::Step, 1, 1, 6});
  EXPECT_NE(ArraySimulator::config_error(cfg), nullptr);
  cfg.faults.back().channel = 5;
  EXPECT_EQ(ArraySimulator::config_error(cfg), nullptr);
  cfg.faults.back() = {0, Fault::Kind::Dead, 0, 1, 2};  // dead takes the whole sensor
  EXPECT_NE(ArraySimulator::config_error(cfg), nullptr);
  cfg.faults.back().channel = -1;
  EXPECT_EQ(ArraySimulator::config_error(cfg), nullptr);
}

TEST(Simulator, DriftTermsLeaveOtherSensorsWhiteNoiseUnchanged) {
  SimulatorConfig base = paper_config();
  base.quantize = false;  // a 1e-4 rad/s bias hides inside one count
  SimulatorConfig drifting = base;
  drifting.sensors[2].gyro.bias_instability = {1e-4, 1e-4, 1e-4};
  drifting.sensors[1].accel.random_walk = {1e-3, 1e-3, 1e-3};
  ArraySimulator a(base), b(drifting);
  ArraySample sa, sb;
  Truth ta, tb;
  int moved = 0;
  for (int k = 0; k < 300; ++k) {
    a.next(sa, ta);
    b.next(sb, tb);
    ASSERT_TRUE(same_sensor(sa.sensor[0], sb.sensor[0])) << k;
    ASSERT_TRUE(same_sensor(sa.sensor[3], sb.sensor[3])) << k;
    moved += sa.sensor[2].gyro[0] != sb.sensor[2].gyro[0];
  }
  EXPECT_EQ(moved, 300);
}

TEST(Simulator, ConfigErrorsAreReported) {
  EXPECT_EQ(ArraySimulator::config_error(paper_config()), nullptr);
  SimulatorConfig cfg = paper_config();
  cfg.correlation = -0.5;  // four sensors need rho >= -1/3
  EXPECT_NE(ArraySimulator::config_error(cfg), nullptr);
  cfg = paper_config();
  cfg.faults.push_back({4, Fault::Kind::Dead, 0, 1});
  EXPECT_NE(ArraySimulator::config_error(cfg), nullptr);
  cfg = paper_config();
  cfg.rate_hz = 0;
  EXPECT_NE(ArraySimulator::config_error(cfg), nullptr);
  cfg = paper_config();
  cfg.white_covariance[0] = {1, 2, 3};
  EXPECT_NE(ArraySimulator::config_error(cfg), nullptr);
  cfg = paper_config();
  cfg.sensors.clear();
  EXPECT_NE(ArraySimulator::config_error(cfg), nullptr);
  cfg = paper_config();
  cfg.profile.kind = MotionProfile::Kind::Oscillate;
  cfg.profile.period_s = 0;
  EXPECT_NE(ArraySimulator::config_error(cfg), nullptr);
}

// SPEC: the simulated noise density is recovered by allan within 3 % on a long run.
TEST(Simulator, AllanRecoversNoiseDensityWithin3Percent) {
  SimulatorConfig cfg = paper_config();
  cfg.sensors.resize(1);
  const int n = 200 * 3600;  // one hour at 200 Hz, quantised like the real sensor
  std::vector<std::vector<double>> y(kChannels);
  for (auto& v : y) v.reserve(n);
  simulate(cfg, n, [&](int, const ArraySample& s, const Truth&) {
    for (int c = 0; c < kChannels; ++c) y[c].push_back(s.sensor[0].channel(c));
  });
  for (int c = 0; c < kChannels; ++c) {
    const std::vector<std::size_t> ms = allan::cluster_sizes(y[c].size(), allan::TauGrid::Octave);
    const std::vector<allan::Point> adev = allan::overlapping_adev(y[c], 200.0, ms);
    const allan::NoiseFit fit = allan::fit_noise(adev);
    ASSERT_TRUE(fit.N_found) << c;
    EXPECT_NEAR(fit.N / table1_density(0, c), 1.0, 0.03) << "channel " << c;
  }
}

// The Gauss-Markov bias instability shows the IEEE 952 floor 0.664 * B on the Allan curve.
TEST(Simulator, BiasInstabilityAllanFloorIsB) {
  SimulatorConfig cfg = ideal_config(1);
  cfg.rate_hz = 20;
  cfg.bias_instability_tau_s = 1.0;
  cfg.sensors[0].gyro.bias_instability = {0, 0, 1e-3};
  const std::vector<double> y = channel_series(cfg, 20 * 8000, 0, 2);
  const std::vector<std::size_t> ms = allan::cluster_sizes(y.size(), allan::TauGrid::All);
  std::vector<std::size_t> grid;
  for (std::size_t m : ms)
    if (m <= 400) grid.push_back(m);
  const std::vector<allan::Point> adev = allan::overlapping_adev(y, 20.0, grid);
  double peak = 0, tau_peak = 0;
  for (const allan::Point& p : adev)
    if (p.value > peak) peak = p.value, tau_peak = p.tau_s;
  EXPECT_NEAR(peak / (0.664 * 1e-3), 1.0, 0.08);
  EXPECT_NEAR(tau_peak, 1.89, 0.6);  // the hump sits near 1.89 T_c
}
