// The sensor health model inside the pipeline (issue 12): each detector, the
// state machine, the offsets, adaptive noise, and the exclusion figures of
// SPEC §8 on seeded simulator runs (statistical facts with margin, not
// timings; tests/bench/report_health prints the full-length figures).
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "alloc_counter.hpp"
#include "health_experiments.hpp"
#include "imufuse/fusion/array_simulator.hpp"
#include "imufuse/fusion/pipeline.hpp"
#include "imufuse/fusion/simulated_pipeline.hpp"

using namespace imufuse::fusion;
using imufuse::test::paper_sigma;
using imufuse::test::run_fault;

namespace {

constexpr double kFs = 200;

SimulatorConfig paper_array(std::uint64_t seed = 1) {
  SimulatorConfig sc;
  sc.seed = seed;
  sc.sensors = paper_table1_sensors();
  return sc;
}

// Runs the simulator through a pipeline; `each(k, sample, fused, pipeline)`
// may edit the sample before it is processed (return value unused).
template <class Edit, class Check>
void run(const SimulatorConfig& sc, const PipelineConfig& pc, int samples, Edit&& edit, Check&& check) {
  ArraySimulator sim(sc);
  Pipeline p;
  ASSERT_EQ(p.configure(pc), PipelineError::None);
  ArraySample a;
  Truth t;
  FusedSample f;
  for (int k = 0; k < samples; ++k) {
    sim.next(a, t);
    edit(k, a);
    p.process(a, f);
    check(k, f, p);
  }
}

bool uses(const FusedSample& f, int c, int sensor) { return (f.used_per_channel[c] >> sensor) & 1u; }

}  // namespace

TEST(SensorHealth, DeadSensorIsOutInTheSameSampleAndExcludedAfterMissingSamples) {
  for (int i = 0; i < 4; ++i) {
    auto r = run_fault({i, Fault::Kind::Dead, 0, 5.0}, 6, 1);
    EXPECT_EQ(r.out, 0) << i;
    EXPECT_EQ(r.excluded, SensorHealthConfig{}.missing_samples - 1) << i;
    EXPECT_FALSE(r.gap) << i;
    EXPECT_EQ(r.other_exclusions, 0) << i;
  }
}

TEST(SensorHealth, ShortDropoutReturnsAtOnceLongOneRecovers) {
  const SimulatorConfig sc = paper_array();
  const PipelineConfig pc = pipeline_config_for(sc, Method::Kf, 10);
  const int recover = pc.gate.recover_samples;
  // Sensor 2 gives nothing for 3 samples at 1000, and for 10 at 2000.
  auto gone = [](int k) { return (k >= 1000 && k < 1003) || (k >= 2000 && k < 2010); };
  run(sc, pc, 2600, [&](int k, ArraySample& a) { if (gone(k)) a.sensor[2].valid = 0; },
      [&](int k, const FusedSample& f, const Pipeline& p) {
        ASSERT_EQ(f.valid, kAllChannels) << k;
        const ChannelHealth& h = p.health(2).channel[0];
        if (gone(k)) {
          EXPECT_FALSE(uses(f, 0, 2)) << k;
          EXPECT_EQ(h.reason, HealthReason::Missing) << k;
        } else if (k >= 1003 && k < 2000) {
          EXPECT_TRUE(uses(f, 0, 2)) << k;  // a short dropout: back at once
        } else if (k >= 2010 && k < 2010 + recover - 1) {
          EXPECT_EQ(h.state, HealthState::Recovering) << k;
          EXPECT_FALSE(uses(f, 0, 2)) << k;
        } else if (k >= 2010 + recover + 1) {
          EXPECT_EQ(h.state, HealthState::Ok) << k;
          EXPECT_TRUE(uses(f, 0, 2)) << k;
        }
        if (k == 2005) {
          EXPECT_EQ(h.state, HealthState::Excluded);
        }
        if (k == 1001) {
          EXPECT_EQ(h.state, HealthState::Suspect);
        }
      });
}

TEST(SensorHealth, StuckSensorExcludedWithinFiftySamplesWholeSampleOrOneTriad) {
  // A whole sample frozen (the simulator's stuck fault).
  for (int i = 0; i < 4; ++i) {
    auto r = run_fault({i, Fault::Kind::Stuck, 0, 5.0}, 6, 2);
    EXPECT_EQ(r.excluded, SensorHealthConfig{}.stuck_samples - 1) << i;  // the 25th identical triad
    EXPECT_LE(r.excluded, 50);
    EXPECT_FALSE(r.gap);
    EXPECT_EQ(r.other_exclusions, 0) << i;
  }
  // One triad frozen: only that sensor type goes; the data moving again
  // brings it back through recovering.
  const SimulatorConfig sc = paper_array(3);
  const PipelineConfig pc = pipeline_config_for(sc, Method::Kf, 10);
  Vec3 frozen{};
  run(sc, pc, 2000,
      [&](int k, ArraySample& a) {
        if (k == 1000) frozen = a.sensor[1].gyro;
        if (k >= 1000 && k < 1300) a.sensor[1].gyro = frozen;
      },
      [&](int k, const FusedSample& f, const Pipeline& p) {
        ASSERT_EQ(f.valid, kAllChannels);
        const SensorHealth& h = p.health(1);
        if (k >= 1024 && k < 1300) {
          for (int c = 0; c < 3; ++c) EXPECT_FALSE(uses(f, c, 1)) << k;
          for (int c = 3; c < 6; ++c) EXPECT_TRUE(uses(f, c, 1)) << k;
          EXPECT_EQ(h.state, HealthState::Excluded);
          EXPECT_EQ(h.reason, HealthReason::Stuck);
        }
        if (k >= 1300 && k < 1300 + pc.gate.recover_samples - 1) {
          EXPECT_EQ(h.state, HealthState::Recovering) << k;
        }
        if (k >= 1300 + pc.gate.recover_samples + 1) {
          EXPECT_EQ(h.state, HealthState::Ok) << k;
        }
      });
}

TEST(SensorHealth, FiveSigmaStepOnOneAxisExcludedWithinTwentySamples) {
  for (int i = 0; i < 4; ++i)
    for (int c = 0; c < kChannels; ++c) {
      Fault f{i, Fault::Kind::Step, 5 * paper_sigma(i, c), 5.0, c};
      auto r = run_fault(f, 6, static_cast<std::uint64_t>(10 * i + c + 1));
      EXPECT_LE(r.excluded, 20) << i << " " << c;
      EXPECT_GE(r.excluded, 0) << i << " " << c;
      EXPECT_GE(r.out, 0);
      EXPECT_LE(r.out, r.excluded);  // suspect: out of the fusion before it is excluded
      EXPECT_FALSE(r.gap);
      EXPECT_EQ(r.other_exclusions, 0) << i << " " << c;
    }
}

TEST(SensorHealth, ThreeSigmaStepOnOneAxisExcludedWithinTwoHundredSamples) {
  for (int i = 0; i < 4; ++i)
    for (int c = 0; c < kChannels; ++c) {
      Fault f{i, Fault::Kind::Step, 3 * paper_sigma(i, c), 5.0, c};
      auto r = run_fault(f, 7, static_cast<std::uint64_t>(10 * i + c + 101));
      EXPECT_LE(r.excluded, 200) << i << " " << c;
      EXPECT_GE(r.excluded, 0) << i << " " << c;
      EXPECT_FALSE(r.gap);
      EXPECT_EQ(r.other_exclusions, 0) << i << " " << c;
    }
}

TEST(SensorHealth, RampOnOneAxisIsExcluded) {
  Fault f{3, Fault::Kind::Ramp, paper_sigma(3, 4), 5.0, 4};  // one sigma per second on accel y
  auto r = run_fault(f, 15, 4);
  EXPECT_GE(r.excluded, 0);
  EXPECT_LE(r.excluded, 5 * 200);
  EXPECT_FALSE(r.gap);
  EXPECT_EQ(r.other_exclusions, 0);
}

TEST(SensorHealth, NoFalseExclusionInTenMinutesOfHealthyData) {
  // The report runs the full hour on several seeds.
  auto r = imufuse::test::healthy_run(600, 5);
  EXPECT_EQ(r.exclusions, 0u);
  EXPECT_EQ(r.suspects, 0u);
  EXPECT_FALSE(r.gap);
  EXPECT_LT(r.worst_residual, 7.0);
}

TEST(SensorHealth, NoisierSensorIsWeightedDownNotExcluded) {
  // The paper's Table 3 case learned, not configured: sensor 0 3.4x noisier.
  auto r = imufuse::test::noise_raise(3.4, 20, 20, 900, 10, 6);
  double mean = 0;
  for (int c = 0; c < kChannels; ++c) {
    EXPECT_NEAR(r.kf_vs_bound[c], 1.0, 0.06) << c;  // one channel's Allan fit scatters ~2 % at 15 min
    EXPECT_GE(r.lowpass_vs_kf[c], 1.5) << c;
    EXPECT_NEAR(r.noise_ratio[c], 3.4, 0.4) << c;
    EXPECT_GT(r.fixed_vs_bound[c], r.kf_vs_bound[c]) << c;  // adaptation is what gets there
    mean += r.kf_vs_bound[c] / kChannels;
  }
  EXPECT_NEAR(mean, 1.0, 0.03);
  EXPECT_EQ(r.noisy_exclusions, 0u);
  EXPECT_FALSE(r.gap);
}

TEST(SensorHealth, BiasGoneMeansRecoveringThenOk) {
  const SimulatorConfig sc = paper_array(7);
  const PipelineConfig pc = pipeline_config_for(sc, Method::Kf, 10);
  const double step = 20 * paper_sigma(0, 3);
  int excluded_at = -1, recovering_at = -1, ok_at = -1;
  run(sc, pc, 3000, [&](int k, ArraySample& a) { if (k >= 1000 && k < 1500) a.sensor[0].accel[0] += step; },
      [&](int k, const FusedSample& f, const Pipeline& p) {
        ASSERT_EQ(f.valid, kAllChannels);
        const ChannelHealth& h = p.health(0).channel[3];
        if (h.state == HealthState::Excluded && excluded_at < 0) excluded_at = k;
        if (h.state == HealthState::Recovering && recovering_at < 0) recovering_at = k;
        if (recovering_at >= 0 && h.state == HealthState::Ok && ok_at < 0) ok_at = k;
        if (k > 1005 && k < 1500) {
          EXPECT_FALSE(uses(f, 3, 0)) << k;
        }
        EXPECT_TRUE(uses(f, 4, 0)) << k;  // the other channels of that sensor stay in
      });
  EXPECT_GE(excluded_at, 1000);
  EXPECT_LE(excluded_at, 1010);
  EXPECT_GE(recovering_at, 1500);
  EXPECT_LE(recovering_at, 1530);
  EXPECT_EQ(ok_at, recovering_at + pc.gate.recover_samples);
}

TEST(SensorHealth, UncalibratedOffsetsAreLearnedAndDropoutsDoNotJump) {
  SimulatorConfig sc = paper_array(8);
  // Zero-rate offsets of uncalibrated parts: a hundred sigmas and more.
  const double offsets[4] = {0.3, -0.25, 0.1, 0.4};
  for (int i = 0; i < 4; ++i) {
    sc.sensors[static_cast<std::size_t>(i)].gyro.bias = {offsets[i], -offsets[i], 0.5 * offsets[i]};
    sc.sensors[static_cast<std::size_t>(i)].accel.bias = {0.2 * offsets[i], 0, -0.3 * offsets[i]};
  }
  const PipelineConfig pc = pipeline_config_for(sc, Method::Kf, 10);
  double before = 0, worst_jump = 0;
  run(sc, pc, 12000, [&](int k, ArraySample& a) { if (k % 1000 == 999) a.sensor[k / 1000 % 4].valid = 0; },
      [&](int k, const FusedSample& f, const Pipeline& p) {
        ASSERT_EQ(f.valid, kAllChannels);
        if (k > 2000 && k % 1000 == 999) worst_jump = std::max(worst_jump, std::abs(f.gyro[0] - before));
        before = f.gyro[0];
        for (int i = 0; i < 4; ++i) ASSERT_NE(p.health(i).state, HealthState::Excluded) << k << " " << i;
      });
  // Without the offsets, dropping sensor 3 moves z_T by about w_3 (o_3 - mean of the others)
  // = 0.09 rad/s, 0.024 after the 10 Hz filter; with them only the noise of one step moves it.
  EXPECT_LT(worst_jump, 4e-3);
}

TEST(SensorHealth, MotionWithScaleErrorsIsNotAFault) {
  SimulatorConfig sc = paper_array(9);
  sc.profile.kind = MotionProfile::Kind::Oscillate;
  sc.profile.amplitude = 90 * 3.14159265358979 / 180;
  sc.profile.period_s = 2;
  sc.sensors[0].gyro.scale_error = {0.02, 0.02, 0.02};   // 2 %: ~10 sigma at the peaks
  sc.sensors[2].gyro.scale_error = {-0.01, -0.01, -0.01};
  const PipelineConfig pc = pipeline_config_for(sc, Method::Kf, 10);
  run(sc, pc, 12000, [](int, ArraySample&) {},
      [&](int k, const FusedSample& f, const Pipeline& p) {
        ASSERT_EQ(f.valid, kAllChannels);
        for (int i = 0; i < 4; ++i) ASSERT_EQ(p.health(i).counters.excluded, 0u) << k << " " << i;
      });
}

TEST(SensorHealth, SaturationOfEverySensorIsMotionOneAloneIsAFault) {
  const SimulatorConfig sc = paper_array(10);
  PipelineConfig pc = pipeline_config_for(sc, Method::Kf, 10);
  const double rail = sc.gyro_full_scale;
  run(sc, pc, 1600,
      [&](int k, ArraySample& a) {
        if (k >= 500 && k < 520)
          for (int i = 0; i < 4; ++i) a.sensor[i].gyro[1] = rail;  // all at the rail: a fast turn
        if (k >= 1000) a.sensor[3].gyro[2] = -rail;               // one pegged there: a fault
      },
      [&](int k, const FusedSample& f, const Pipeline& p) {
        if (k >= 500 && k < 520) {
          EXPECT_EQ(f.valid & 0b010, 0) << k;  // nothing to fuse
        }
        if (k >= 520 && k < 1000) {
          EXPECT_EQ(f.valid, kAllChannels) << k;
          EXPECT_EQ(f.used_per_channel[1], 0b1111u) << k;  // all back at once, none excluded
        }
        if (k >= 1000) {
          EXPECT_FALSE(uses(f, 2, 3)) << k;
          EXPECT_EQ(f.valid, kAllChannels) << k;
        }
        if (k >= 1000 + pc.gate.saturated_samples - 1) {
          EXPECT_EQ(p.health(3).channel[2].state, HealthState::Excluded) << k;
          EXPECT_EQ(p.health(3).channel[2].reason, HealthReason::Saturated) << k;
        }
      });
}

TEST(SensorHealth, ReadmitLearnsAPermanentOffsetAgain) {
  const SimulatorConfig sc = paper_array(11);
  const PipelineConfig pc = pipeline_config_for(sc, Method::Kf, 10);
  ArraySimulator sim(sc);
  Pipeline p;
  ASSERT_EQ(p.configure(pc), PipelineError::None);
  ArraySample a;
  Truth t;
  FusedSample f;
  for (int k = 0; k < 3000; ++k) {
    sim.next(a, t);
    if (k >= 1000) a.sensor[1].gyro[2] += 0.05;  // a shock moved its offset for good
    p.process(a, f);
    if (k == 2000) {
      EXPECT_EQ(p.health(1).channel[2].state, HealthState::Excluded);
      p.readmit(1);
    }
  }
  EXPECT_EQ(p.health(1).state, HealthState::Ok);
  EXPECT_TRUE(uses(f, 2, 1));
  EXPECT_NEAR(p.health(1).channel[2].offset, 0.05, 0.01);
}

TEST(SensorHealth, PerSamplePathDoesNotAllocate) {
  SimulatorConfig sc = paper_array(12);
  sc.faults.push_back({0, Fault::Kind::Noise, 3.4, 3.0});                     // pushes new weights
  sc.faults.push_back({1, Fault::Kind::Step, 10 * paper_sigma(1, 0), 4.0, 0});  // inconsistency
  sc.faults.push_back({2, Fault::Kind::Dead, 0, 6.0});                         // missing
  sc.faults.push_back({3, Fault::Kind::Ramp, 0.05, 8.0, 5});
  ArraySimulator sim(sc);
  std::vector<ArraySample> in(2400);
  Truth t;
  for (auto& s : in) sim.next(s, t);
  for (std::size_t k = 1000; k < 1100; ++k) in[k].sensor[3].gyro = in[1000].sensor[3].gyro;  // stuck triad
  Pipeline p;
  PipelineConfig pc = pipeline_config_for(sc, Method::Kf, 10);
  pc.gate.outlier_sigma = 9;
  ASSERT_EQ(p.configure(pc), PipelineError::None);
  FusedSample out;
  p.process(in[0], out);
  const auto before = imufuse::test::allocation_count();
  for (std::size_t k = 1; k < in.size(); ++k) p.process(in[k], out);
  EXPECT_EQ(imufuse::test::allocation_count(), before);
  // Every path ran: exclusions for three causes and adapted weights.
  EXPECT_GT(p.health(1).counters.inconsistent, 0u);
  EXPECT_GT(p.health(2).counters.missing, 0u);
  EXPECT_GT(p.health(3).counters.stuck, 0u);
  EXPECT_GT(p.health(0).channel[0].noise_variance_in_use, 4 * p.health(1).channel[0].noise_variance_in_use);
}

TEST(SensorHealth, OffWhenAskedAndConfigChecked) {
  const SimulatorConfig sc = paper_array(13);
  PipelineConfig pc = pipeline_config_for(sc, Method::Kf, 10);
  pc.gate.inconsistency_sigma = 0;
  pc.gate.adaptive_noise = false;
  // With the checks off nothing is learned and a step stays in.
  run(sc, pc, 1500, [&](int k, ArraySample& a) { if (k >= 1000) a.sensor[0].gyro[0] += 0.05; },
      [&](int, const FusedSample& f, const Pipeline& p) {
        EXPECT_EQ(f.used_per_channel[0], 0b1111u);
        EXPECT_EQ(p.health(0).channel[0].offset, 0.0);
      });
  Pipeline p;
  for (auto bad : {+[](SensorHealthConfig& g) { g.missing_samples = 0; },
                   +[](SensorHealthConfig& g) { g.inconsistency_sigma = -1; },
                   +[](SensorHealthConfig& g) { g.scale_tolerance = 2; },
                   +[](SensorHealthConfig& g) { g.offset_tau_s = 0; },
                   +[](SensorHealthConfig& g) { g.recover_samples = -1; }}) {
    PipelineConfig c = pipeline_config_for(sc, Method::Kf, 10);
    bad(c.gate);
    EXPECT_EQ(p.configure(c), PipelineError::Health);
    EXPECT_NE(health_config_error(c), nullptr);
  }
  EXPECT_STREQ(health_state_name(HealthState::Recovering), "recovering");
  EXPECT_STREQ(health_reason_name(HealthReason::Inconsistent), "inconsistent");
}
