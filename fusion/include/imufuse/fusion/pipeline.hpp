// One sample's way through the numeric core: calibrate -> health -> fuse ->
// filter. The daemon's real-time cycle, `imufuse fuse` on a recording and the
// firmware all call this same object. process() never allocates, locks or
// fails; configuration errors are caught by configure(). The health of every
// sensor (sensor_health.hpp) is decided inside process() and can be read
// after each call.
#pragma once

#include <array>
#include <cstdint>

#include "imufuse/fusion/calibration.hpp"
#include "imufuse/fusion/lever_arm.hpp"
#include "imufuse/fusion/measurement_fusion.hpp"
#include "imufuse/fusion/sensor_health.hpp"
#include "imufuse/fusion/steady_state_filter.hpp"
#include "imufuse/fusion/types.hpp"

namespace imufuse::fusion {

enum class Method : std::uint8_t {
  Kf,              // information-weighted fusion + steady-state filter
  Average,         // plain mean, no filter
  AverageLowpass,  // plain mean + the same low-pass (the fair baseline)
};

struct PipelineConfig {
  int n_sensors = 4;
  Real rate_hz = 200;
  Method method = Method::Kf;
  Discretization discretization = Discretization::Exact;
  FilterTuning gyro{FilterTuning::By::Bandwidth, 10.0};
  FilterTuning accel{FilterTuning::By::Bandwidth, 10.0};

  // Noise density per sensor and channel (units/sqrt(Hz)): the diagonal of R.
  std::array<std::array<Real, kChannels>, kMaxSensors> noise_density{};
  // Optional full R per channel (units^2/Hz, n x n row-major, R_ii = N_i^2);
  // when set for a channel it replaces that channel's noise densities.
  std::array<bool, kChannels> full_covariance{};
  std::array<std::array<Real, kMaxSensors * kMaxSensors>, kChannels> covariance{};

  std::array<SensorCalibration, kMaxSensors> calibration{};
  bool lever_arm = false;                 // compensate accels with `position`
  Real angular_accel_cutoff_hz = 20;      // low-pass on d(omega)/dt for the lever arm
  // The sensor health model: detection thresholds, offsets, adaptive noise.
  // (Named `gate` for the config code that fills it.)
  SensorHealthConfig gate{};
};

enum class PipelineError : std::uint8_t {
  None,
  SensorCount,      // n_sensors outside 1..kMaxSensors
  Rate,             // rate not positive
  NoiseDensity,     // a noise density not positive / finite
  Covariance,       // a full R not symmetric positive definite
  FilterTuning,     // bandwidth/Q not positive, or bandwidth >= Nyquist
  LeverArm,         // cutoff invalid
  Health,           // a health threshold out of range (health_config_error() says which)
};
const char* pipeline_error_string(PipelineError e);

// Sensor i's per-sample measurement variance on channel c as the fusion
// weighs it (r_ii = R_ii fs; from the noise density when R is diagonal).
inline Real per_sample_variance(const PipelineConfig& c, int i, int channel) {
  if (c.full_covariance[channel]) return c.covariance[channel][i * c.n_sensors + i] * c.rate_hz;
  const Real nd = c.noise_density[i][channel];
  return nd * nd * c.rate_hz;
}
// For PipelineError::Health: which threshold (nullptr when the config is fine).
inline const char* health_config_error(const PipelineConfig& c) { return SensorHealthModel::config_error(c.gate); }

class Pipeline {
 public:
  PipelineError configure(const PipelineConfig& config);

  // in: per-sensor readings in SI units (datasheet-scaled); out: the fused
  // virtual IMU. Channels with no admitted sensor keep the filter state and
  // have their valid bit clear.
  void process(const ArraySample& in, FusedSample& out);

  // Runtime retuning (the daemon's `set`): keeps the filter states.
  bool set_tuning(SensorType type, FilterTuning tuning);
  FilterTuning tuning(SensorType type) const;
  // Current bandwidth of a channel (follows r_T when Q was fixed).
  Real bandwidth_hz(int channel) const { return filters_[channel].bandwidth_hz(); }

  void reset();

  int n_sensors() const { return kept_.n_sensors; }
  Real rate_hz() const { return kept_.rate_hz; }
  // The calibrated (and lever-arm compensated) per-sensor samples of the last
  // process() call: what `raw: true` clients see.
  const ArraySample& calibrated() const { return calibrated_; }
  // Sensor i's health after the last process(): state, reason, counters,
  // and per channel the residual, the learned offset and the noise estimate.
  const SensorHealth& health(int sensor) const { return health_.health(sensor); }
  // Takes sensor i back as if new: its offsets are learned again from the
  // next samples (after a recalibration, or to re-admit it by hand).
  void readmit(int sensor) { health_.readmit(sensor); }
  const ChannelFusion& channel_fusion(int c) const { return fusion_[c]; }
  std::uint64_t samples() const { return seq_; }

 private:
  void fuse_channel(int c, std::uint32_t mask, FusedSample& out);
  void push_noise(std::uint8_t channels);

  // What process() and set_tuning() still need of the config. The noise
  // and the health thresholds live on in the stages they configured, and a
  // second copy of them (covariances, n x n per channel) is RAM the
  // firmware does not have.
  struct Kept {
    int n_sensors = 0;
    Real rate_hz = 200;
    Method method = Method::Kf;
    Discretization discretization = Discretization::Exact;
    FilterTuning gyro{}, accel{};
    std::array<bool, kChannels> full_covariance{};
    bool lever_arm = false;
    std::array<SensorCalibration, kMaxSensors> calibration{};
    // Bit 2i: sensor i's gyro calibration is the identity, bit 2i + 1: its
    // accel's. Those pass through (TriadCalibration::pass): the same values,
    // and on the firmware, which has no calibration, 15 products a triad fewer.
    std::uint16_t uncalibrated = 0;
  };
  Kept kept_{};
  std::array<ChannelFusion, kChannels> fusion_{};
  std::array<SteadyStateFilter, kChannels> filters_{};
  SensorHealthModel health_{};
  LeverArmCompensator lever_{};
  ArraySample calibrated_{};
  std::uint64_t seq_ = 0;
};

}  // namespace imufuse::fusion
