// Measurement fusion of one channel (SPEC §2, the paper's eq 28–30 without
// the spurious inverse): over the valid set S, z_T = w' z with
// w = r_T r_S^-1 1 and r_T = (1' r_S^-1 1)^-1. Diagonal r reduces to
// inverse-variance weighting. Weights are cached per valid set and are
// recomputed only when r or S changes, so the per-sample cost is a dot product.
#pragma once

#include <array>
#include <cstdint>

#include "imufuse/fusion/types.hpp"

namespace imufuse::fusion {

class ChannelFusion {
 public:
  enum class Weighting : std::uint8_t { Information, Equal };

  // r: n x n per-sample covariance (r_ij = R_ij * fs), row-major; only the
  // diagonal is read when `full` is false. Returns false (and keeps the old
  // setting) when n is out of range, a variance is not positive, or a full r
  // is not symmetric positive definite.
  bool set_covariance(int n, const Real* r, bool full);

  // Equal: the plain mean over S (the averaging baselines); r_T is then the
  // variance of that mean, 1' r_S 1 / |S|^2.
  void set_weighting(Weighting w);

  // Fuses the sensors in `mask` (bit i = sensor i valid). Returns false when
  // the mask is empty (no output this sample). Never allocates.
  bool fuse(const Real* z, std::uint32_t mask, Real& z_t, Real& r_t);

  // Weights of the last fused set (zero for excluded sensors).
  const std::array<Real, kMaxSensors>& weights() const { return w_; }
  std::uint32_t weights_mask() const { return cached_mask_; }
  Real fused_variance() const { return r_t_; }
  std::uint64_t recomputations() const { return recomputations_; }
  int sensors() const { return n_; }

 private:
  bool recompute(std::uint32_t mask);
  // r is symmetric: its lower triangle, row by row.
  static constexpr int packed(int i, int j) { return i >= j ? i * (i + 1) / 2 + j : j * (j + 1) / 2 + i; }

  std::uint64_t recomputations_ = 0;
  int n_ = 0;
  bool full_ = false;
  Weighting weighting_ = Weighting::Information;
  std::uint32_t cached_mask_ = 0;  // 0 = nothing cached
  std::array<Real, kMaxSensors * (kMaxSensors + 1) / 2> r_{};
  std::array<Real, kMaxSensors> w_{};
  Real r_t_ = 0;
};

}  // namespace imufuse::fusion
