#include "health_experiments.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include "imufuse/fusion/allan.hpp"
#include "imufuse/fusion/pipeline.hpp"
#include "imufuse/fusion/simulated_pipeline.hpp"

namespace imufuse::test {

using namespace fusion;

namespace {

SimulatorConfig paper_array(std::uint64_t seed) {
  SimulatorConfig sc;
  sc.seed = seed;
  sc.sensors = paper_table1_sensors();
  return sc;
}

double truth_of(const Truth& t, int c) { return c < kAxes ? t.gyro[c] : t.accel[c - kAxes]; }

double fitted_density(const std::vector<double>& x, double fs) {
  auto ms = allan::cluster_sizes(x.size(), allan::TauGrid::Octave);
  return allan::fit_noise(allan::overlapping_adev(x, fs, ms)).N;
}

double stddev(const std::vector<double>& x) {
  double m = 0, v = 0;
  for (double e : x) m += e;
  m /= static_cast<double>(x.size());
  for (double e : x) v += (e - m) * (e - m);
  return std::sqrt(v / static_cast<double>(x.size() - 1));
}

double noise_density(const SensorModel& m, int c) {
  return c < kAxes ? m.gyro.noise_density[c] : m.accel.noise_density[c - kAxes];
}

std::uint64_t total_exclusions(const Pipeline& p) {
  std::uint64_t n = 0;
  for (int i = 0; i < p.n_sensors(); ++i) n += p.health(i).counters.excluded;
  return n;
}

}  // namespace

double paper_sigma(int sensor, int channel, double rate_hz) {
  static const std::vector<SensorModel> sensors = paper_table1_sensors();
  return noise_density(sensors[static_cast<std::size_t>(sensor)], channel) * std::sqrt(rate_hz);
}

FaultRun run_fault(const Fault& fault, double seconds, std::uint64_t seed) {
  SimulatorConfig sc = paper_array(seed);
  sc.faults.push_back(fault);
  ArraySimulator sim(sc);
  Pipeline p;
  p.configure(pipeline_config_for(sc, Method::Kf, 10));
  const auto n = static_cast<std::uint64_t>(seconds * sc.rate_hz);
  const auto start = static_cast<std::uint64_t>(std::ceil(fault.t_s * sc.rate_hz - 1e-6));
  const std::uint8_t faulted = fault.channel < 0 ? kAllChannels : static_cast<std::uint8_t>(1u << fault.channel);
  const std::uint32_t me = 1u << fault.sensor;
  FaultRun r;
  ArraySample a;
  Truth t;
  FusedSample f;
  std::array<std::array<HealthState, kChannels>, kMaxSensors> before{};
  for (std::uint64_t k = 0; k < n; ++k) {
    sim.next(a, t);
    p.process(a, f);
    r.gap |= f.valid != kAllChannels;
    // Exclusions of anything but the faulted channels of the faulted sensor are false ones.
    for (int i = 0; i < 4; ++i)
      for (int c = 0; c < kChannels; ++c) {
        const HealthState s = p.health(i).channel[c].state;
        const bool mine = i == fault.sensor && ((faulted >> c) & 1u);
        if (s == HealthState::Excluded && before[i][c] != HealthState::Excluded && !mine) ++r.other_exclusions;
        before[i][c] = s;
      }
    if (k < start) continue;
    const int since = static_cast<int>(k - start);
    bool out = true, excluded = true;
    for (int c = 0; c < kChannels; ++c) {
      if (!((faulted >> c) & 1u)) continue;
      out &= !(f.used_per_channel[c] & me);
      excluded &= p.health(fault.sensor).channel[c].state == HealthState::Excluded;
    }
    if (out && r.out < 0) r.out = since;
    if (excluded && r.excluded < 0) r.excluded = since;
  }
  return r;
}

HealthyRun healthy_run(double seconds, std::uint64_t seed) {
  SimulatorConfig sc = paper_array(seed);
  ArraySimulator sim(sc);
  Pipeline p;
  p.configure(pipeline_config_for(sc, Method::Kf, 10));
  HealthyRun r;
  r.samples = static_cast<std::uint64_t>(seconds * sc.rate_hz);
  ArraySample a;
  Truth t;
  FusedSample f;
  for (std::uint64_t k = 0; k < r.samples; ++k) {
    sim.next(a, t);
    p.process(a, f);
    r.gap |= f.valid != kAllChannels;
    for (int i = 0; i < 4; ++i)
      for (const ChannelHealth& h : p.health(i).channel)
        if (h.checked) r.worst_residual = std::max(r.worst_residual, std::abs(h.residual()));
  }
  for (int i = 0; i < 4; ++i) r.suspects += p.health(i).counters.suspected;
  r.exclusions = total_exclusions(p);
  return r;
}

NoiseRaise noise_raise(double factor, double t_fault, double settle_s, double seconds, double bandwidth_hz,
                       std::uint64_t seed) {
  SimulatorConfig sc = paper_array(seed);
  Fault noisy;
  noisy.sensor = 0;
  noisy.kind = Fault::Kind::Noise;
  noisy.value = factor;
  noisy.t_s = t_fault;
  sc.faults.push_back(noisy);
  // The pipelines are told the noise before the fault only.
  const PipelineConfig kf = pipeline_config_for(sc, Method::Kf, bandwidth_hz);
  PipelineConfig fixed = kf;
  fixed.gate.adaptive_noise = false;
  PipelineConfig oracle = fixed;
  for (int c = 0; c < kChannels; ++c) oracle.noise_density[0][c] *= factor;
  const PipelineConfig lowpass = pipeline_config_for(sc, Method::AverageLowpass, bandwidth_hz);
  Pipeline pk, pf, po, pl;
  pk.configure(kf);
  pf.configure(fixed);
  po.configure(oracle);
  pl.configure(lowpass);

  ArraySimulator sim(sc);
  const auto skip = static_cast<std::uint64_t>((t_fault + settle_s) * sc.rate_hz);
  const auto n = static_cast<std::size_t>(seconds * sc.rate_hz);
  std::array<std::vector<double>, kChannels> ek, ef, eo, el;
  for (int c = 0; c < kChannels; ++c) {
    ek[c].reserve(n);
    ef[c].reserve(n);
    eo[c].reserve(n);
    el[c].reserve(n);
  }
  NoiseRaise r;
  ArraySample a;
  Truth t;
  FusedSample fk, ff, fo, fl;
  for (std::uint64_t k = 0; k < skip + n; ++k) {
    sim.next(a, t);
    pk.process(a, fk);
    pf.process(a, ff);
    po.process(a, fo);
    pl.process(a, fl);
    r.gap |= fk.valid != kAllChannels;
    if (k < skip) continue;
    for (int c = 0; c < kChannels; ++c) {
      const double x = truth_of(t, c);
      ek[c].push_back(fk.channel(c) - x);
      ef[c].push_back(ff.channel(c) - x);
      eo[c].push_back(fo.channel(c) - x);
      el[c].push_back(fl.channel(c) - x);
    }
  }
  for (int c = 0; c < kChannels; ++c) {
    double info = 0;
    for (std::size_t i = 0; i < sc.sensors.size(); ++i) {
      const double nd = noise_density(sc.sensors[i], c) * (i == 0 ? factor : 1.0);
      info += 1 / (nd * nd);
    }
    const double bound = 1 / std::sqrt(info);
    r.kf_vs_bound[c] = fitted_density(ek[c], sc.rate_hz) / bound;
    r.fixed_vs_bound[c] = fitted_density(ef[c], sc.rate_hz) / bound;
    r.oracle_vs_bound[c] = fitted_density(eo[c], sc.rate_hz) / bound;
    r.lowpass_vs_kf[c] = stddev(el[c]) / stddev(ek[c]);
    r.noise_ratio[c] = pk.health(0).channel[c].noise_density_in_use(sc.rate_hz) / noise_density(sc.sensors[0], c);
  }
  r.noisy_exclusions = pk.health(0).counters.excluded;
  r.noisy_suspects = pk.health(0).counters.suspected;
  return r;
}

}  // namespace imufuse::test
