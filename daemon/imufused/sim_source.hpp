// The simulated array as an acquisition source: the full daemon runs on it
// with no hardware (SPEC §4 `--simulate`).
#pragma once

#include <atomic>

#include "acquisition_source.hpp"
#include "imufuse/fusion/array_simulator.hpp"

namespace imufuse::daemon {

class SimSource final : public AcquisitionSource {
 public:
  explicit SimSource(const config::DaemonConfig& config);
  void start() override;
  bool read(fusion::ArraySample& out, std::int64_t& start_ns, std::int64_t& end_ns) override;
  const std::vector<SensorInfo>& sensors() const override { return info_; }
  drivers::MpuCounters counters(int) const override { return {}; }
  const char* name() const override { return "sim"; }
  void interrupt() override { interrupted_.store(true); }

 private:
  fusion::SimulatorConfig sim_config_;
  std::unique_ptr<fusion::ArraySimulator> sim_;
  std::vector<SensorInfo> info_;
  double stall_after_s_ = 0;
  std::int64_t start_ns_ = 0;
  std::atomic<bool> interrupted_{false};
};

}  // namespace imufuse::daemon
