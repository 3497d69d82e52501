#include "imufuse/drivers/sim/sim_wire_clock.hpp"

#include "imufuse/drivers/monotonic_clock.hpp"

namespace imufuse::drivers::sim {

SimWireClock::SimWireClock(SimWirePort& port, bool paced) : port_(port), paced_(paced) {
  if (paced_) port_.wait_until_ns(monotonic_ns());  // virtual time starts at CLOCK_MONOTONIC now
}

void SimWireClock::settle() {
  if (paced_ && port_.now_ns() > monotonic_ns()) sleep_until_monotonic(port_.now_ns());
}

std::uint64_t SimWireClock::now() {
  if (paced_) {
    settle();
    const std::uint64_t real = monotonic_ns();
    if (port_.now_ns() < real) port_.wait_until_ns(real);
  }
  return port_.now_ns();
}

void SimWireClock::sleep_until(std::uint64_t t) {
  if (paced_) {
    sleep_until_monotonic(t);
    now();
  } else if (port_.now_ns() < t) {
    port_.wait_until_ns(t);
  }
}

}  // namespace imufuse::drivers::sim
