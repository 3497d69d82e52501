// Prints the sensor-exclusion rows of SPEC §8 and issue 12 (a report, not a
// timing benchmark), each beside its target; exit status 0 only when every
// target is met:
//   build/main/tests/bench/report_health [--seconds S] [--seeds K]
// The simulated array has the paper's Table 1 noise at 200 Hz; the pipeline
// runs its default health settings. Latencies are the worst over every
// sensor, channel and seed; --seconds is the length of each healthy run.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "health_experiments.hpp"

using imufuse::fusion::Fault;
using imufuse::test::FaultRun;

namespace {

bool g_all_met = true;

void row(const char* what, const char* value, const char* target, bool met) {
  std::printf("  %-58s %-26s target %-12s %s\n", what, value, target, met ? "met" : "NOT MET");
  g_all_met &= met;
}

struct Latencies {
  std::vector<int> out, excluded;
  bool gap = false;
  int other_exclusions = 0;
  int never = 0;

  void add(const FaultRun& r) {
    if (r.excluded < 0) ++never;
    out.push_back(r.out < 0 ? 1 << 30 : r.out);
    excluded.push_back(r.excluded < 0 ? 1 << 30 : r.excluded);
    gap |= r.gap;
    other_exclusions += r.other_exclusions;
  }
  static int median(std::vector<int> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  }
  static int worst(const std::vector<int>& v) { return *std::max_element(v.begin(), v.end()); }
};

const char* kChannelNames[6] = {"gyro_x", "gyro_y", "gyro_z", "accel_x", "accel_y", "accel_z"};

}  // namespace

int main(int argc, char** argv) {
  double seconds = 3600;
  int seeds = 3;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--seconds") && i + 1 < argc) seconds = std::atof(argv[++i]);
    else if (!std::strcmp(argv[i], "--seeds") && i + 1 < argc) seeds = std::atoi(argv[++i]);
    else {
      std::fprintf(stderr, "usage: report_health [--seconds S] [--seeds K]\n");
      return std::strcmp(argv[i], "--help") ? 64 : 0;
    }
  }
  if (!(seconds >= 60) || seeds < 1) {
    std::fprintf(stderr, "report_health: need --seconds >= 60 and --seeds >= 1\n");
    return 64;
  }
  std::printf("Sensor health (SPEC §8, issue 12): simulated paper array, 200 Hz, default health settings,\n"
              "%d seed(s); latencies in samples from the fault's first sample, worst case over sensors,\n"
              "channels and seeds\n", seeds);
  char v[96];

  // Whole-sensor faults.
  Latencies dead, stuck;
  for (int s = 1; s <= seeds; ++s)
    for (int i = 0; i < 4; ++i) {
      dead.add(imufuse::test::run_fault({i, Fault::Kind::Dead, 0, 10.0}, 12, static_cast<std::uint64_t>(s)));
      stuck.add(imufuse::test::run_fault({i, Fault::Kind::Stuck, 0, 10.0}, 12, static_cast<std::uint64_t>(s)));
    }
  std::printf("dead and stuck sensors:\n");
  std::snprintf(v, sizeof v, "%d (excluded after %d)", Latencies::worst(dead.out), Latencies::worst(dead.excluded));
  row("dead sensor out of the fusion", v, "0 (same)", Latencies::worst(dead.out) == 0);
  std::snprintf(v, sizeof v, "%d (median %d)", Latencies::worst(stuck.excluded), Latencies::median(stuck.excluded));
  row("stuck sensor excluded", v, "<= 50", Latencies::worst(stuck.excluded) <= 50);

  // A bias step on one axis of one sensor, in that sensor's per-sample sigmas.
  std::printf("bias step on one channel of one sensor (sigma_i = N_i sqrt(fs)):\n");
  Latencies step5, step3, ramp;
  for (int s = 1; s <= seeds; ++s)
    for (int i = 0; i < 4; ++i)
      for (int c = 0; c < 6; ++c) {
        const double sigma = imufuse::test::paper_sigma(i, c);
        const auto seed = static_cast<std::uint64_t>(100 * s + 10 * i + c);
        step5.add(imufuse::test::run_fault({i, Fault::Kind::Step, 5 * sigma, 10.0, c}, 12, seed));
        step3.add(imufuse::test::run_fault({i, Fault::Kind::Step, 3 * sigma, 10.0, c}, 12, seed));
        ramp.add(imufuse::test::run_fault({i, Fault::Kind::Ramp, sigma, 10.0, c}, 20, seed));
      }
  std::snprintf(v, sizeof v, "%d (median %d, out after %d)", Latencies::worst(step5.excluded),
                Latencies::median(step5.excluded), Latencies::worst(step5.out));
  row("5 sigma_i step excluded", v, "<= 20", Latencies::worst(step5.excluded) <= 20);
  std::snprintf(v, sizeof v, "%d (median %d, out after %d)", Latencies::worst(step3.excluded),
                Latencies::median(step3.excluded), Latencies::worst(step3.out));
  row("3 sigma_i step excluded", v, "<= 200", Latencies::worst(step3.excluded) <= 200);
  std::snprintf(v, sizeof v, "%d (median %d)", Latencies::worst(ramp.excluded), Latencies::median(ramp.excluded));
  row("ramp of 1 sigma_i per second excluded (for information)", v, "-", true);
  std::snprintf(v, sizeof v, "%d", dead.other_exclusions + stuck.other_exclusions + step5.other_exclusions +
                                       step3.other_exclusions + ramp.other_exclusions);
  row("other sensors or channels excluded in those runs", v, "0",
      dead.other_exclusions + stuck.other_exclusions + step5.other_exclusions + step3.other_exclusions +
              ramp.other_exclusions == 0);
  const bool gap = dead.gap || stuck.gap || step5.gap || step3.gap || ramp.gap;
  row("samples without output on some channel, every fault run", gap ? "some" : "none", "none", !gap);

  // Healthy data.
  std::printf("healthy array, %.0f s per seed:\n", seconds);
  std::uint64_t exclusions = 0, suspects = 0, samples = 0;
  double worst = 0;
  bool healthy_gap = false;
  for (int s = 1; s <= seeds; ++s) {
    auto r = imufuse::test::healthy_run(seconds, static_cast<std::uint64_t>(s));
    exclusions += r.exclusions;
    suspects += r.suspects;
    samples += r.samples;
    worst = std::max(worst, r.worst_residual);
    healthy_gap |= r.gap;
  }
  std::snprintf(v, sizeof v, "%llu in %llu samples", static_cast<unsigned long long>(exclusions),
                static_cast<unsigned long long>(samples));
  row("false exclusions (4 sensors x 6 channels)", v, "0", exclusions == 0);
  std::snprintf(v, sizeof v, "%llu", static_cast<unsigned long long>(suspects));
  row("suspects (out for a few samples, for information)", v, "-", true);
  std::snprintf(v, sizeof v, "%.2f", worst);
  row("largest filtered residual |mu|/s (alarm at 7)", v, "-", true);
  row("samples without output", healthy_gap ? "some" : "none", "none", !healthy_gap);

  // The paper's Table 3 case, learned instead of configured.
  std::printf("sensor 0's noise raised 3.4x at t = 60 s, the pipeline told the noise before; the 1800 s\n"
              "after a 30 s settle, BW 10 Hz, median of %d seed(s):\n", seeds);
  std::vector<imufuse::test::NoiseRaise> runs;
  for (int s = 1; s <= seeds; ++s) runs.push_back(imufuse::test::noise_raise(3.4, 60, 30, 1800, 10, static_cast<std::uint64_t>(s)));
  auto median_of = [&](auto field, int c) {
    std::vector<double> x;
    for (const auto& r : runs) x.push_back((r.*field)[static_cast<std::size_t>(c)]);
    std::sort(x.begin(), x.end());
    return x[x.size() / 2];
  };
  using imufuse::test::NoiseRaise;
  std::printf("  %-8s %-18s %-15s %-20s %-18s %-16s\n", "channel", "kf / bound(new N)", "no adaptation",
              "told the new noise", "avg-lowpass / kf", "sensor 0 N in use");
  double worst_bound = 0, worst_lowpass = 1e9;
  std::uint64_t noisy_exclusions = 0, noisy_suspects = 0;
  bool noise_gap = false;
  for (const auto& r : runs) {
    noisy_exclusions += r.noisy_exclusions;
    noisy_suspects += r.noisy_suspects;
    noise_gap |= r.gap;
  }
  for (int c = 0; c < 6; ++c) {
    const double kf = median_of(&NoiseRaise::kf_vs_bound, c), lowpass = median_of(&NoiseRaise::lowpass_vs_kf, c);
    std::printf("  %-8s %-18.4f %-15.4f %-20.4f %-18.3f %.2fx\n", kChannelNames[c], kf,
                median_of(&NoiseRaise::fixed_vs_bound, c), median_of(&NoiseRaise::oracle_vs_bound, c), lowpass,
                median_of(&NoiseRaise::noise_ratio, c));
    worst_bound = std::max(worst_bound, std::abs(kf - 1));
    worst_lowpass = std::min(worst_lowpass, lowpass);
  }
  std::snprintf(v, sizeof v, "within %.1f %%", 100 * worst_bound);
  row("fused density vs the bound for the new noise, every channel", v, "within 5 %", worst_bound <= 0.05);
  std::snprintf(v, sizeof v, "%.3f (worst channel)", worst_lowpass);
  row("sigma average-lowpass / sigma kf", v, ">= 1.5", worst_lowpass >= 1.5);
  std::snprintf(v, sizeof v, "%llu (suspected %llu)", static_cast<unsigned long long>(noisy_exclusions),
                static_cast<unsigned long long>(noisy_suspects));
  row("exclusions of the noisier sensor, all seeds", v, "0", noisy_exclusions == 0);
  row("samples without output", noise_gap ? "some" : "none", "none", !noise_gap);

  std::printf("%s\n", g_all_met ? "all targets met" : "SOME TARGETS NOT MET");
  return g_all_met ? 0 : 1;
}
