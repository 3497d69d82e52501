// Kahan's compensated sum, for the Allan code's long sums (allan.cpp,
// allan_octave.cpp). Plain double sums of 10^7 terms near 1e7 (the OCXO
// reference data) lose the digits that second differences are made of.
#pragma once

namespace imufuse::fusion::allan::detail {

struct Compensated {
  double sum = 0, carry = 0;
  void add(double v) {
    const double y = v - carry;
    const double t = sum + y;
    carry = (t - sum) - y;
    sum = t;
  }
};

}  // namespace imufuse::fusion::allan::detail
