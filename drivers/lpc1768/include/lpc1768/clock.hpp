// The CPU clock (PLL0 to 100 MHz from the 12 MHz crystal) and the clocks the
// firmware keeps time with: the DWT cycle counter, 10 ns a count, extended
// to 64 bits, for the bit-bang engine; TIMER0 in microseconds for the
// frames' timestamps and the sampling tick.
#pragma once

#include <cstdint>

namespace lpc1768 {

// UM10360 §4.5.13's sequence; flash timing first (5 CPU clocks an access).
void clock_init();

class CycleClock {
 public:
  CycleClock();  // starts the DWT cycle counter
  // The line port's clock...
  std::uint64_t now_ns();
  void wait_until_ns(std::uint64_t t);
  // ...and the same as the engine's (SensorArray::bring_up).
  std::uint64_t now() { return now_ns(); }
  void sleep_until(std::uint64_t t) { wait_until_ns(t); }

 private:
  std::uint32_t last_ = 0;
  std::uint64_t high_ = 0;  // the counts above 32 bits
};

// TIMER0 counting microseconds from 0, interrupting at `rate_hz`.
void tick_init(std::uint32_t rate_hz);
void tick_set_rate(std::uint32_t rate_hz);
std::uint32_t micros();
// True once per tick since the last call (set by the TIMER0 interrupt).
bool tick_due();

}  // namespace lpc1768
