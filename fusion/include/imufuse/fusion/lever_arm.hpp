// Moves each accelerometer's reading to the array centre (SPEC §2):
// a_i = a_c + w' x p_i + w x (w x p_i), so a_c = a_i - w' x p_i - w x (w x p_i),
// with w the fused rate and w' its low-passed derivative. At 150 deg/s and
// 2 cm the centripetal term alone is 0.14 m/s^2, far above the noise.
#pragma once

#include "imufuse/fusion/types.hpp"

namespace imufuse::fusion {

Vec3 cross(const Vec3& a, const Vec3& b);

class LeverArmCompensator {
 public:
  // cutoff_hz: first-order low-pass on the differentiated rate.
  bool configure(Real fs, Real cutoff_hz);
  void reset();

  // Feed the fused rate of this sample before compensating.
  void update_rate(const Vec3& omega);

  Vec3 compensate(const Vec3& accel, const Vec3& position) const;

  const Vec3& rate() const { return omega_; }
  const Vec3& angular_acceleration() const { return omega_dot_; }

 private:
  Real fs_ = 200;
  Real alpha_ = 1;
  Vec3 omega_{};
  Vec3 omega_dot_{};
  bool have_previous_ = false;
};

}  // namespace imufuse::fusion
