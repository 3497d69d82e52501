// UART0 (P0.2 TXD0, P0.3 RXD0), 8N1, as the firmware's ByteLink: the
// registers for UartLink, which moves the bytes by interrupt.
#pragma once

#include <cstdint>

#include "lpc1768/uart_link.hpp"

namespace lpc1768 {

class Uart0Registers {
 public:
  // Pins, baud rate and FIFOs; the receive and THRE interrupts enabled in
  // the UART, but not yet in the NVIC (uart0_attach does that).
  explicit Uart0Registers(std::uint32_t baud);
  bool tx_empty() const;
  void put(std::uint8_t b);
  bool rx_ready() const;
  std::uint8_t get();
  void acknowledge();
  void mask(bool off);
};

using Uart0 = UartLink<Uart0Registers>;

// Routes UART0's interrupt to `link` and enables it in the NVIC.
void uart0_attach(Uart0& link);

}  // namespace lpc1768
