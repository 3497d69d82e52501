#include "imufuse/fusion/lever_arm.hpp"

#include <cmath>
#include <numbers>

namespace imufuse::fusion {

Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}

bool LeverArmCompensator::configure(Real fs, Real cutoff_hz) {
  if (!(fs > 0) || !(cutoff_hz > 0) || cutoff_hz >= fs / 2) return false;
  fs_ = fs;
  alpha_ = -std::expm1(-2 * std::numbers::pi_v<Real> * cutoff_hz / fs);
  reset();
  return true;
}

void LeverArmCompensator::reset() {
  omega_ = {};
  omega_dot_ = {};
  have_previous_ = false;
}

void LeverArmCompensator::update_rate(const Vec3& omega) {
  if (have_previous_) {
    for (int k = 0; k < 3; ++k) {
      Real raw = (omega[k] - omega_[k]) * fs_;
      omega_dot_[k] += alpha_ * (raw - omega_dot_[k]);
    }
  }
  omega_ = omega;
  have_previous_ = true;
}

Vec3 LeverArmCompensator::compensate(const Vec3& accel, const Vec3& p) const {
  Vec3 tangential = cross(omega_dot_, p);
  Vec3 centripetal = cross(omega_, cross(omega_, p));
  return {accel[0] - tangential[0] - centripetal[0], accel[1] - tangential[1] - centripetal[1],
          accel[2] - tangential[2] - centripetal[2]};
}

}  // namespace imufuse::fusion
