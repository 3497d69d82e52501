// A UART as the firmware's ByteLink, driven by its interrupt: a transmit
// ring that the THRE interrupt empties into the 16-byte FIFO, and a receive
// ring that the receive interrupts fill. The loop only queues and takes
// bytes, so the link keeps moving while a tick bit-bangs the buses or fuses
// (about 1.5 ms at 200 Hz), and a command that arrives meanwhile is not
// lost to the 16-byte receive FIFO.
//
// Hw is the UART's registers (Uart0Registers on the board, a model of the
// FIFOs in tests/drivers):
//   bool tx_empty()        LSR.THRE: the transmit FIFO is empty
//   void put(uint8_t)      THR
//   bool rx_ready()        LSR.RDR
//   uint8_t get()          RBR
//   void acknowledge()     read IIR, which clears a THRE interrupt
//   void mask(bool)        this UART's interrupt off / on in the NVIC
// Portable: no heap, no exceptions; one writer per index (the loop owns
// tx tail and rx head, the interrupt tx head and rx tail).
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <span>

#include "lpc1768/byte_link.hpp"

namespace lpc1768 {

template <class Hw>
class UartLink final : public ByteLink {
 public:
  static constexpr std::size_t kTxBytes = 256;  // a sample frame, a counters frame and an ack (226 bytes at most)
  static constexpr std::size_t kRxBytes = 32;   // a command is 15 bytes on the wire
  static constexpr std::size_t kFifoBytes = 16;

  explicit UartLink(Hw& hw) : hw_(hw) {}

  // The loop's side.
  bool write(std::span<const std::uint8_t> bytes) override {
    const std::uint32_t tail = tx_tail_.load(std::memory_order_relaxed);
    const std::uint32_t used = tail - tx_head_.load(std::memory_order_acquire);
    if (bytes.size() > kTxBytes - used) return false;
    std::uint32_t t = tail;
    for (std::uint8_t b : bytes) tx_[t++ % kTxBytes] = b;
    tx_tail_.store(t, std::memory_order_release);
    // THRE interrupts come when the FIFO runs empty; an idle transmitter
    // has none pending, so the first bytes go in from here, with the
    // interrupt held off so that the two never fill the FIFO at once.
    hw_.mask(true);
    if (hw_.tx_empty()) fill();
    hw_.mask(false);
    return true;
  }

  int read() override {
    const std::uint32_t head = rx_head_.load(std::memory_order_relaxed);
    if (head == rx_tail_.load(std::memory_order_acquire)) return -1;
    const std::uint8_t b = rx_[head % kRxBytes];
    rx_head_.store(head + 1, std::memory_order_release);
    return b;
  }

  // Bytes that arrived to a full receive ring, lost (the loop fell behind).
  std::uint32_t rx_overruns() const { return rx_overruns_.load(std::memory_order_relaxed); }

  // The interrupt's side: everything waiting in the receive FIFO into the
  // ring, then the transmit FIFO refilled if it ran empty.
  void on_interrupt() {
    hw_.acknowledge();
    std::uint32_t tail = rx_tail_.load(std::memory_order_relaxed);
    while (hw_.rx_ready()) {
      const std::uint8_t b = hw_.get();
      if (tail - rx_head_.load(std::memory_order_acquire) < kRxBytes) {
        rx_[tail++ % kRxBytes] = b;
      } else {
        rx_overruns_.store(rx_overruns_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
      }
    }
    rx_tail_.store(tail, std::memory_order_release);
    if (hw_.tx_empty()) fill();
  }

 private:
  // Up to a FIFO's worth; only with the transmit FIFO empty.
  void fill() {
    std::uint32_t head = tx_head_.load(std::memory_order_relaxed);
    const std::uint32_t tail = tx_tail_.load(std::memory_order_acquire);
    for (std::size_t k = 0; k < kFifoBytes && head != tail; ++k) hw_.put(tx_[head++ % kTxBytes]);
    tx_head_.store(head, std::memory_order_release);
  }

  static_assert((kTxBytes & (kTxBytes - 1)) == 0 && (kRxBytes & (kRxBytes - 1)) == 0,
                "free-running indices need power-of-two rings");
  Hw& hw_;
  std::array<std::uint8_t, kTxBytes> tx_{};
  std::array<std::uint8_t, kRxBytes> rx_{};
  // Free-running counts (they wrap at 2^32, which the powers of two allow).
  std::atomic<std::uint32_t> tx_head_{0}, tx_tail_{0}, rx_head_{0}, rx_tail_{0};
  std::atomic<std::uint32_t> rx_overruns_{0};
};

}  // namespace lpc1768
