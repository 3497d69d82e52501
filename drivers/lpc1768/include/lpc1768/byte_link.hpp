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
  // Queues what fits; returns how much did (the rest of a frame is dropped
  // by the caller, which counts it: the host sees a CRC error and resyncs).
  virtual std::size_t write(std::span<const std::uint8_t> bytes) = 0;
  // The next received byte, or -1 when none is waiting.
  virtual int read() = 0;
};

}  // namespace lpc1768
