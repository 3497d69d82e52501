// The sensor-exclusion rows of SPEC §8 and issue 12, measured end to end on
// the simulator (the paper's Table 1 noise, 200 Hz, static) and the pipeline
// with its default health settings. Shared by tests/bench/report_health (the
// figures) and the unit tests that hold the thresholds.
#pragma once

#include <array>
#include <cstdint>

#include "imufuse/fusion/array_simulator.hpp"

namespace imufuse::test {

// Per-sample sigma of sensor i on channel c in the paper's array: N_i sqrt(fs).
double paper_sigma(int sensor, int channel, double rate_hz = 200);

struct FaultRun {
  // Samples from the fault's first sample until the sensor is out of the
  // fusion on every faulted channel (0 = that same sample), and until it is
  // excluded there; -1 = never within the run.
  int out = -1;
  int excluded = -1;
  bool gap = false;              // some sample lacked output on some channel
  int other_exclusions = 0;      // exclusions of anything else (false ones)
};
// Runs `fault` (t_s is when it starts) for `seconds` in total.
FaultRun run_fault(const fusion::Fault& fault, double seconds, std::uint64_t seed);

struct HealthyRun {
  std::uint64_t samples = 0;
  std::uint64_t exclusions = 0;  // channel exclusions, all sensors
  std::uint64_t suspects = 0;    // ok -> suspect transitions
  bool gap = false;
  double worst_residual = 0;     // largest |mu| / s seen (the alarm is at K = 7)
};
HealthyRun healthy_run(double seconds, std::uint64_t seed);

// Sensor 0's white noise raised `factor` times at `t_fault` on every channel;
// the pipeline knows only the noise before. Figures over the `seconds` after
// `settle_s` past the fault.
struct NoiseRaise {
  std::array<double, 6> kf_vs_bound{};     // fused density (Allan fit) / (sum 1/N_i^2)^-1/2, new N
  std::array<double, 6> fixed_vs_bound{};  // the same without adaptive noise
  std::array<double, 6> oracle_vs_bound{}; // the same told the new noise (the measurement's own scatter)
  std::array<double, 6> lowpass_vs_kf{};   // sigma average-lowpass / sigma kf, same bandwidth
  std::array<double, 6> noise_ratio{};     // sensor 0's noise density in use / configured
  std::uint64_t noisy_exclusions = 0;      // of sensor 0
  std::uint64_t noisy_suspects = 0;
  bool gap = false;
};
NoiseRaise noise_raise(double factor, double t_fault, double settle_s, double seconds, double bandwidth_hz,
                       std::uint64_t seed);

}  // namespace imufuse::test
