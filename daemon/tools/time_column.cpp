#include "time_column.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <limits>
#include <vector>

namespace imufuse::tools {

std::string time_step_error(double previous, double t) {
  if (std::isnan(t)) return "empty t cell (every row needs its time)";
  if (std::isnan(previous) || t > previous) return {};
  // Shortest round trip: the numbers as the file most likely spells them.
  char a[32], b[32];
  const auto ea = std::to_chars(a, a + sizeof a, t).ptr, eb = std::to_chars(b, b + sizeof b, previous).ptr;
  return "t does not increase (" + std::string(a, ea) + " after " + std::string(b, eb) + ")";
}

double median_spacing(std::span<const double> t) {
  if (t.size() < 2) return std::numeric_limits<double>::quiet_NaN();
  std::vector<double> d(t.size() - 1);
  for (std::size_t i = 0; i + 1 < t.size(); ++i) d[i] = t[i + 1] - t[i];
  const auto mid = d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2);
  std::nth_element(d.begin(), mid, d.end());
  return *mid;
}

std::string rate_disagreement(double rate_hz, double median_dt) {
  if (!(median_dt > 0)) return {};
  const double from_t = 1 / median_dt;
  if (std::abs(rate_hz - from_t) <= kRateTolerance * from_t) return {};
  char buf[200];
  std::snprintf(buf, sizeof buf,
                "--rate %.6g Hz disagrees with t: its median spacing is %.6g s, %.6g Hz (more than %g %% apart)",
                rate_hz, median_dt, from_t, 100 * kRateTolerance);
  return buf;
}

}  // namespace imufuse::tools
