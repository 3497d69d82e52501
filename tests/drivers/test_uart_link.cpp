// The firmware's interrupt-driven UART (drivers/lpc1768/include/lpc1768/
// uart_link.hpp) against a model of the LPC1768's UART: a 16-byte transmit
// FIFO that sends a byte per step and raises THRE when it runs empty, a
// 16-byte receive FIFO, and an NVIC line that the link masks.
#include "lpc1768/uart_link.hpp"

#include <gtest/gtest.h>

#include <deque>
#include <numeric>
#include <vector>

namespace {

struct FakeUart {
  std::deque<std::uint8_t> tx_fifo, rx_fifo;
  std::vector<std::uint8_t> wire;  // what went out, in order
  bool thre_pending = false;
  bool masked = false;
  bool in_interrupt = false;
  int puts_outside = 0;    // THR writes neither from the interrupt nor masked
  int puts_into_full = 0;  // THR writes to a full FIFO (the byte would be lost)
  int rx_lost = 0;         // bytes the receive FIFO had no room for

  bool tx_empty() const { return tx_fifo.empty(); }
  void put(std::uint8_t b) {
    if (!in_interrupt && !masked) ++puts_outside;
    if (tx_fifo.size() >= 16) {
      ++puts_into_full;
      return;
    }
    tx_fifo.push_back(b);
    thre_pending = false;  // a THR write clears THRE (UM10360 14.4.5)
  }
  bool rx_ready() const { return !rx_fifo.empty(); }
  std::uint8_t get() {
    const std::uint8_t b = rx_fifo.front();
    rx_fifo.pop_front();
    return b;
  }
  void acknowledge() { thre_pending = false; }  // reading IIR clears THRE
  void mask(bool off) { masked = off; }

  // One byte time on the wire: a byte leaves the transmit FIFO, one may
  // arrive.
  void step_wire() {
    if (!tx_fifo.empty()) {
      wire.push_back(tx_fifo.front());
      tx_fifo.pop_front();
      if (tx_fifo.empty()) thre_pending = true;
    }
  }
  void receive(std::uint8_t b) {
    if (rx_fifo.size() >= 16) ++rx_lost;
    else rx_fifo.push_back(b);
  }
  bool interrupt_pending() const { return thre_pending || !rx_fifo.empty(); }
};

struct Rig {
  FakeUart uart;
  lpc1768::UartLink<FakeUart> link{uart};

  // The NVIC: the handler runs whenever the line is pending and unmasked.
  void service() {
    if (uart.masked || !uart.interrupt_pending()) return;
    uart.in_interrupt = true;
    link.on_interrupt();
    uart.in_interrupt = false;
  }
  // n bytes 0, 1, ... arrive while the loop reads none of them.
  void receive(int n) {
    for (int k = 0; k < n; ++k) {
      uart.receive(static_cast<std::uint8_t>(k));
      service();
    }
  }
  // Everything written went out as `want`, each FIFO fill from the
  // interrupt or with it masked, and none into a full FIFO.
  void expect_sent(const std::vector<std::uint8_t>& want) const {
    EXPECT_EQ(uart.wire, want);
    EXPECT_EQ(uart.puts_outside, 0);
    EXPECT_EQ(uart.puts_into_full, 0);
  }
  void run(int byte_times) {
    for (int k = 0; k < byte_times; ++k) {
      uart.step_wire();
      service();
    }
  }
};

std::vector<std::uint8_t> bytes(std::size_t n, std::uint8_t first) {
  std::vector<std::uint8_t> v(n);
  std::iota(v.begin(), v.end(), first);
  return v;
}

}  // namespace

TEST(UartLink, AFrameToAnIdleLinkGoesOutWholeAndInOrderWithoutTheLoopPumping) {
  Rig r;
  const auto frame = bytes(127, 1);  // the longest sample frame
  ASSERT_TRUE(r.link.write(frame));
  // The first FIFO's worth went in at once, with the interrupt masked.
  EXPECT_EQ(r.uart.tx_fifo.size(), 16U);
  EXPECT_FALSE(r.uart.masked) << "the interrupt is unmasked again";
  r.run(200);
  r.expect_sent(frame);
}

TEST(UartLink, AFrameThatDoesNotFitIsRefusedWholeAndFitsOnceTheRingHasDrained) {
  Rig r;
  const auto a = bytes(220, 0), b = bytes(60, 100);
  ASSERT_TRUE(r.link.write(a));
  // 16 of them in the FIFO, 204 in the 256-byte ring: 52 free.
  EXPECT_FALSE(r.link.write(b));
  r.run(15);
  EXPECT_FALSE(r.link.write(b)) << "the ring frees 16 at a time, when the FIFO runs empty";
  r.run(1);
  ASSERT_TRUE(r.link.write(b));
  r.run(400);
  std::vector<std::uint8_t> want = a;
  want.insert(want.end(), b.begin(), b.end());
  r.expect_sent(want);  // the refused frame left nothing behind
}

TEST(UartLink, TheRingTakesExactlyItsSizeAtOnce) {
  Rig r;
  r.uart.masked = false;
  // Hold the transmitter busy so that nothing leaves the ring meanwhile.
  r.uart.tx_fifo.assign(16, 0xEE);
  ASSERT_TRUE(r.link.write(bytes(256, 0)));
  EXPECT_FALSE(r.link.write(bytes(1, 0)));
  r.uart.tx_fifo.clear();
  r.uart.thre_pending = true;
  r.run(300);
  r.expect_sent(bytes(256, 0));
}

TEST(UartLink, ManyFramesAcrossTheRingsWrapKeepEveryByteInOrder) {
  Rig r;
  std::vector<std::uint8_t> want;
  std::uint8_t next = 0;
  for (int frame = 0; frame < 400; ++frame) {
    const auto f = bytes(static_cast<std::size_t>(10 + frame % 117), next);
    next = static_cast<std::uint8_t>(next + f.size());
    while (!r.link.write(f)) r.run(1);  // a loop that waits for room
    want.insert(want.end(), f.begin(), f.end());
    r.run(frame % 7 * 9);
  }
  r.run(600);
  r.expect_sent(want);
}

TEST(UartLink, BytesThatArriveWhileTheLoopIsBusyWaitInTheRing) {
  Rig r;
  // 30 bytes arrive during a tick in which the loop reads nothing: more
  // than the 16-byte FIFO would have kept.
  r.receive(30);
  EXPECT_EQ(r.uart.rx_lost, 0);
  for (int k = 0; k < 30; ++k) EXPECT_EQ(r.link.read(), k);
  EXPECT_EQ(r.link.read(), -1);
  EXPECT_EQ(r.link.rx_overruns(), 0U);
}

TEST(UartLink, BeyondTheReceiveRingBytesAreCountedAsLostAndTheRestKept) {
  Rig r;
  r.receive(40);
  EXPECT_EQ(r.link.rx_overruns(), 8U);
  for (int k = 0; k < 32; ++k) EXPECT_EQ(r.link.read(), k);
  EXPECT_EQ(r.link.read(), -1);
  // Room again: the next bytes are kept.
  r.uart.receive(0x5A);
  r.service();
  EXPECT_EQ(r.link.read(), 0x5A);
}

TEST(UartLink, AnEmptyFifoInterruptWithNothingToSendIsAcknowledged) {
  Rig r;
  ASSERT_TRUE(r.link.write(bytes(3, 7)));
  r.run(3);
  EXPECT_FALSE(r.uart.thre_pending) << "acknowledged, or it would fire for ever";
  r.expect_sent(bytes(3, 7));
}
