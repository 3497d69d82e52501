// Cholesky factorisation and solve for the small symmetric positive
// definite matrices of the measurement fusion (n <= kMaxSensors). Written
// out instead of Eigen's: Eigen's general kernels cost the LPC1768 image
// 11 KB of its 32 KB of flash and name the heap, for a matrix of at most 8
// rows. Row-major, leading dimension `ld`; no allocation.
#pragma once

#include <cmath>

#include "imufuse/fusion/types.hpp"

namespace imufuse::fusion::detail {

// a = L L^T; L (lower triangle, ld kMaxSensors) into `l`. False when a is not
// positive definite to working precision (a pivot not above zero).
inline bool cholesky_factor(const Real* a, int n, int ld, Real* l) {
  for (int j = 0; j < n; ++j) {
    Real d = a[j * ld + j];
    for (int p = 0; p < j; ++p) d -= l[j * kMaxSensors + p] * l[j * kMaxSensors + p];
    if (!(d > 0)) return false;
    const Real ljj = std::sqrt(d);
    l[j * kMaxSensors + j] = ljj;
    for (int i = j + 1; i < n; ++i) {
      Real s = a[i * ld + j];
      for (int p = 0; p < j; ++p) s -= l[i * kMaxSensors + p] * l[j * kMaxSensors + p];
      l[i * kMaxSensors + j] = s / ljj;
    }
  }
  return true;
}

// x = a^-1 1 for a = L L^T, by the two triangular solves.
inline void cholesky_solve_ones(const Real* l, int n, Real* x) {
  for (int i = 0; i < n; ++i) {
    Real s = 1;
    for (int p = 0; p < i; ++p) s -= l[i * kMaxSensors + p] * x[p];
    x[i] = s / l[i * kMaxSensors + i];
  }
  for (int i = n - 1; i >= 0; --i) {
    Real s = x[i];
    for (int p = i + 1; p < n; ++p) s -= l[p * kMaxSensors + i] * x[p];
    x[i] = s / l[i * kMaxSensors + i];
  }
}

}  // namespace imufuse::fusion::detail
