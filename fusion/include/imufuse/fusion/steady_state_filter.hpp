// The steady-state Kalman filter on one fused channel (SPEC §2). The state is
// a random walk (x' = w, E[w w] = Q), the measurement z_T has per-sample
// variance r_T. Output is the posterior x_k|k, so there is no sample of delay.
#pragma once

#include <cstdint>

#include "imufuse/fusion/real.hpp"
#include "imufuse/fusion/types.hpp"

namespace imufuse::fusion {

enum class Discretization : std::uint8_t {
  Exact,  // discrete steady-state KF: P- = (q + sqrt(q^2 + 4 q r))/2, K = P-/(P- + r)
  Paper,  // ZOH of the continuous filter: a = exp(-sqrt(Q/R_T) Ts), K = 1 - a
};

// What the user fixed for a sensor type. The other quantity follows r_T:
// Q = (2 pi BW)^2 R_T with R_T = r_T Ts (the paper's eq 35).
struct FilterTuning {
  enum class By : std::uint8_t { Bandwidth, ProcessNoise, None };
  By by = By::Bandwidth;
  Real value = 10.0;  // Hz, or Q in units^2/s^3; ignored for None (pass-through)
};

// The one rule for a filter bandwidth, wherever it comes from (the config,
// `imufuse set` and the socket, the mirror, `imufuse fuse`): from
// kMinBandwidthHz (below it the gain rounds towards zero and the output
// freezes: 1e-300 Hz would never move again) to below half the sample rate.
inline constexpr Real kMinBandwidthHz = 1e-6;
// nullptr when `hz` is a bandwidth the filter takes at rate fs, else why, as
// a phrase to follow the setting's name ("must be ..."), a string literal.
const char* bandwidth_error(Real hz, Real fs);

Real bandwidth_to_process_noise(Real bandwidth_hz, Real r_t, Real fs);
Real process_noise_to_bandwidth(Real q_continuous, Real r_t, Real fs);

// Steady-state gain for per-sample measurement variance r_t.
Real steady_state_gain(Real q_continuous, Real r_t, Real fs, Discretization d);

class SteadyStateFilter {
 public:
  // Returns false for a non-positive rate or a negative / non-finite value,
  // or a bandwidth at or above Nyquist.
  bool configure(FilterTuning tuning, Discretization d, Real fs);

  // Cheap when r_t is unchanged; recomputes the gain when it changed (the
  // valid sensor set changed). The tuned quantity stays fixed.
  void set_measurement_variance(Real r_t);

  // Next posterior. The first sample after reset() initialises the state.
  Real update(Real z_t) {
    if (!initialised_) {
      x_ = z_t;
      initialised_ = true;
    } else {
      x_ += gain_ * (z_t - x_);
    }
    return x_;
  }

  // Changes the tuning but keeps the state, so a retune never makes the
  // output jump. Same validation as configure().
  bool retune(FilterTuning tuning);

  void reset() { initialised_ = false; }
  Real state() const { return x_; }
  Real gain() const { return gain_; }
  Real bandwidth_hz() const;        // current, given the current r_t
  Real process_noise() const;       // current Q, given the current r_t
  // The variance of the output's error under the filter's own model (a
  // random walk of Q with white measurement noise r_t), for the gain it has:
  // what a consumer (ROS 2's covariances) is told the output is worth. NaN
  // before a measurement variance is set.
  Real posterior_variance() const { return variance_; }
  FilterTuning tuning() const { return tuning_; }
  Discretization discretization() const { return disc_; }

 private:
  void recompute();

  FilterTuning tuning_{};
  Discretization disc_ = Discretization::Exact;
  Real fs_ = 200;
  Real r_t_ = -1;  // unset
  Real gain_ = 1;
  Real variance_ = kNaN;
  Real x_ = 0;
  bool initialised_ = false;
};

}  // namespace imufuse::fusion
