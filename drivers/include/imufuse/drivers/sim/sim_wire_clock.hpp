// The wire-level simulator's clock, for SensorArray::bring_up and the read
// cycle. Unpaced it is the simulator's virtual time alone: bring-up takes no
// real time (probe, tests). Paced, the daemon's way, virtual time is kept
// level with CLOCK_MONOTONIC: brought up to real time before bus work, and
// real time let catch up with the bus time a transaction took. A simulated
// read then takes as long as the same read on real lines (about 0.4 ms for a
// 4-bus burst at 400 kHz), and its timestamps are CLOCK_MONOTONIC values,
// comparable with everything else in the daemon and never in the future.
#pragma once

#include <cstdint>

#include "imufuse/drivers/sim/sim_wire_port.hpp"

namespace imufuse::drivers::sim {

class SimWireClock {
 public:
  SimWireClock(SimWirePort& port, bool paced);

  // Paced: settles both ways first.
  std::uint64_t now();
  void sleep_until(std::uint64_t t);
  // Paced: sleeps until real time has caught up with virtual time.
  void settle();

 private:
  SimWirePort& port_;
  bool paced_;
};

}  // namespace imufuse::drivers::sim
