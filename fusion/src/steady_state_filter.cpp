#include "imufuse/fusion/steady_state_filter.hpp"

#include <cmath>
#include <numbers>

namespace imufuse::fusion {

Real bandwidth_to_process_noise(Real bandwidth_hz, Real r_t, Real fs) {
  const Real w = 2 * std::numbers::pi_v<Real> * bandwidth_hz;
  return w * w * (r_t / fs);  // R_T = r_T * Ts
}

Real process_noise_to_bandwidth(Real q_continuous, Real r_t, Real fs) {
  return std::sqrt(q_continuous / (r_t / fs)) / (2 * std::numbers::pi_v<Real>);
}

Real steady_state_gain(Real q_continuous, Real r_t, Real fs, Discretization d) {
  if (!(r_t > 0)) return 1;
  const Real ts = 1 / fs;
  if (d == Discretization::Exact) {
    const Real q = q_continuous * ts;
    const Real p = Real(0.5) * (q + std::sqrt(q * q + 4 * q * r_t));
    return p / (p + r_t);
  }
  const Real kc = std::sqrt(q_continuous / (r_t * ts));
  return -std::expm1(-kc * ts);  // 1 - exp(-Kc Ts) without cancellation
}

const char* bandwidth_error(Real hz, Real fs) {
  if (!std::isfinite(hz)) return "must be a finite number of Hz";
  if (!(hz >= kMinBandwidthHz)) return "must be at least 1e-6 Hz";
  if (!(hz < fs / 2)) return "must be below half the sample rate";
  return nullptr;
}

bool SteadyStateFilter::configure(FilterTuning tuning, Discretization d, Real fs) {
  if (!(fs > 0) || !std::isfinite(fs)) return false;
  if (tuning.by == FilterTuning::By::Bandwidth && bandwidth_error(tuning.value, fs)) return false;
  if (tuning.by == FilterTuning::By::ProcessNoise && (!(tuning.value > 0) || !std::isfinite(tuning.value)))
    return false;
  tuning_ = tuning;
  disc_ = d;
  fs_ = fs;
  recompute();
  return true;
}

bool SteadyStateFilter::retune(FilterTuning tuning) {
  // configure() leaves the state alone; only the gain changes.
  return configure(tuning, disc_, fs_);
}

void SteadyStateFilter::set_measurement_variance(Real r_t) {
  if (r_t == r_t_) return;
  r_t_ = r_t;
  recompute();
}

void SteadyStateFilter::recompute() {
  if (tuning_.by == FilterTuning::By::None || !(r_t_ > 0)) {
    gain_ = 1.0;
    variance_ = r_t_ > 0 ? r_t_ : kNaN;
    return;
  }
  gain_ = steady_state_gain(process_noise(), r_t_, fs_, disc_);
  // The error e' = (1-K)(e + w) - K v of a fixed gain K settles at
  // P = ((1-K)^2 q + K^2 r) / (K (2-K)), q = Q Ts: K r for the exact
  // discretization's own gain, and the honest figure for the paper's.
  const Real k = gain_, q = process_noise() / fs_;
  variance_ = ((1 - k) * (1 - k) * q + k * k * r_t_) / (k * (2 - k));
}

Real SteadyStateFilter::process_noise() const {
  if (tuning_.by == FilterTuning::By::ProcessNoise) return tuning_.value;
  if (tuning_.by == FilterTuning::By::None || !(r_t_ > 0)) return 0;
  return bandwidth_to_process_noise(tuning_.value, r_t_, fs_);
}

Real SteadyStateFilter::bandwidth_hz() const {
  if (tuning_.by == FilterTuning::By::Bandwidth) return tuning_.value;
  if (tuning_.by == FilterTuning::By::None || !(r_t_ > 0)) return 0;
  return process_noise_to_bandwidth(tuning_.value, r_t_, fs_);
}

}  // namespace imufuse::fusion
