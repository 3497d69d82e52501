// A byte pipe to the host, as the firmware's loop sees it: UART0 on the
// board, a pty in the host build. Non-blocking both ways.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

namespace lpc1768 {

class ByteLink {
 public:
  virtual ~ByteLink() = default;
  // Queues all of `bytes` or, when they do not fit, none: half a frame on
  // the wire would cost the host the next frame too.
  virtual bool write(std::span<const std::uint8_t> bytes) = 0;
  // The next received byte, or -1 when none is waiting.
  virtual int read() = 0;
};

}  // namespace lpc1768
