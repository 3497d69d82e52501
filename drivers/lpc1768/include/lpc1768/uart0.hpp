// UART0 (P0.2 TXD0, P0.3 RXD0), 8N1, as the firmware's ByteLink: a transmit
// ring drained into the 16-byte FIFO from the main loop, so a frame never
// waits on the wire inside a cycle.
#pragma once

#include <array>
#include <cstdint>

#include "lpc1768/byte_link.hpp"

namespace lpc1768 {

class Uart0 final : public ByteLink {
 public:
  explicit Uart0(std::uint32_t baud);
  bool write(std::span<const std::uint8_t> bytes) override;
  int read() override;
  // Moves what the FIFO takes from the ring; call often.
  void pump();

 private:
  std::array<std::uint8_t, 512> ring_{};
  std::size_t head_ = 0, tail_ = 0;  // head: next to send; tail: next free
};

}  // namespace lpc1768
