// The LPC1768 FIO line port against a fake register block that behaves as
// UM10360 says: FIOMASK'ed bits are neither written nor read, and a pin in
// open-drain mode is low when its latch is 0 or something outside pulls it.
#include <gtest/gtest.h>

#include <array>
#include <cstdint>

#include "imufuse/drivers/bitbang_bus.hpp"
#include "imufuse/drivers/sim/sim_arrays.hpp"
#include "imufuse/drivers/sim/virtual_clock.hpp"
#include "lpc1768/fio_line_port.hpp"

namespace lpc1768::test {
namespace {

using imufuse::drivers::BusStatus;
using imufuse::drivers::LineLevels;
using imufuse::drivers::Transfer;

struct FakeFio {
  // FIOPIN as the hardware has it: writes reach the unmasked latch bits,
  // reads give the unmasked pin levels (masked bits read 0).
  struct Pin {
    FakeFio* f;
    Pin& operator=(std::uint32_t v) {
      f->latch = (f->latch & f->FIOMASK) | (v & ~f->FIOMASK);
      ++f->writes;
      return *this;
    }
    operator std::uint32_t() const {
      ++f->reads;
      return f->level() & ~f->FIOMASK;
    }
  };
  std::uint32_t level() const {
    // Open drain with pull-ups on the bus pins: high unless driven or pulled low.
    return ~(~latch & FIODIR) & ~pulled_low;
  }

  std::uint32_t FIODIR = 0x80000000U;  // a pin that is someone else's output
  std::uint32_t FIOMASK = 0;
  Pin FIOPIN{this};
  std::uint32_t latch = 0x80000000U;
  std::uint32_t pulled_low = 0;  // what devices on the lines hold low
  mutable int reads = 0;
  int writes = 0;
};

using FakeClock = imufuse::drivers::sim::VirtualLineClock;

// The board's layout: SCL on P2.0, SDA of buses 0..3 on P2.1..P2.4.
FioPins board_pins() {
  FioPins p;
  p.buses = 4;
  p.shared_scl = true;
  p.scl[0] = 0;
  for (std::uint8_t b = 0; b < 4; ++b) p.sda[b] = static_cast<std::uint8_t>(b + 1);
  return p;
}

static_assert(imufuse::drivers::LinePort<FioLinePort<FakeFio, FakeClock>>);

TEST(FioLinePort, TakesOnlyItsPinsAndStartsWithEveryLineReleased) {
  FakeFio fio;
  FakeClock clock;
  FioLinePort port(fio, clock, board_pins());
  EXPECT_EQ(fio.FIOMASK, ~0x1FU) << "only P2.0..P2.4 writable";
  EXPECT_EQ(fio.FIODIR, 0x8000001FU) << "ours made outputs, the other pin's left";
  EXPECT_EQ(fio.latch & 0x1FU, 0x1FU) << "released";
  EXPECT_EQ(fio.latch & 0x80000000U, 0x80000000U) << "someone else's pin untouched";
  EXPECT_EQ(port.bus_count(), 4U);
  EXPECT_TRUE(port.shared_scl());
}

TEST(FioLinePort, OneWriteMovesEveryLineAndOneReadSamplesThemAll) {
  FakeFio fio;
  FakeClock clock;
  FioLinePort port(fio, clock, board_pins());
  const int writes = fio.writes;
  ASSERT_TRUE(port.set_sda(0b0101));  // buses 0 and 2 released, 1 and 3 driven low
  EXPECT_EQ(fio.writes, writes + 1);
  EXPECT_EQ(fio.latch & 0x1FU, 0b01011U) << "SCL (P2.0) kept high, SDA0 (P2.1) and SDA2 (P2.3) high";
  ASSERT_TRUE(port.set_scl(0));
  EXPECT_EQ(fio.writes, writes + 2);
  EXPECT_EQ(fio.latch & 0x1FU, 0b01010U) << "SCL low, the SDA levels kept";
  fio.pulled_low = 1U << 3;  // a device holds SDA2 low
  port.set_sda(0b1111);
  port.set_scl(1);
  LineLevels seen;
  const int reads = fio.reads;
  ASSERT_TRUE(port.sample(seen));
  EXPECT_EQ(fio.reads, reads + 1);
  EXPECT_EQ(seen.scl, 1U);
  EXPECT_EQ(seen.sda, 0b1011U);
  EXPECT_EQ(port.calls(), 5U) << "the two writes at the start aside: 4 writes, 1 read";
}

// Pins in any order, and an SCL per bus: the same mapping, line by line
// (the board's in-order wiring takes a shift instead).
TEST(FioLinePort, PinsInAnyOrderMapBusByBus) {
  FakeFio fio;
  FakeClock clock;
  FioPins p;
  p.buses = 3;
  p.shared_scl = false;
  p.scl = {9, 5, 7};
  p.sda = {6, 0, 12};
  FioLinePort port(fio, clock, p);
  EXPECT_EQ(fio.FIOMASK, ~((1U << 9) | (1U << 5) | (1U << 7) | (1U << 6) | 1U | (1U << 12)));
  ASSERT_TRUE(port.set_sda(0b100));  // bus 2 released, 0 and 1 low
  ASSERT_TRUE(port.set_scl(0b010));  // bus 1's SCL high
  EXPECT_EQ(fio.latch & 0x1FFFU, (1U << 12) | (1U << 5));
  fio.pulled_low = 1U << 12;  // a device holds bus 2's SDA low
  port.set_sda(0b111);
  port.set_scl(0b101);
  LineLevels seen;
  ASSERT_TRUE(port.sample(seen));
  EXPECT_EQ(seen.scl, 0b101U);
  EXPECT_EQ(seen.sda, 0b011U);
}

TEST(FioLinePort, RunsTheLockstepEngineWithOneCallALineOperation) {
  FakeFio fio;
  FakeClock clock;
  FioLinePort port(fio, clock, board_pins());
  imufuse::drivers::BitBangBus bus(port, imufuse::drivers::BitBangTiming::for_rate(400000));
  std::array<std::uint8_t, 4 * 14> out{};
  std::array<Transfer, 4> results{};
  const std::uint64_t calls = port.calls();
  // Nothing on the lines answers: every bus NACKs the address, together.
  bus.read_registers(0b1111, 0x68, 0x3B, 14, out, results);
  for (const Transfer& t : results) {
    EXPECT_EQ(t.status, BusStatus::nack);
    EXPECT_EQ(t.t_start_ns, results[0].t_start_ns);
  }
  // The same transaction on the wire-level simulator's port, whose calls the
  // engine tests hold to at most 4 a bit: the FIO port makes no call more.
  imufuse::drivers::sim::SimWireArray wire(std::span<const imufuse::drivers::sim::SimPart>{}, 4, true,
                                           imufuse::drivers::BitBangTiming::for_rate(400000));
  const std::uint64_t wire_calls = wire.port().calls();
  wire.bus().read_registers(0b1111, 0x68, 0x3B, 14, out, results);
  EXPECT_EQ(port.calls() - calls, wire.port().calls() - wire_calls);
  EXPECT_EQ(bus.stats().bits, wire.bus().stats().bits);
  EXPECT_EQ(fio.latch & 0x1FU, 0x1FU) << "every line released after the STOP";
  EXPECT_EQ(fio.latch & 0x80000000U, 0x80000000U);
}

}  // namespace
}  // namespace lpc1768::test
