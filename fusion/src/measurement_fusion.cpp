#include "imufuse/fusion/measurement_fusion.hpp"

#include <cmath>

#include "cholesky.hpp"

namespace imufuse::fusion {

bool ChannelFusion::set_covariance(int n, const Real* r, bool full) {
  if (n < 1 || n > kMaxSensors) return false;
  for (int i = 0; i < n; ++i)
    if (!(r[i * n + i] > 0) || !std::isfinite(r[i * n + i])) return false;
  if (full) {
    // Symmetric to 1e-12 in the Frobenius norm, then positive definite.
    Real asym = 0, norm = 0;
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) {
        if (!std::isfinite(r[i * n + j])) return false;
        const Real d = r[i * n + j] - r[j * n + i];
        asym += d * d;
        norm += r[i * n + j] * r[i * n + j];
      }
    if (!(asym <= Real(1e-24) * norm)) return false;
    Real l[kMaxSensors * kMaxSensors];
    if (!detail::cholesky_factor(r, n, n, l)) return false;
  }
  n_ = n;
  full_ = full;
  r_.fill(0);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j <= i; ++j)
      if (full || i == j) r_[packed(i, j)] = r[i * n + j];
  cached_mask_ = 0;
  return true;
}

void ChannelFusion::set_weighting(Weighting w) {
  if (w != weighting_) cached_mask_ = 0;
  weighting_ = w;
}

bool ChannelFusion::recompute(std::uint32_t mask) {
  ++recomputations_;
  w_.fill(0);
  int idx[kMaxSensors];
  int k = 0;
  for (int i = 0; i < n_; ++i)
    if ((mask >> i) & 1u) idx[k++] = i;

  if (weighting_ == Weighting::Equal) {
    Real sum = 0;
    for (int a = 0; a < k; ++a)
      for (int b = 0; b < k; ++b) sum += r_[packed(idx[a], idx[b])];
    r_t_ = sum / (static_cast<Real>(k) * k);
    for (int a = 0; a < k; ++a) w_[idx[a]] = Real(1) / static_cast<Real>(k);
  } else if (!full_) {
    Real info = 0;
    for (int a = 0; a < k; ++a) info += Real(1) / r_[packed(idx[a], idx[a])];
    r_t_ = Real(1) / info;
    for (int a = 0; a < k; ++a) w_[idx[a]] = r_t_ / r_[packed(idx[a], idx[a])];
  } else {
    // Solve r_S x = 1 by Cholesky: the weights are r_T x, with no explicit inverse.
    Real rs[kMaxSensors * kMaxSensors], l[kMaxSensors * kMaxSensors], x[kMaxSensors];
    for (int a = 0; a < k; ++a)
      for (int b = 0; b < k; ++b) rs[a * kMaxSensors + b] = r_[packed(idx[a], idx[b])];
    if (!detail::cholesky_factor(rs, k, kMaxSensors, l)) return false;
    detail::cholesky_solve_ones(l, k, x);
    Real info = 0;
    for (int a = 0; a < k; ++a) info += x[a];
    if (!(info > 0)) return false;
    r_t_ = Real(1) / info;
    for (int a = 0; a < k; ++a) w_[idx[a]] = r_t_ * x[a];
  }
  cached_mask_ = mask;
  return true;
}

bool ChannelFusion::fuse(const Real* z, std::uint32_t mask, Real& z_t, Real& r_t) {
  mask &= (n_ >= 32) ? ~0u : ((1u << n_) - 1u);
  if (mask == 0) return false;
  if (mask != cached_mask_ && !recompute(mask)) {
    cached_mask_ = 0;
    return false;
  }
  Real acc = 0;
  for (int i = 0; i < n_; ++i)
    if ((mask >> i) & 1u) acc += w_[i] * z[i];
  z_t = acc;
  r_t = r_t_;
  return true;
}

}  // namespace imufuse::fusion
