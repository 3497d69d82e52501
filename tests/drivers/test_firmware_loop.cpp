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

struct Rig {
  Rig() : sims(4, drv::MpuModel::mpu9150, true, drv::BitBangTiming::for_rate(400000)), loop(sims.bus(), link, 200) {
    loop.bring_up(sims);
  }
  void ticks(int n) {
    for (int k = 0; k < n; ++k) {
      sims.sleep_until(sims.now() + 5000000);
      loop.tick(sims.now(), static_cast<std::uint32_t>(sims.now() / 1000));
    }
  }
  // Everything sent so far, read back as the daemon will.
  std::vector<uart::FrameReader::Got> read_back(uart::FrameReader& r, std::vector<uart::SampleFrame>& frames,
                                                std::vector<uart::Ack>& acks) {
    std::vector<uart::FrameReader::Got> got;
    for (std::uint8_t b : link.sent) {
      const auto g = r.push(b);
      if (g == uart::FrameReader::Got::nothing) continue;
      got.push_back(g);
      if (g == uart::FrameReader::Got::samples) frames.push_back(r.samples());
      if (g == uart::FrameReader::Got::ack) acks.push_back(r.ack());
    }
    link.sent.clear();
    return got;
  }
  drv::sim::SimWireArray sims;
  MemoryLink link;
  FirmwareLoop loop;
};

TEST(FirmwareLoop, EveryTickIsOneFrameWithEachSensorsRawSample) {
  Rig rig;
  ASSERT_EQ(rig.loop.array().running_mask(), 0b1111U);
  rig.ticks(10);
  uart::FrameReader r;
  std::vector<uart::SampleFrame> frames;
  std::vector<uart::Ack> acks;
  rig.read_back(r, frames, acks);
  ASSERT_EQ(frames.size(), 10U);
  EXPECT_EQ(r.counters().crc + r.counters().cobs + r.counters().malformed, 0U);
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
  EXPECT_EQ(rig.loop.frames_sent(), 10U);
}

TEST(FirmwareLoop, CommandsAreAnsweredAndARateChangeIsAskedFor) {
  Rig rig;
  rig.link.send({1, uart::Op::ping, 0, 0, 0, 0});
  rig.link.send({2, uart::Op::rate, 1000, 0, 0, 0});   // above what the link carries
  rig.link.send({3, uart::Op::mode, 0, 0, 0, uart::kModeFused});  // not in this build
  rig.link.send({4, uart::Op::bandwidth, 0, 20.0f, 5.0f, 0});  // the on-chip fusion's: not in this build
  rig.link.send({5, uart::Op::rate, 100, 0, 0, 0});
  EXPECT_EQ(rig.loop.poll(), FirmwareLoop::Action::rate_changed);
  EXPECT_EQ(rig.loop.rate_hz(), 100U);
  uart::FrameReader r;
  std::vector<uart::SampleFrame> frames;
  std::vector<uart::Ack> acks;
  rig.read_back(r, frames, acks);
  ASSERT_EQ(acks.size(), 5U);
  const uart::AckStatus want[] = {uart::AckStatus::ok, uart::AckStatus::bad_value, uart::AckStatus::bad_value,
                                  uart::AckStatus::bad_value, uart::AckStatus::ok};
  for (std::size_t k = 0; k < acks.size(); ++k) {
    EXPECT_EQ(acks[k].seq, k + 1);
    EXPECT_EQ(acks[k].status, want[k]) << k;
  }
  // The caller rebuilds the array at the new rate: SMPLRT_DIV 9 for 100 Hz.
  rig.loop.bring_up(rig.sims);
  EXPECT_EQ(rig.loop.array().driver(0).config().sample_rate_hz(), 100.0);
  EXPECT_EQ(rig.loop.array().running_mask(), 0b1111U);
}

TEST(FirmwareLoop, AFullLinkDropsWholeFramesAndCountsThem) {
  Rig rig;
  rig.link.room = 50;  // less than a frame
  rig.ticks(3);
  EXPECT_EQ(rig.loop.frames_dropped(), 3U);
  EXPECT_EQ(rig.loop.frames_sent(), 0U);
  rig.link.room = 1U << 20;
  rig.ticks(1);
  uart::FrameReader r;
  std::vector<uart::SampleFrame> frames;
  std::vector<uart::Ack> acks;
  rig.read_back(r, frames, acks);
  ASSERT_EQ(frames.size(), 1U) << "the ones that did not fit are not sent at all; the next is whole";
  EXPECT_EQ(r.counters().too_long + r.counters().crc + r.counters().cobs, 0U);
  EXPECT_EQ(frames[0].seq, 3) << "the seq counts the lost ones: the daemon sees the gap";
}

}  // namespace
}  // namespace lpc1768::test
