// The rules for a recording's t column (SPEC §5, seconds), in one place for
// every command that reads one: each data row has a t, t increases from row
// to row, and a --rate given beside it agrees with its spacing.
#pragma once

#include <span>
#include <string>

namespace imufuse::tools {

// A --rate may differ from 1 / (median spacing of t) by this fraction.
inline constexpr double kRateTolerance = 0.01;

// Why `t` cannot follow `previous` (NaN for the first row): "empty t cell"
// or "t does not increase (0.01 after 0.02)"; empty when it can.
std::string time_step_error(double previous, double t);

// The median of t[i+1] - t[i]; NaN with fewer than two values.
double median_spacing(std::span<const double> t);

// Empty when `rate_hz` agrees with the spacing within kRateTolerance, else
// the disagreement with both numbers: "--rate 200 Hz disagrees with t: its
// median spacing is 0.01 s, 100 Hz".
std::string rate_disagreement(double rate_hz, double median_dt);

}  // namespace imufuse::tools
