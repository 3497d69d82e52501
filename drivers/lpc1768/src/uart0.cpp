#include "lpc1768/uart0.hpp"

#include "lpc1768/board.hpp"
#include "lpc1768/registers.hpp"

namespace lpc1768 {

Uart0::Uart0(std::uint32_t baud) {
  mmio(sc::kPconp) = mmio(sc::kPconp) | sc::kPconpUart0;
  // P0.2 and P0.3 to function 01 (TXD0, RXD0).
  mmio(pin::kPinsel0) = (mmio(pin::kPinsel0) & ~(0xFU << 4)) | (0x5U << 4);
  // baud = PCLK / (16 x DL x (1 + DivAdd / Mul)); PCLK = CCLK = 100 MHz.
  // DL 6 with 1 + 1/8 gives 925 926 baud for 921 600 (+0.5 %); DL 12, 462 963.
  const std::uint32_t dl = (board::kCpuHz / 16U) * 8U / 9U / baud;
  mmio(uart0::kLcr) = uart0::kLcr8N1 | uart0::kLcrDlab;
  mmio(uart0::kRbrThrDll) = dl & 0xFFU;
  mmio(uart0::kDlmIer) = dl >> 8;
  mmio(uart0::kFdr) = (8U << 4) | 1U;  // MulVal 8, DivAddVal 1
  mmio(uart0::kLcr) = uart0::kLcr8N1;
  mmio(uart0::kIirFcr) = uart0::kFcrEnableAndReset;
}

bool Uart0::write(std::span<const std::uint8_t> bytes) {
  const std::size_t used = (tail_ + ring_.size() - head_) % ring_.size();
  if (bytes.size() > ring_.size() - 1 - used) return false;
  for (std::uint8_t b : bytes) {
    ring_[tail_] = b;
    tail_ = (tail_ + 1) % ring_.size();
  }
  pump();
  return true;
}

void Uart0::pump() {
  // THRE: the FIFO is empty, so 16 bytes fit.
  if (!(mmio(uart0::kLsr) & uart0::kLsrThre)) return;
  for (int k = 0; k < 16 && head_ != tail_; ++k) {
    mmio(uart0::kRbrThrDll) = ring_[head_];
    head_ = (head_ + 1) % ring_.size();
  }
}

int Uart0::read() {
  if (!(mmio(uart0::kLsr) & uart0::kLsrRdr)) return -1;
  return static_cast<int>(mmio(uart0::kRbrThrDll) & 0xFFU);
}

}  // namespace lpc1768
