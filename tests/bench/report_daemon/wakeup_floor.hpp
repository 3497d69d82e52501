// One run of report_wakeup_floor, the bare wake-ups of the SPEC §4 design on
// this machine, for the CPU and latency figures that SPEC §8 judges against
// it (in alternating pairs with the daemon, so that both see the same host).
#pragma once

#include <cmath>
#include <functional>
#include <string>

namespace imufuse::report {

struct FloorRun {
  std::string error;  // empty when it ran
  double cpu_pct = std::nan("");  // acquisition + I/O thread, % of one core (schedstat)
  double p50_us = std::nan(""), p99_us = std::nan(""), max_us = std::nan("");
};

// Runs `binary` --rate `rate_hz` --clients `clients` --seconds `seconds`
// (its other options at their defaults, which are the daemon's), waiting
// with `nap`; its output goes to a file in `scratch_dir`.
FloorRun run_wakeup_floor(const std::string& binary, double rate_hz, int clients, double seconds,
                          const std::function<void(double)>& nap, const std::string& scratch_dir);

}  // namespace imufuse::report
