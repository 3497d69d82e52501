// The helpers that report_daemon's parts all use: the median and spread of
// runs, printf into a string, and the clock the daemon stamps t_ns with.
#pragma once

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

namespace imufuse::report {

// The middle of `v` (the mean of the two middle values for an even count),
// NaN for none.
double median(std::vector<double> v);

// Median and range of a set of runs.
struct Spread {
  double median = std::nan(""), lo = std::nan(""), hi = std::nan("");
};
Spread spread(const std::vector<double>& v);

// printf into a std::string (at most 511 characters: these are table cells
// and short messages).
std::string fmt(const char* f, ...) __attribute__((format(printf, 1, 2)));

// CLOCK_MONOTONIC in ns: the clock of the daemon's t_ns, so that now - t_ns
// is a latency.
std::int64_t mono_ns();

// The whole file (a /proc file, read at once); empty when it cannot be read.
std::string slurp(const std::string& path);

}  // namespace imufuse::report
