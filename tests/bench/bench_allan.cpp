// SPEC §8: overlapping ADEV of 17.28 M samples (24 h at 200 Hz) on the
// octave tau grid within 2 s on this machine. Wall time, median of 5 runs.
#include <benchmark/benchmark.h>

#include <random>
#include <vector>

#include "imufuse/fusion/allan.hpp"

namespace allan = imufuse::fusion::allan;

namespace {

const std::vector<double>& day_at_200hz() {
  static const std::vector<double> y = [] {
    std::vector<double> v(17'280'000);
    std::mt19937_64 rng(2024);
    std::normal_distribution<double> g(0.0, 2.7e-3);  // ~paper gyro ARW at 200 Hz, rad/s
    // A bias as large as a MEMS gyro's keeps the large-mean path honest.
    for (auto& x : v) x = 0.02 + g(rng);
    return v;
  }();
  return y;
}

void BM_OverlappingAdevDayOctave(benchmark::State& state) {
  const auto& y = day_at_200hz();
  const auto ms = allan::cluster_sizes(y.size(), allan::TauGrid::Octave);
  for (auto _ : state) {
    auto pts = allan::overlapping_adev(y, 200.0, ms);
    benchmark::DoNotOptimize(pts.data());
    benchmark::ClobberMemory();
  }
  state.counters["taus"] = static_cast<double>(ms.size());
  state.counters["samples/s"] = benchmark::Counter(
      static_cast<double>(y.size()), benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_OverlappingAdevDayOctave)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(1)
    ->Repetitions(5)
    ->ReportAggregatesOnly(true);

// The same with one work array for every call, as `imufuse allan` gives each
// of its threads: without the 138 MB of fresh pages per call.
void BM_OverlappingAdevDayOctaveReusedWork(benchmark::State& state) {
  const auto& y = day_at_200hz();
  const auto ms = allan::cluster_sizes(y.size(), allan::TauGrid::Octave);
  std::vector<double> work(y.size() + 1);
  for (auto _ : state) {
    auto pts = allan::overlapping_adev(y, 200.0, ms, work);
    benchmark::DoNotOptimize(pts.data());
    benchmark::ClobberMemory();
  }
  state.counters["samples/s"] = benchmark::Counter(
      static_cast<double>(y.size()), benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_OverlappingAdevDayOctaveReusedWork)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(1)
    ->Repetitions(5)
    ->ReportAggregatesOnly(true);

void BM_NoiseFitDayOctave(benchmark::State& state) {
  const auto& y = day_at_200hz();
  const auto ms = allan::cluster_sizes(y.size(), allan::TauGrid::Octave);
  const auto pts = allan::overlapping_adev(y, 200.0, ms);
  for (auto _ : state) benchmark::DoNotOptimize(allan::fit_noise(pts));
}
BENCHMARK(BM_NoiseFitDayOctave)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
