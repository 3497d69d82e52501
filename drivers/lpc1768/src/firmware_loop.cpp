#include "lpc1768/firmware_loop.hpp"

namespace lpc1768 {

namespace drv = imufuse::drivers;
namespace uart = imufuse::drivers::uart;

FirmwareLoop::FirmwareLoop(drv::ParallelBus& bus, ByteLink& link, std::uint32_t rate_hz)
    : bus_(bus), link_(link), rate_hz_(rate_hz) {}

void FirmwareLoop::build() {
  settings_ = drv::MpuSettings{};
  settings_.sample_rate_hz = rate_hz_;
  settings_.magnetometer = true;  // an MPU-9150's AK8975; a 6050 simply has none
  // Every 100 ms, as PX4 does: one every tick was 1.9 % of the M3 on the bus.
  settings_.recheck_hz = 10;
  const auto specs = drv::one_sensor_per_bus(kSensors, drv::MpuModel::mpu9150, settings_);
  array_.emplace(bus_, std::span(specs.data(), kSensors));
  // The commands only allow a rate and bandwidths that fit each other.
  if (mode_ & uart::kModeFused) fusion_.configure(settings_, gyro_bw_, accel_bw_);
}

void FirmwareLoop::tick(std::uint64_t now_ns, std::uint32_t t_us) {
  array_->read(samples_);
  array_->read_magnetometers(now_ns, mags_);
  uart::SampleFrame f;
  f.seq = seq_++;
  f.t_us = t_us;
  f.n = mode_ & uart::kModeRaw ? kSensors : 0;
  if (mode_ & uart::kModeFused) {
    fusion_.process(samples_, now_ns, f.fused, f.used);
    f.has_fused = true;
  }
  for (std::size_t i = 0; i < f.n; ++i) {
    uart::SensorRecord& r = f.sensor[i];
    r.status = samples_[i].status;
    r.sample_valid = samples_[i].valid;
    drv::encode_mpu_raw(samples_[i].raw, r.sample);
    r.mag_valid = mags_[i].valid;
    if (!r.mag_valid) continue;  // the frame's field stays zero
    for (std::size_t a = 0; a < 3; ++a) {
      // Rounded to 0.1 uT, no std::lround: the M3 build has no libm in the
      // loop. In float, whose 24 bits hold the 16 the frame keeps: in
      // double, on a part without an FPU, this was a tenth of the tick.
      constexpr float kUnitsPerTesla = static_cast<float>(1 / uart::kMagTeslaPerUnit);
      float units = static_cast<float>(mags_[i].field[a]) * kUnitsPerTesla;
      units = units < -32767.0f ? -32767.0f : units > 32767.0f ? 32767.0f : units;  // a corrupted read must not overflow
      r.mag[a] = static_cast<std::int16_t>(units < 0 ? units - 0.5f : units + 0.5f);
    }
  }
  std::array<std::uint8_t, uart::kMaxEncoded> out;  // encode() fills what it sends
  send(std::span(out.data(), uart::encode(f, out)));
  // Once a second, and right after a start, the driver counters.
  if (ticks_to_counters_ == 0) {
    uart::CountersFrame c;
    c.seq = f.seq;
    c.n = kSensors;
    for (std::size_t i = 0; i < kSensors; ++i) c.sensor[i] = array_->counters(i);
    send(std::span(out.data(), uart::encode(c, out)));
    ticks_to_counters_ = rate_hz_;
  }
  --ticks_to_counters_;
  array_->recover(now_ns);
}

void FirmwareLoop::send(std::span<const std::uint8_t> frame) {
  if (link_.write(frame)) ++sent_;
  else ++dropped_;
}

FirmwareLoop::Action FirmwareLoop::poll() {
  Action action = Action::none;
  for (int b; (b = link_.read()) >= 0;) {
    if (reader_.push(static_cast<std::uint8_t>(b)) == uart::FrameReader::Got::command) answer(reader_.command(), action);
  }
  return action;
}

void FirmwareLoop::answer(const uart::Command& c, Action& action) {
  uart::Ack a{c.seq, c.op, uart::AckStatus::ok};
  switch (c.op) {
    case uart::Op::rate:
      // The MPU's divider gives 1000/k Hz: a rate between those would send
      // repeated samples as new ones. The frames need ~25 kB/s at 200 Hz.
      // In fused mode the bandwidths must stay below half the new rate.
      if (c.rate_hz < 4 || c.rate_hz > 500 || 1000 % c.rate_hz != 0 ||
          ((mode_ & uart::kModeFused) && !OnchipFusion::fits(c.rate_hz, gyro_bw_, accel_bw_))) {
        a.status = uart::AckStatus::bad_value;
      } else if (c.rate_hz != rate_hz_) {
        rate_hz_ = c.rate_hz;
        action = Action::rate_changed;
      }
      break;
    case uart::Op::bandwidth:
      // Taken in any mode, for the fusion now or when it is turned on.
      if (!OnchipFusion::fits(rate_hz_, c.gyro_bandwidth_hz, c.accel_bandwidth_hz)) {
        a.status = uart::AckStatus::bad_value;
      } else {
        gyro_bw_ = c.gyro_bandwidth_hz;
        accel_bw_ = c.accel_bandwidth_hz;
        if (fusion_.configured()) fusion_.retune(gyro_bw_, accel_bw_);
      }
      break;
    case uart::Op::mode:
      if (c.mode == 0 || (c.mode & ~(uart::kModeRaw | uart::kModeFused)) ||
          ((c.mode & uart::kModeFused) && !OnchipFusion::fits(rate_hz_, gyro_bw_, accel_bw_))) {
        a.status = uart::AckStatus::bad_value;
      } else {
        // Turned on, the fusion starts afresh; it keeps its state while on.
        if ((c.mode & uart::kModeFused) && !(mode_ & uart::kModeFused)) fusion_.configure(settings_, gyro_bw_, accel_bw_);
        mode_ = c.mode;
      }
      break;
    case uart::Op::ping: break;
    default: a.status = uart::AckStatus::unknown_op;
  }
  std::array<std::uint8_t, uart::kMaxEncoded> out;  // encode() fills what it sends
  send(std::span(out.data(), uart::encode(a, out)));
}

}  // namespace lpc1768
