// Per-sensor deterministic corrections applied before fusion (SPEC §2):
// a = M (s .* x - b), with M = mount * misalignment. The mount matrix rotates
// the sensor frame into the array frame (IIO mount_matrix semantics).
#pragma once

#include <array>

#include "imufuse/fusion/types.hpp"

namespace imufuse::fusion {

using Mat3 = std::array<Real, 9>;    // row-major

inline constexpr Mat3 kIdentity3 = {1, 0, 0, 0, 1, 0, 0, 0, 1};

Mat3 mat3_multiply(const Mat3& a, const Mat3& b);
inline Vec3 mat3_apply(const Mat3& m, const Vec3& v) {
  return {m[0] * v[0] + m[1] * v[1] + m[2] * v[2], m[3] * v[0] + m[4] * v[1] + m[5] * v[2],
          m[6] * v[0] + m[7] * v[1] + m[8] * v[2]};
}
// True when m is a rotation (orthonormal, det +1) to within tol.
bool mat3_is_rotation(const Mat3& m, Real tol = 1e-6);

struct TriadCalibration {
  Vec3 scale{1, 1, 1};   // multiplies the datasheet-scaled reading
  Vec3 bias{};           // subtracted after scaling, sensor frame
  Mat3 matrix = kIdentity3;  // mount * misalignment

  Vec3 apply(const Vec3& x) const {
    Vec3 u{x[0] * scale[0] - bias[0], x[1] * scale[1] - bias[1], x[2] * scale[2] - bias[2]};
    return mat3_apply(matrix, u);
  }

  // With some input axes missing (bit k of `valid` clear): an output axis is
  // valid only if every input axis it mixes in is. Missing inputs are read as
  // zero so they cannot poison the valid outputs with NaN.
  Vec3 apply(const Vec3& x, unsigned valid, unsigned& valid_out) const {
    if (valid == 7u) {  // the usual case
      valid_out = 7u;
      return apply(x);
    }
    Vec3 u{};
    for (int k = 0; k < 3; ++k) u[k] = (valid >> k & 1u) ? x[k] * scale[k] - bias[k] : Real(0);
    valid_out = valid_outputs(valid);
    return mat3_apply(matrix, u);
  }

  // apply() of the identity without its arithmetic: x exactly, for finite
  // input (x * 1 - 0, then 1 x + 0 y + 0 z). A NaN stays on its own axis,
  // where apply() would spread it (0 * NaN) to the other two.
  bool is_identity() const { return scale == Vec3{1, 1, 1} && bias == Vec3{} && matrix == kIdentity3; }
  static Vec3 pass(const Vec3& x, unsigned valid, unsigned& valid_out) {
    valid_out = valid;
    if (valid == 7u) return x;
    Vec3 u{};
    for (int k = 0; k < 3; ++k) u[k] = (valid >> k & 1u) ? x[k] : Real(0);
    return u;
  }

  // The output axes (array frame) that only mix in the input axes of `valid`.
  unsigned valid_outputs(unsigned valid) const {
    if (valid == 7u) return 7u;
    unsigned out = 0;
    for (int a = 0; a < 3; ++a) {
      bool ok = true;
      for (int k = 0; k < 3; ++k) ok &= matrix[a * 3 + k] == 0 || (valid >> k & 1u);
      out |= ok ? 1u << a : 0u;
    }
    return out;
  }
};

struct SensorCalibration {
  TriadCalibration gyro;
  TriadCalibration accel;
  Mat3 mag_mount = kIdentity3;  // the magnetometer's field into the array frame
  Vec3 position{};          // m, array frame, for the lever arm
};

}  // namespace imufuse::fusion
