#include "vectors.hpp"

#include <array>
#include <cstdint>
#include <cstdio>
#include <span>

#include "imufuse/drivers/bus_lane.hpp"
#include "imufuse/drivers/mpu_registers.hpp"
#include "imufuse/drivers/sensor_array.hpp"
#include "imufuse/drivers/uart_frame.hpp"
#include "lpc1768/onchip_fusion.hpp"

namespace {

namespace drv = imufuse::drivers;
namespace fus = imufuse::fusion;

void print(const char* name, double v) {
  char line[96];
  std::snprintf(line, sizeof line, "%s %.12e", name, v);
  vectors_print(line);
}

// An MPU at the register level, small enough for the M3: it resets, answers
// WHO_AM_I 0x68, keeps what is written and moves its data a little every read.
class TinyMpu final : public drv::RegisterBus {
 public:
  explicit TinyMpu(int seed) : seed_(seed) { reset(); }
  drv::Transfer write_register(std::uint8_t address, std::uint8_t reg, std::uint8_t value) override {
    if (address != drv::mpu::kAddress) return {drv::BusStatus::nack, 0, 0};
    if (reg == drv::mpu::reg::PWR_MGMT_1 && (value & drv::mpu::bit::H_RESET)) {
      reset();
    } else {
      regs_[reg] = value;
    }
    return {drv::BusStatus::ok, t_, ++t_};
  }
  drv::Transfer read_registers(std::uint8_t address, std::uint8_t reg, std::span<std::uint8_t> out) override {
    if (address != drv::mpu::kAddress) return {drv::BusStatus::nack, 0, 0};
    if (reg == drv::mpu::reg::ACCEL_XOUT_H) fill_sample();
    for (std::size_t k = 0; k < out.size(); ++k) out[k] = regs_[(reg + k) & 0x7F];
    return {drv::BusStatus::ok, t_, ++t_};
  }

 private:
  void reset() {
    regs_.fill(0);
    regs_[drv::mpu::reg::WHO_AM_I] = 0x68;
    regs_[drv::mpu::reg::PWR_MGMT_1] = 0x40;
  }
  void fill_sample() {
    ++n_;
    const std::int16_t w[7] = {static_cast<std::int16_t>(100 + seed_ + n_ % 5), static_cast<std::int16_t>(-50 - n_ % 3),
                               static_cast<std::int16_t>(8192 + seed_), static_cast<std::int16_t>(-521),
                               static_cast<std::int16_t>(3 * seed_ - n_ % 7), static_cast<std::int16_t>(n_ % 11 - 5),
                               static_cast<std::int16_t>(-2 + seed_)};
    for (int k = 0; k < 7; ++k) {
      regs_[drv::mpu::reg::ACCEL_XOUT_H + 2 * k] = static_cast<std::uint8_t>(static_cast<std::uint16_t>(w[k]) >> 8);
      regs_[drv::mpu::reg::ACCEL_XOUT_H + 2 * k + 1] = static_cast<std::uint8_t>(w[k]);
    }
  }
  std::array<std::uint8_t, 128> regs_{};
  int seed_;
  int n_ = 0;
  std::uint64_t t_ = 0;
};

bool frame_vectors() {
  const char check[] = "123456789";
  print("crc16_ccitt_false", drv::uart::crc16_ccitt_false(std::span(reinterpret_cast<const std::uint8_t*>(check), 9)));
  drv::uart::SampleFrame f;
  f.seq = 513;
  f.t_us = 4000000001U;
  f.n = 4;
  for (std::size_t i = 0; i < 4; ++i) {
    f.sensor[i].status = drv::BusStatus::ok;
    f.sensor[i].sample_valid = true;
    for (std::size_t k = 0; k < 14; ++k) f.sensor[i].sample[k] = static_cast<std::uint8_t>(k * 17 + i);
  }
  f.has_fused = true;
  f.fused = {0.5f, -0.25f, 0.0f, 1e-3f, 2e-3f, 9.80665f};
  std::array<std::uint8_t, drv::uart::kMaxEncoded> wire{};
  const std::size_t n = drv::uart::encode(f, wire);
  print("frame_bytes", static_cast<double>(n));
  std::uint32_t sum = 0;
  for (std::size_t k = 0; k < n; ++k) sum = sum * 31 + wire[k];
  print("frame_hash", sum);
  drv::uart::FrameReader r;
  bool got = false;
  for (std::size_t k = 0; k < n; ++k) got |= r.push(wire[k]) == drv::uart::FrameReader::Got::samples;
  print("frame_fused_az", r.samples().fused[5]);
  return got && r.samples().seq == 513 && r.samples().t_us == 4000000001U;
}

// The three steps of the firmware's tick, never inlined here, so that
// everything they put on the stack is below the frame that painted it.
__attribute__((noinline)) void step_read(drv::SensorArray& array, std::array<drv::MpuSample, 4>& s) { array.read(s); }
__attribute__((noinline)) void step_fuse(lpc1768::OnchipFusion& fusion, const std::array<drv::MpuSample, 4>& s,
                                         std::uint64_t t_ns, std::array<float, 6>& out, std::uint8_t& used) {
  fusion.process(s, t_ns, out, used);
}
__attribute__((noinline)) void step_recover(drv::SensorArray& array, std::uint64_t t_ns) { array.recover(t_ns); }

bool engine_and_fusion_vectors() {
  std::array<TinyMpu, 4> parts{TinyMpu(0), TinyMpu(1), TinyMpu(2), TinyMpu(3)};
  std::array<drv::RegisterBus*, 4> buses{&parts[0], &parts[1], &parts[2], &parts[3]};
  drv::SequentialBusArray bus(buses);
  const auto specs = drv::one_sensor_per_bus(4, drv::MpuModel::mpu6050, drv::MpuSettings{});
  drv::SensorArray array(bus, std::span(specs.data(), 4));
  struct {
    std::uint64_t t = 0;
    std::uint64_t now() const { return t; }
    void sleep_until(std::uint64_t x) { t = x > t ? x : t; }
  } clock;
  array.bring_up(clock);
  print("running_mask", array.running_mask());

  // The whole per-sample path as the firmware runs it in fused mode: the
  // engine's samples into the on-chip fusion (the core's pipeline with the
  // firmware's config).
  static lpc1768::OnchipFusion fusion;  // kilobytes: not for the stack
  if (!fusion.configure(drv::MpuSettings{}, 10, 10)) return false;
  std::array<drv::MpuSample, 4> s{};
  std::array<float, 6> out{};
  std::uint8_t used = 0;
  std::uint64_t fuse_ticks = 0, read_ticks = 0;
  const std::uint64_t mallocs = vectors_mallocs();
  vectors_stack_paint();
  for (int k = 0; k < 400; ++k) {
    const std::uint64_t t0 = vectors_elapsed();
    step_read(array, s);
    const std::uint64_t t1 = vectors_elapsed();
    step_fuse(fusion, s, static_cast<std::uint64_t>(k) * 5000000, out, used);
    const std::uint64_t t2 = vectors_elapsed();
    if (k >= 200) {  // after the filters and the health model have settled
      read_ticks += t1 - t0;
      fuse_ticks += t2 - t1;
    }
    step_recover(array, clock.t += 5000000);
  }
  const std::uint64_t stack = vectors_stack_used();
  // No heap on the chip: the engine and the fusion, 400 samples, no malloc.
  const bool no_heap = vectors_mallocs() == mallocs;
  if (!no_heap) vectors_print("the per-sample path called malloc");
  if (fuse_ticks) {
    print("m3_instructions_per_fused_sample", static_cast<double>(fuse_ticks) / 200);
    print("m3_instructions_per_engine_read", static_cast<double>(read_ticks) / 200);
    // Below the caller's frame: the engine read, the fusion and the recovery step.
    print("m3_stack_bytes_per_sample_path", static_cast<double>(stack));
  }
  print("sample0_accel_z", s[0].accel[2]);
  print("sample3_gyro_x", s[3].gyro[0]);
  const char* names[] = {"fused_gyro_x", "fused_gyro_y", "fused_gyro_z", "fused_accel_x", "fused_accel_y", "fused_accel_z"};
  for (int c = 0; c < fus::kChannels; ++c) print(names[c], out[c]);
  print("fused_used", used);
  print("reset_counter_0", static_cast<double>(array.counters(0).reset));
  return no_heap && array.running_mask() == 0b1111U && used == 0b1111U;
}

}  // namespace

bool vectors_run() {
  const bool frames = frame_vectors();
  const bool engine = engine_and_fusion_vectors();
  print("ok", frames && engine ? 1 : 0);
  return frames && engine;
}
