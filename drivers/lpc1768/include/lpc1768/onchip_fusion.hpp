// The firmware's own fusion, for the link's fused mode: the numeric core,
// unchanged (in float on the M3, fusion/real.hpp), on the four sensors'
// datasheet-scaled samples. The chip has no calibration and no config file:
// every sensor starts at the MPU-9150's datasheet noise densities, and the
// health model's adaptive noise estimate learns each one's own within a few
// of its 2 s time constants. Calibrated fusion stays the daemon's: run the
// link in raw mode. Portable: no heap, no exceptions.
#pragma once

#include <array>
#include <cstdint>

#include "imufuse/drivers/mpu_config.hpp"
#include "imufuse/drivers/mpu_sample.hpp"
#include "imufuse/fusion/pipeline.hpp"

namespace lpc1768 {

inline constexpr std::size_t kOnchipSensors = 4;

// The pipeline the chip runs, for `settings` (rate, ranges) and the two
// filter bandwidths; tests/m3 measures exactly this one.
imufuse::fusion::PipelineConfig onchip_pipeline_config(const imufuse::drivers::MpuSettings& settings,
                                                       float gyro_bandwidth_hz, float accel_bandwidth_hz);

class OnchipFusion {
 public:
  // False (and the old setting kept) when a bandwidth does not fit the rate:
  // at least 1e-6 Hz and below half of it, as the daemon's own rule.
  bool configure(const imufuse::drivers::MpuSettings& settings, float gyro_bandwidth_hz, float accel_bandwidth_hz);
  static bool fits(std::uint32_t rate_hz, float gyro_bandwidth_hz, float accel_bandwidth_hz);

  // One sample of every sensor in; the fused gyro xyz (rad/s), accel xyz
  // (m/s^2) and the sensors fused out. A sensor whose read failed is left out.
  void process(const std::array<imufuse::drivers::MpuSample, kOnchipSensors>& samples, std::uint64_t t_ns,
               std::array<float, 6>& fused, std::uint8_t& used);

  // New bandwidths, the filter states kept (no jump in the output); false
  // and nothing changed when they do not fit the configured rate.
  bool retune(float gyro_bandwidth_hz, float accel_bandwidth_hz);

  bool configured() const { return configured_; }
  float gyro_bandwidth_hz() const { return gyro_bw_; }
  float accel_bandwidth_hz() const { return accel_bw_; }

 private:
  imufuse::fusion::Pipeline pipeline_;
  float gyro_bw_ = 10, accel_bw_ = 10;
  bool configured_ = false;
};

}  // namespace lpc1768
