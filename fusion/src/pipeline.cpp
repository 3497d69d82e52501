#include "imufuse/fusion/pipeline.hpp"

#include <cmath>

namespace imufuse::fusion {

const char* pipeline_error_string(PipelineError e) {
  switch (e) {
    case PipelineError::None: return "ok";
    case PipelineError::SensorCount: return "number of sensors must be 1..8";
    case PipelineError::Rate: return "sample rate must be positive";
    case PipelineError::NoiseDensity: return "every noise density must be positive and finite";
    case PipelineError::Covariance: return "covariance is not symmetric positive definite";
    case PipelineError::FilterTuning:
      return "filter bandwidth / process noise must be positive (bandwidth below Nyquist)";
    case PipelineError::LeverArm: return "angular-acceleration cutoff must be in (0, Nyquist)";
    case PipelineError::Health: return "a sensor health threshold is out of range";
  }
  return "unknown error";
}

PipelineError Pipeline::configure(const PipelineConfig& config) {
  if (config.n_sensors < 1 || config.n_sensors > kMaxSensors) return PipelineError::SensorCount;
  if (!(config.rate_hz > 0) || !std::isfinite(config.rate_hz)) return PipelineError::Rate;
  if (SensorHealthModel::config_error(config.gate)) return PipelineError::Health;
  const int n = config.n_sensors;
  const Real fs = config.rate_hz;

  std::array<ChannelFusion, kChannels> fusion{};
  SensorVariances variance{};
  for (int c = 0; c < kChannels; ++c) {
    Real r[kMaxSensors * kMaxSensors] = {};
    bool full = config.full_covariance[c];
    for (int i = 0; i < n; ++i) {
      if (full) {
        for (int j = 0; j < n; ++j) r[i * n + j] = config.covariance[c][i * n + j] * fs;
      } else {
        const Real nd = config.noise_density[i][c];
        if (!(nd > 0) || !std::isfinite(nd)) return PipelineError::NoiseDensity;
        r[i * n + i] = per_sample_variance(config, i, c);
      }
      variance[i][c] = r[i * n + i];
    }
    if (!fusion[c].set_covariance(n, r, full))
      return full ? PipelineError::Covariance : PipelineError::NoiseDensity;
    fusion[c].set_weighting(config.method == Method::Kf ? ChannelFusion::Weighting::Information
                                                        : ChannelFusion::Weighting::Equal);
  }

  std::array<SteadyStateFilter, kChannels> filters{};
  for (int c = 0; c < kChannels; ++c) {
    FilterTuning t = c < kAxes ? config.gyro : config.accel;
    if (config.method == Method::Average) t.by = FilterTuning::By::None;
    if (!filters[c].configure(t, config.discretization, fs)) return PipelineError::FilterTuning;
  }
  LeverArmCompensator lever;
  if (config.lever_arm && !lever.configure(fs, config.angular_accel_cutoff_hz))
    return PipelineError::LeverArm;

  kept_ = Kept{n, fs, config.method, config.discretization, config.gyro, config.accel, config.full_covariance,
               config.lever_arm, config.calibration, 0};
  for (int i = 0; i < n; ++i) {
    if (config.calibration[i].gyro.is_identity()) kept_.uncalibrated |= static_cast<std::uint16_t>(1u << (2 * i));
    if (config.calibration[i].accel.is_identity()) kept_.uncalibrated |= static_cast<std::uint16_t>(2u << (2 * i));
  }
  fusion_ = fusion;
  filters_ = filters;
  lever_ = lever;
  health_.configure(config.gate, n, fs, variance, config.full_covariance);
  reset();
  return PipelineError::None;
}

void Pipeline::reset() {
  for (auto& f : filters_) f.reset();
  lever_.reset();
  health_.reset();
  push_noise(kAllChannels);  // back to the configured noise
  seq_ = 0;
}

void Pipeline::push_noise(std::uint8_t channels) {
  const int n = kept_.n_sensors;
  for (int c = 0; c < kChannels; ++c) {
    if (!((channels >> c) & 1u) || kept_.full_covariance[c]) continue;
    Real r[kMaxSensors * kMaxSensors] = {};
    const Real* v = health_.variances(c);
    for (int i = 0; i < n; ++i) r[i * n + i] = v[i];
    fusion_[c].set_covariance(n, r, false);
  }
}

bool Pipeline::set_tuning(SensorType type, FilterTuning tuning) {
  if (kept_.method == Method::Average) return false;
  const int first = static_cast<int>(type) * kAxes;
  SteadyStateFilter probe;
  if (!probe.configure(tuning, kept_.discretization, kept_.rate_hz)) return false;
  for (int c = first; c < first + kAxes; ++c) filters_[c].retune(tuning);
  (type == SensorType::Gyro ? kept_.gyro : kept_.accel) = tuning;
  return true;
}

FilterTuning Pipeline::tuning(SensorType type) const {
  return type == SensorType::Gyro ? kept_.gyro : kept_.accel;
}

void Pipeline::fuse_channel(int c, std::uint32_t mask, FusedSample& out) {
  Real z_t = 0, r_t = 0;
  if (!fusion_[c].fuse(health_.corrected(c), mask, z_t, r_t)) {
    out.channel(c) = filters_[c].state();
    out.used_per_channel[c] = 0;
    out.variance[c] = kNaN;
    return;
  }
  health_.learn(c, fusion_[c].weights(), mask, z_t);
  filters_[c].set_measurement_variance(r_t);
  out.channel(c) = filters_[c].update(z_t);
  out.variance[c] = filters_[c].posterior_variance();
  out.used_per_channel[c] = mask;
  out.valid |= static_cast<std::uint8_t>(1u << c);
}

void Pipeline::process(const ArraySample& in, FusedSample& out) {
  const int n = kept_.n_sensors;
  calibrated_.t_ns = in.t_ns;
  calibrated_.n_sensors = n;
  Real temp_sum = 0;
  int temp_count = 0;
  for (int i = 0; i < n; ++i) {
    const SensorSample& s = in.sensor[i];
    SensorSample& cal = calibrated_.sensor[i];
    const SensorCalibration& k = kept_.calibration[i];
    cal.temp = s.temp;
    cal.temp_valid = s.temp_valid;
    cal.mag_valid = s.mag_valid;
    cal.mag = s.mag_valid ? mat3_apply(k.mag_mount, s.mag) : Vec3{};
    // A channel at the rail or frozen counts as missing from here on, so a
    // mount matrix that mixes it in invalidates what it mixes into.
    const SensorHealthModel::Screen screen = health_.screen(i, s);
    unsigned gyro_valid = 0, accel_valid = 0;
    const unsigned plain = kept_.uncalibrated >> (2 * i);
    cal.gyro = (plain & 1u) ? TriadCalibration::pass(s.gyro, screen.usable & kGyroChannels, gyro_valid)
                            : k.gyro.apply(s.gyro, screen.usable & kGyroChannels, gyro_valid);
    cal.accel = (plain & 2u) ? TriadCalibration::pass(s.accel, (screen.usable & kAccelChannels) >> kAxes, accel_valid)
                             : k.accel.apply(s.accel, (screen.usable & kAccelChannels) >> kAxes, accel_valid);
    cal.valid = static_cast<std::uint8_t>(gyro_valid | accel_valid << kAxes);
    // The same causes in the array frame, for the health model.
    std::uint8_t present = cal.valid, saturated = 0, stuck = 0;
    if (screen.saturated | screen.stuck) {
      auto array_frame = [&k](unsigned raw) {
        return static_cast<std::uint8_t>(k.gyro.valid_outputs(raw & 7u) | k.accel.valid_outputs(raw >> kAxes & 7u) << kAxes);
      };
      const unsigned measured = s.valid & kAllChannels;
      present = array_frame(measured);
      const std::uint8_t off_rail = array_frame(measured & ~screen.saturated);
      saturated = static_cast<std::uint8_t>(present & ~off_rail);
      stuck = static_cast<std::uint8_t>(off_rail & ~cal.valid);
    }
    health_.observe(i, present, saturated, stuck);
    if (s.temp_valid) {
      temp_sum += s.temp;
      ++temp_count;
    }
  }

  out = FusedSample{};
  out.t_ns = in.t_ns;
  out.seq = seq_++;
  out.temp = temp_count ? temp_sum / temp_count : kNaN;

  std::array<std::uint32_t, kChannels> masks{};
  push_noise(health_.evaluate(SensorType::Gyro, calibrated_, masks));
  for (int c = 0; c < kAxes; ++c) fuse_channel(c, masks[c], out);
  if (kept_.lever_arm) {
    // The accelerometers see the rotation at their own positions; bring each
    // to the centre with this sample's fused rate before fusing them.
    lever_.update_rate(out.gyro);
    for (int i = 0; i < n; ++i)
      calibrated_.sensor[i].accel =
          lever_.compensate(calibrated_.sensor[i].accel, kept_.calibration[i].position);
  }
  push_noise(health_.evaluate(SensorType::Accel, calibrated_, masks));
  for (int c = kAxes; c < kChannels; ++c) fuse_channel(c, masks[c], out);
  for (auto m : out.used_per_channel) out.used |= m;
}

}  // namespace imufuse::fusion
