#include "lpc1768/onchip_fusion.hpp"

namespace lpc1768 {

namespace drv = imufuse::drivers;
namespace fus = imufuse::fusion;

namespace {

// MPU-9150 product specification (PS-MPU-9150A, rev. 4.3), tables 6.1 and
// 6.2: rate noise spectral density 0.005 deg/s/sqrt(Hz), accelerometer
// noise power spectral density 400 ug/sqrt(Hz). Only where each sensor's
// adaptive estimate starts.
constexpr fus::Real kGyroNoiseDensity = fus::Real(0.005 * 3.14159265358979 / 180);  // rad/s/sqrt(Hz)
constexpr fus::Real kAccelNoiseDensity = fus::Real(400e-6 * 9.80665);             // m/s^2/sqrt(Hz)

}  // namespace

fus::PipelineConfig onchip_pipeline_config(const drv::MpuSettings& settings, float gyro_bandwidth_hz,
                                           float accel_bandwidth_hz) {
  fus::PipelineConfig pc;
  pc.n_sensors = kOnchipSensors;
  pc.rate_hz = static_cast<fus::Real>(settings.sample_rate_hz);
  pc.method = fus::Method::Kf;
  pc.gyro = {fus::FilterTuning::By::Bandwidth, gyro_bandwidth_hz};
  pc.accel = {fus::FilterTuning::By::Bandwidth, accel_bandwidth_hz};
  for (std::size_t i = 0; i < kOnchipSensors; ++i)
    for (int c = 0; c < fus::kChannels; ++c) pc.noise_density[i][c] = c < fus::kAxes ? kGyroNoiseDensity : kAccelNoiseDensity;
  // The rails, for the saturation check: full scale is 32768 counts.
  const drv::MpuScale scale = drv::make_mpu_scale(drv::MpuModel::mpu9150, settings.gyro_range, settings.accel_range);
  pc.gate.gyro_full_scale = static_cast<fus::Real>(scale.gyro_rad_s_per_lsb * 32768);
  pc.gate.accel_full_scale = static_cast<fus::Real>(scale.accel_m_s2_per_lsb * 32768);
  return pc;
}

bool OnchipFusion::fits(std::uint32_t rate_hz, float gyro_bandwidth_hz, float accel_bandwidth_hz) {
  const auto fs = static_cast<fus::Real>(rate_hz);
  return !fus::bandwidth_error(gyro_bandwidth_hz, fs) && !fus::bandwidth_error(accel_bandwidth_hz, fs);
}

bool OnchipFusion::configure(const drv::MpuSettings& settings, float gyro_bandwidth_hz, float accel_bandwidth_hz) {
  if (!fits(settings.sample_rate_hz, gyro_bandwidth_hz, accel_bandwidth_hz)) return false;
  if (pipeline_.configure(onchip_pipeline_config(settings, gyro_bandwidth_hz, accel_bandwidth_hz)) !=
      fus::PipelineError::None)
    return false;
  gyro_bw_ = gyro_bandwidth_hz;
  accel_bw_ = accel_bandwidth_hz;
  configured_ = true;
  return true;
}

bool OnchipFusion::retune(float gyro_bandwidth_hz, float accel_bandwidth_hz) {
  const auto fs = static_cast<std::uint32_t>(pipeline_.rate_hz());
  if (!configured_ || !fits(fs, gyro_bandwidth_hz, accel_bandwidth_hz)) return false;
  pipeline_.set_tuning(fus::SensorType::Gyro, {fus::FilterTuning::By::Bandwidth, gyro_bandwidth_hz});
  pipeline_.set_tuning(fus::SensorType::Accel, {fus::FilterTuning::By::Bandwidth, accel_bandwidth_hz});
  gyro_bw_ = gyro_bandwidth_hz;
  accel_bw_ = accel_bandwidth_hz;
  return true;
}

void OnchipFusion::process(const std::array<drv::MpuSample, kOnchipSensors>& samples, std::uint64_t t_ns,
                           std::array<float, 6>& fused, std::uint8_t& used) {
  fus::ArraySample in;
  in.t_ns = static_cast<std::int64_t>(t_ns);
  in.n_sensors = kOnchipSensors;
  for (std::size_t i = 0; i < kOnchipSensors; ++i) {
    fus::SensorSample& s = in.sensor[i];
    for (std::size_t a = 0; a < 3; ++a) {
      s.gyro[a] = static_cast<fus::Real>(samples[i].gyro[a]);
      s.accel[a] = static_cast<fus::Real>(samples[i].accel[a]);
    }
    s.temp = static_cast<fus::Real>(samples[i].temp_c);
    s.temp_valid = samples[i].valid;
    s.valid = samples[i].valid ? fus::kAllChannels : 0;
  }
  fus::FusedSample out;
  pipeline_.process(in, out);
  for (int c = 0; c < fus::kChannels; ++c) fused[c] = static_cast<float>(out.channel(c));
  used = static_cast<std::uint8_t>(out.used);
}

}  // namespace lpc1768
