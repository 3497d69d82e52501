// The overlapping Allan variance's sums on an octave grid (m = 2^j), from
// cluster sums rather than from the phase: allan.cpp's fast path for the
// grid that `imufuse allan` uses by default. Private to the fusion library.
#pragma once

#include <cstddef>
#include <span>
#include <vector>

namespace imufuse::fusion::allan::detail {

// For each level j = 0..top, the sum over k = 0 .. N - 2^(j+1) of
// (A(k + 2^j) - A(k))^2, where A(k) = sum over i < 2^j of (y[k + i] - mean):
// the sum of squared second differences of the phase, in sample units, that
// overlapping_adev divides by 2 m^2 (N - 2m + 1). Levels above
// floor(log2(N / 2)) have no terms and give 0. `work` (at least N doubles,
// overwritten) holds the cluster sums.
std::vector<double> octave_square_sums(std::span<const double> y, double mean, unsigned top,
                                       std::span<double> work);

}  // namespace imufuse::fusion::allan::detail
