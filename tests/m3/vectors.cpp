#include "vectors.hpp"

#include <array>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <span>

#include "imufuse/drivers/bus_lane.hpp"
#include "imufuse/drivers/mpu_registers.hpp"
#include "imufuse/drivers/sensor_array.hpp"
#include "imufuse/drivers/uart_frame.hpp"
#include "lpc1768/firmware_loop.hpp"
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
// WHO_AM_I 0x68, keeps what is written and moves its data a little every
// read; with `swing`, all of them the same triangle wave of that many counts
// (an array that moves), and an AK8975 behind it. It counts the bytes each
// transaction puts on the wire.
class TinyMpu final : public drv::RegisterBus {
 public:
  explicit TinyMpu(int seed, int swing = 0) : seed_(seed), swing_(swing) { reset(); }
  drv::Transfer write_register(std::uint8_t address, std::uint8_t reg, std::uint8_t value) override {
    if (address == drv::ak8975::kAddress && swing_) {
      count(3);
      ak_[reg & 0x1F] = value;
      return {drv::BusStatus::ok, t_, ++t_};
    }
    if (address != drv::mpu::kAddress) return {drv::BusStatus::nack, 0, 0};
    count(3);
    if (reg == drv::mpu::reg::PWR_MGMT_1 && (value & drv::mpu::bit::H_RESET)) {
      reset();
    } else {
      regs_[reg] = value;
    }
    return {drv::BusStatus::ok, t_, ++t_};
  }
  drv::Transfer read_registers(std::uint8_t address, std::uint8_t reg, std::span<std::uint8_t> out) override {
    const bool ak = address == drv::ak8975::kAddress && swing_;
    if (address != drv::mpu::kAddress && !ak) return {drv::BusStatus::nack, 0, 0};
    count(3 + out.size());  // address + W, register, address + R, the data
    if (ak) {
      if (reg == drv::ak8975::reg::ST1) fill_field();
      for (std::size_t k = 0; k < out.size(); ++k) out[k] = ak_[(reg + k) & 0x1F];
      return {drv::BusStatus::ok, t_, ++t_};
    }
    if (reg == drv::mpu::reg::ACCEL_XOUT_H) fill_sample();
    for (std::size_t k = 0; k < out.size(); ++k) out[k] = regs_[(reg + k) & 0x7F];
    return {drv::BusStatus::ok, t_, ++t_};
  }
  // Bit times on the wire so far: 9 a byte and, as the bit-bang engine
  // times them at 400 kHz, about 2 for the START, repeated START and STOP
  // (bench_bitbang: a 14-byte read is 155 bit times, 387.5 us).
  std::uint64_t bit_times() const { return bit_times_; }

 private:
  void count(std::size_t bytes) { bit_times_ += 9 * bytes + 2; }
  void reset() {
    regs_.fill(0);
    regs_[drv::mpu::reg::WHO_AM_I] = 0x68;
    regs_[drv::mpu::reg::PWR_MGMT_1] = 0x40;
    ak_.fill(0);
    ak_[drv::ak8975::reg::WIA] = drv::ak8975::kWia;
    for (int a = 0; a < 3; ++a) ak_[drv::ak8975::reg::ASAX + a] = 128;
  }
  int wave() const { return swing_ * (2 * std::abs(n_ % 64 - 32) - 32) / 32; }  // +-swing, 64 samples
  void fill_sample() {
    ++n_;
    const int m = wave();
    const std::int16_t w[7] = {static_cast<std::int16_t>(100 + seed_ + n_ % 5 + m), static_cast<std::int16_t>(-50 - n_ % 3 - m),
                               static_cast<std::int16_t>(8192 + seed_ + m / 2), static_cast<std::int16_t>(-521),
                               static_cast<std::int16_t>(3 * seed_ - n_ % 7 + m), static_cast<std::int16_t>(n_ % 11 - 5 - m),
                               static_cast<std::int16_t>(-2 + seed_ + m / 2)};
    for (int k = 0; k < 7; ++k) {
      regs_[drv::mpu::reg::ACCEL_XOUT_H + 2 * k] = static_cast<std::uint8_t>(static_cast<std::uint16_t>(w[k]) >> 8);
      regs_[drv::mpu::reg::ACCEL_XOUT_H + 2 * k + 1] = static_cast<std::uint8_t>(w[k]);
    }
  }
  void fill_field() {
    const std::int16_t h[3] = {static_cast<std::int16_t>(150 + seed_ + wave() / 16), static_cast<std::int16_t>(-80),
                               static_cast<std::int16_t>(400 - seed_)};
    ak_[drv::ak8975::reg::ST1] = drv::ak8975::bit::DRDY;
    for (int a = 0; a < 3; ++a) {
      ak_[drv::ak8975::reg::ST1 + 1 + 2 * a] = static_cast<std::uint8_t>(h[a]);  // little-endian
      ak_[drv::ak8975::reg::ST1 + 2 + 2 * a] = static_cast<std::uint8_t>(static_cast<std::uint16_t>(h[a]) >> 8);
    }
    ak_[drv::ak8975::reg::ST1 + 7] = 0;  // ST2: no overflow
  }
  std::array<std::uint8_t, 128> regs_{};
  std::array<std::uint8_t, 32> ak_{};
  int seed_, swing_;
  int n_ = 0;
  std::uint64_t t_ = 0;
  std::uint64_t bit_times_ = 0;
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

// The engine's clock for bring-up: time moves only when it is asked to wait.
struct StepClock {
  std::uint64_t t = 0;
  std::uint64_t now() const { return t; }
  void sleep_until(std::uint64_t x) { t = x > t ? x : t; }
};

// The engine and the fusion as the firmware's fused mode runs them, on four
// parts that are still or, with `swing`, move (the health model's motion
// term then works for every sensor and channel: the costly case).
bool engine_and_fusion_vectors(int swing, const char* tag) {
  std::array<TinyMpu, 4> parts{TinyMpu(0, swing), TinyMpu(1, swing), TinyMpu(2, swing), TinyMpu(3, swing)};
  std::array<drv::RegisterBus*, 4> buses{&parts[0], &parts[1], &parts[2], &parts[3]};
  drv::SequentialBusArray bus(buses);
  const auto specs = drv::one_sensor_per_bus(4, drv::MpuModel::mpu6050, drv::MpuSettings{});
  drv::SensorArray array(bus, std::span(specs.data(), 4));
  StepClock clock;
  array.bring_up(clock);
  // The vectors of the moving array start with `tag`; its m3_ figures end with "_moving".
  char name[64];
  auto named = [&](const char* what) {
    std::snprintf(name, sizeof name, what, what[0] == 'm' && what[1] == '3' ? (swing ? "_moving" : "") : tag);
    return name;
  };
  print(named("%srunning_mask"), array.running_mask());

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
    print(named("m3_instructions_per_fused_sample%s"), static_cast<double>(fuse_ticks) / 200);
    print(named("m3_instructions_per_engine_read%s"), static_cast<double>(read_ticks) / 200);
    // Below the caller's frame: the engine read, the fusion and the recovery step.
    print(named("m3_stack_bytes_per_sample_path%s"), static_cast<double>(stack));
  }
  print(named("%ssample0_accel_z"), s[0].accel[2]);
  print(named("%ssample3_gyro_x"), s[3].gyro[0]);
  const char* names[] = {"%sfused_gyro_x", "%sfused_gyro_y", "%sfused_gyro_z", "%sfused_accel_x", "%sfused_accel_y", "%sfused_accel_z"};
  for (int c = 0; c < fus::kChannels; ++c) print(named(names[c]), out[c]);
  print(named("%sfused_used"), used);
  print(named("%sreset_counter_0"), static_cast<double>(array.counters(0).reset));
  return no_heap && array.running_mask() == 0b1111U && used == 0b1111U;
}

// The link as the loop sees it: commands in, every byte out counted.
class CountingLink final : public lpc1768::ByteLink {
 public:
  bool write(std::span<const std::uint8_t> bytes) override {
    sent += bytes.size();
    return true;
  }
  int read() override { return next < used ? in[next++] : -1; }
  void command(const drv::uart::Command& c) {
    std::array<std::uint8_t, drv::uart::kMaxEncoded> wire{};
    const std::size_t n = drv::uart::encode(c, wire);
    for (std::size_t k = 0; k < n && used < in.size(); ++k) in[used++] = wire[k];
  }
  std::array<std::uint8_t, 64> in{};
  std::size_t used = 0, next = 0;
  std::uint64_t sent = 0;
};

__attribute__((noinline)) void step_tick(lpc1768::FirmwareLoop& loop, std::uint64_t now_ns, std::uint32_t t_us) {
  loop.tick(now_ns, t_us);
}

// The firmware's whole tick (FirmwareLoop, as main() runs it) on a moving
// array of MPU-9150s in raw + fused mode: the lockstep read and re-check,
// the magnetometers when due, the on-chip fusion, the frames. Counted: the
// instructions (with the parts' own emulation, so a little over the chip's)
// and the bit times on the wire, which the bit-banged bus spends
// busy-waiting on the chip.
bool tick_vectors() {
  std::array<TinyMpu, 4> parts{TinyMpu(0, 2000), TinyMpu(1, 2000), TinyMpu(2, 2000), TinyMpu(3, 2000)};
  std::array<drv::RegisterBus*, 4> buses{&parts[0], &parts[1], &parts[2], &parts[3]};
  drv::SequentialBusArray bus(buses);
  CountingLink link;
  static lpc1768::FirmwareLoop loop(bus, link, 200);  // the fusion's kilobytes: not for the stack
  StepClock clock;
  loop.bring_up(clock);
  drv::uart::Command mode;
  mode.seq = 1;
  mode.op = drv::uart::Op::mode;
  mode.mode = drv::uart::kModeRaw | drv::uart::kModeFused;
  link.command(mode);
  loop.poll();
  std::uint64_t instructions = 0, bits = 0, bytes = 0;
  for (int k = 0; k < 400; ++k) {
    const std::uint64_t b0 = parts[0].bit_times(), s0 = link.sent;
    const std::uint64_t t0 = vectors_elapsed();
    step_tick(loop, clock.t, static_cast<std::uint32_t>(clock.t / 1000));
    const std::uint64_t t1 = vectors_elapsed();
    if (k >= 200) {
      instructions += t1 - t0;
      bits += parts[0].bit_times() - b0;
      bytes += link.sent - s0;
    }
    clock.t += 5000000;
  }
  print("m3_instructions_per_tick", static_cast<double>(instructions) / 200);
  print("m3_bus_bit_times_per_tick", static_cast<double>(bits) / 200);
  print("m3_uart_bytes_per_tick", static_cast<double>(bytes) / 200);
  print("tick_mode", loop.mode());
  print("tick_running_mask", loop.array().running_mask());
  print("tick_frames", static_cast<double>(loop.frames_sent()));
  return loop.mode() == (drv::uart::kModeRaw | drv::uart::kModeFused) && loop.array().running_mask() == 0b1111U;
}

}  // namespace

bool vectors_run() {
  const bool frames = frame_vectors();
  const bool still = engine_and_fusion_vectors(0, "");
  const bool moving = engine_and_fusion_vectors(2000, "moving_");
  const bool tick = tick_vectors();
  print("ok", frames && still && moving && tick ? 1 : 0);
  return frames && still && moving && tick;
}
