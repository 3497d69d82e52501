// The firmware's loop, built for the host on the wire-level simulator: what
// it sends is what the daemon will read, and every command gets its ack.
#include <gtest/gtest.h>

#include <deque>
#include <vector>

#include "imufuse/drivers/sim/sim_arrays.hpp"
#include "lpc1768/firmware_loop.hpp"

namespace lpc1768::test {
namespace {

namespace drv = imufuse::drivers;
namespace uart = imufuse::drivers::uart;

// Both ends of the link in memory; `room` bytes free at most (a full ring).
struct MemoryLink final : ByteLink {
  bool write(std::span<const std::uint8_t> b) override {
    if (b.size() > room) return false;
    sent.insert(sent.end(), b.begin(), b.end());
    return true;
  }
  int read() override {
    if (incoming.empty()) return -1;
    const int b = incoming.front();
    incoming.pop_front();
    return b;
  }
  void send(const uart::Command& c) {
    std::vector<std::uint8_t> f(uart::kMaxEncoded);
    f.resize(uart::encode(c, f));
    incoming.insert(incoming.end(), f.begin(), f.end());
  }
  std::vector<std::uint8_t> sent;
  std::deque<std::uint8_t> incoming;
  std::size_t room = 1U << 20;
};

// Four MPU-9150s, one a bus; `unwired` names a bus whose part never answers.
std::array<drv::sim::SimPart, drv::kMaxBuses> parts(int unwired) {
  auto p = drv::sim::one_part_per_bus(4, drv::MpuModel::mpu9150);
  if (unwired >= 0) p[static_cast<std::size_t>(unwired)].wired = false;
  return p;
}

struct Rig {
  explicit Rig(int unwired = -1)
      : parts_(parts(unwired)),
        sims(std::span(parts_.data(), 4), 4, true, drv::BitBangTiming::for_rate(400000)),
        loop(sims.bus(), link, 200) {
    loop.bring_up(sims);
  }
  void ticks(int n) {
    for (int k = 0; k < n; ++k) {
      sims.sleep_until(sims.now() + 5000000);
      loop.tick(sims.now(), static_cast<std::uint32_t>(sims.now() / 1000));
    }
  }
  // Everything sent since the last call, read back as the daemon will, into
  // frames and acks.
  void read_back() {
    for (std::uint8_t b : link.sent) {
      const auto g = reader.push(b);
      if (g == uart::FrameReader::Got::samples) frames.push_back(reader.samples());
      if (g == uart::FrameReader::Got::ack) acks.push_back(reader.ack());
      if (g == uart::FrameReader::Got::counters) counters.push_back(reader.counters_frame());
    }
    link.sent.clear();
  }
  // The acks so far are `want`, in order, answering commands 1, 2, ...
  void expect_acks(std::initializer_list<uart::AckStatus> want) const {
    ASSERT_EQ(acks.size(), want.size());
    std::size_t k = 0;
    for (uart::AckStatus w : want) {
      EXPECT_EQ(acks[k].seq, k + 1);
      EXPECT_EQ(acks[k].status, w) << "command " << k + 1;
      ++k;
    }
  }
  std::array<drv::sim::SimPart, drv::kMaxBuses> parts_;
  drv::sim::SimWireArray sims;
  MemoryLink link;
  FirmwareLoop loop;
  uart::FrameReader reader;
  std::vector<uart::SampleFrame> frames;
  std::vector<uart::Ack> acks;
  std::vector<uart::CountersFrame> counters;
};

TEST(FirmwareLoop, EveryTickIsOneFrameWithEachSensorsRawSample) {
  Rig rig;
  ASSERT_EQ(rig.loop.array().running_mask(), 0b1111U);
  rig.ticks(10);
  rig.read_back();
  const auto& frames = rig.frames;
  ASSERT_EQ(frames.size(), 10U);
  EXPECT_EQ(rig.reader.counters().crc + rig.reader.counters().cobs + rig.reader.counters().malformed, 0U);
  int mags = 0;
  for (std::size_t k = 0; k < frames.size(); ++k) {
    EXPECT_EQ(frames[k].seq, k);
    ASSERT_EQ(frames[k].n, 4);
    EXPECT_FALSE(frames[k].has_fused);
    for (const auto& s : frames[k].sensor) {
      EXPECT_EQ(s.status, drv::BusStatus::ok);
      ASSERT_TRUE(s.sample_valid);
      // The simulated parts sit still: accel z is 1 g at the 4 g range's 8192 LSB/g (big-endian).
      const auto az = static_cast<std::int16_t>(s.sample[4] << 8 | s.sample[5]);
      EXPECT_NEAR(az, 8192, 100);
      mags += s.mag_valid;
      if (s.mag_valid) {
        // The simulated AK8975's (20, -5, 42) uT, in the MPU's axes, in 0.1 uT.
        EXPECT_NEAR(s.mag[0], -50, 4);
        EXPECT_NEAR(s.mag[1], 200, 4);
        EXPECT_NEAR(s.mag[2], -420, 4);
      }
    }
    if (k) {
      EXPECT_GT(frames[k].t_us, frames[k - 1].t_us);
    }
  }
  EXPECT_GE(mags, 16) << "the AK8975s, every other tick";
  // And the driver counters, at the start: nothing has gone wrong.
  ASSERT_EQ(rig.counters.size(), 1U);
  EXPECT_EQ(rig.counters[0].seq, 0);
  ASSERT_EQ(rig.counters[0].n, 4);
  for (const auto& c : rig.counters[0].sensor)
    for (const auto& f : drv::kMpuCounterFields) EXPECT_EQ(c.*f.member, 0U) << f.name;
  EXPECT_EQ(rig.loop.frames_sent(), 11U);
}

TEST(FirmwareLoop, TheDriverCountersGoToTheHostOnceASecond) {
  Rig rig(2);  // bus 2's part never answers
  EXPECT_EQ(rig.loop.array().running_mask(), 0b1011U);
  rig.ticks(401);
  rig.read_back();
  ASSERT_EQ(rig.frames.size(), 401U);
  ASSERT_EQ(rig.counters.size(), 3U) << "at 0, 1 and 2 s";
  EXPECT_EQ(rig.counters[1].seq, 200);
  EXPECT_EQ(rig.counters[2].seq, 400);
  // What the engine counts is what arrives, by the same names.
  for (std::size_t i = 0; i < 4; ++i)
    for (const auto& f : drv::kMpuCounterFields)
      EXPECT_EQ(rig.counters[2].sensor[i].*f.member, rig.loop.array().counters(i).*f.member) << i << " " << f.name;
  EXPECT_GT(rig.counters[2].sensor[2].nack, rig.counters[1].sensor[2].nack) << "the engine keeps looking for it";
  EXPECT_EQ(rig.counters[2].sensor[0].bad_transfer, 0U);
}

TEST(FirmwareLoop, CommandsAreAnsweredAndARateChangeIsAskedFor) {
  Rig rig;
  rig.link.send({1, uart::Op::ping, 0, 0, 0, 0});
  rig.link.send({2, uart::Op::rate, 1000, 0, 0, 0});   // above what the link carries
  rig.link.send({3, uart::Op::mode, 0, 0, 0, 4});                 // no such mode bit
  rig.link.send({4, uart::Op::bandwidth, 0, 120.0f, 5.0f, 0});   // not below half of 200 Hz
  rig.link.send({5, uart::Op::rate, 100, 0, 0, 0});
  EXPECT_EQ(rig.loop.poll(), FirmwareLoop::Action::rate_changed);
  EXPECT_EQ(rig.loop.rate_hz(), 100U);
  rig.read_back();
  using S = uart::AckStatus;
  rig.expect_acks({S::ok, S::bad_value, S::bad_value, S::bad_value, S::ok});
  // The caller rebuilds the array at the new rate: SMPLRT_DIV 9 for 100 Hz.
  rig.loop.bring_up(rig.sims);
  EXPECT_EQ(rig.loop.array().driver(0).config().sample_rate_hz(), 100.0);
  EXPECT_EQ(rig.loop.array().running_mask(), 0b1111U);
}

TEST(FirmwareLoop, FusedModeSendsTheOnChipFusionWithOrWithoutTheSensors) {
  Rig rig;
  rig.link.send({1, uart::Op::bandwidth, 0, 20.0f, 5.0f, 0});
  rig.link.send({2, uart::Op::mode, 0, 0, 0, uart::kModeRaw | uart::kModeFused});
  EXPECT_EQ(rig.loop.poll(), FirmwareLoop::Action::none);
  EXPECT_TRUE(rig.loop.fusion().configured());
  EXPECT_EQ(rig.loop.fusion().gyro_bandwidth_hz(), 20.0f);
  EXPECT_EQ(rig.loop.fusion().accel_bandwidth_hz(), 5.0f);
  rig.ticks(200);
  rig.read_back();
  const auto& frames = rig.frames;
  rig.expect_acks({uart::AckStatus::ok, uart::AckStatus::ok});
  ASSERT_EQ(frames.size(), 200U);
  for (const auto& f : frames) {
    ASSERT_EQ(f.n, 4) << "raw and fused: the sensors still come";
    ASSERT_TRUE(f.has_fused);
    EXPECT_EQ(f.used, 0b1111U);
  }
  // The simulated parts sit still with 1 g on z: so does the fused output,
  // once its 5 Hz filter has settled.
  const auto& last = frames.back();
  for (int a = 0; a < 3; ++a) EXPECT_NEAR(last.fused[a], 0.0f, 0.02f) << "gyro " << a;
  EXPECT_NEAR(last.fused[3], 0.0f, 0.1f);
  EXPECT_NEAR(last.fused[4], 0.0f, 0.1f);
  EXPECT_NEAR(last.fused[5], 9.80665f, 0.1f);

  // Fused only: no sensor records, 39 bytes on the wire instead of 127.
  rig.link.send({3, uart::Op::mode, 0, 0, 0, uart::kModeFused});
  rig.loop.poll();
  rig.ticks(1);  // the 201st tick: its counters frame goes too
  rig.read_back();
  EXPECT_EQ(rig.acks.back().status, uart::AckStatus::ok);
  rig.ticks(1);
  EXPECT_EQ(rig.link.sent.size(), 39U) << "one fused-only frame";
  rig.read_back();
  EXPECT_EQ(frames.back().n, 0);
  EXPECT_TRUE(frames.back().has_fused);
  EXPECT_NEAR(frames.back().fused[5], 9.80665f, 0.1f) << "the filter kept its state across the mode change";
}

TEST(FirmwareLoop, InFusedModeTheRateAndTheBandwidthsMustFitEachOther) {
  Rig rig;
  rig.link.send({1, uart::Op::mode, 0, 0, 0, uart::kModeFused});  // 10 Hz filters at 200 Hz
  rig.link.send({2, uart::Op::rate, 20, 0, 0, 0});                // 10 Hz is not below 20 / 2
  rig.link.send({3, uart::Op::bandwidth, 0, 4.0f, 4.0f, 0});
  rig.link.send({4, uart::Op::rate, 20, 0, 0, 0});                // now it fits
  rig.link.send({5, uart::Op::mode, 0, 0, 0, 0});                 // nothing at all: refused
  EXPECT_EQ(rig.loop.poll(), FirmwareLoop::Action::rate_changed);
  EXPECT_EQ(rig.loop.rate_hz(), 20U);
  EXPECT_EQ(rig.loop.mode(), uart::kModeFused);
  rig.read_back();
  using S = uart::AckStatus;
  rig.expect_acks({S::ok, S::bad_value, S::ok, S::ok, S::bad_value});
  // The caller rebuilds the array at the new rate; the fusion comes back at it.
  rig.loop.bring_up(rig.sims);
  EXPECT_TRUE(rig.loop.fusion().configured());
  EXPECT_EQ(rig.loop.fusion().gyro_bandwidth_hz(), 4.0f);
}

TEST(FirmwareLoop, AFullLinkDropsWholeFramesAndCountsThem) {
  Rig rig;
  rig.link.room = 50;  // less than a frame
  rig.ticks(3);
  EXPECT_EQ(rig.loop.frames_dropped(), 4U) << "three sample frames and the first counters";
  EXPECT_EQ(rig.loop.frames_sent(), 0U);
  rig.link.room = 1U << 20;
  rig.ticks(1);
  rig.read_back();
  const auto& frames = rig.frames;
  ASSERT_EQ(frames.size(), 1U) << "the ones that did not fit are not sent at all; the next is whole";
  EXPECT_EQ(rig.reader.counters().too_long + rig.reader.counters().crc + rig.reader.counters().cobs, 0U);
  EXPECT_EQ(frames[0].seq, 3) << "the seq counts the lost ones: the daemon sees the gap";
}

}  // namespace
}  // namespace lpc1768::test
