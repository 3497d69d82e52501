// Faults the simulated parts take on at set times (imufused.conf's
// acquisition.sim.faults on sim-wire): a part that stops answering, or one
// whose data registers freeze. Applied by whoever runs the cycle, with the
// cycle's clock.
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

#include "imufuse/drivers/sim/sim_mpu.hpp"

namespace imufuse::drivers::sim {

struct ScheduledFault {
  enum class Kind : std::uint8_t { nack, stuck_data };
  std::size_t part = 0;
  std::uint64_t at_ns = 0;  // since the schedule's start
  Kind kind = Kind::nack;
};

class FaultSchedule {
 public:
  FaultSchedule() = default;
  explicit FaultSchedule(std::vector<ScheduledFault> faults) : faults_(std::move(faults)), done_(faults_.size()) {}

  bool empty() const { return faults_.empty(); }
  void start(std::uint64_t t0_ns) { t0_ns_ = t0_ns; }

  // Sets each fault due by `now_ns` on part_at(f.part), a SimMpu&, once.
  template <class PartAt>
  void apply(std::uint64_t now_ns, PartAt&& part_at) {
    for (std::size_t k = 0; k < faults_.size(); ++k) {
      if (done_[k] || now_ns < t0_ns_ || now_ns - t0_ns_ < faults_[k].at_ns) continue;
      SimFaults& f = part_at(faults_[k].part).faults();
      if (faults_[k].kind == ScheduledFault::Kind::nack) f.nack = true;
      else f.stuck_data = true;
      done_[k] = true;
    }
  }

 private:
  std::vector<ScheduledFault> faults_;
  std::vector<bool> done_;
  std::uint64_t t0_ns_ = 0;
};

}  // namespace imufuse::drivers::sim
