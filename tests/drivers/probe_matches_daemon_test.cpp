// `imufuse probe --config` and the daemon's DriverSource on one imufused.conf,
// with the same simulated fault: the same bring-up result in the same words,
// and the same counters (issue 14: one engine, one backend opener).
#include <gtest/gtest.h>

#include <cinttypes>
#include <cstdio>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "daemon_config.hpp"
#include "driver_source.hpp"
#include "imufuse/drivers/mpu_driver.hpp"
#include "imufuse/drivers/sim/sim_mpu.hpp"
#include "probe_run.hpp"

namespace {

using namespace imufuse;
using imufuse::test::lines;
using imufuse::test::probe;
using imufuse::test::run;

// Two parts share bus 1 (0x68 and 0x69), as on a board with AD0 tied high on one.
constexpr const char* kConf =
    "[acquisition]\nbackend = \"sim-wire\"\n"
    "[[sensor]]\nbus = 0\n[[sensor]]\nbus = 1\n[[sensor]]\nbus = 1\naddress = 0x69\n[[sensor]]\nbus = 2\n";

struct Case {
  int sensor;
  const char* kind;  // as probe's --sim-fault names it
};

void inject(drivers::sim::SimMpu& mpu, const std::string& kind) {
  if (kind == "nack") mpu.faults().nack = true;
  else if (kind == "whoami") mpu.faults().who_am_i = 0x12;
  else if (kind == "busy") mpu.faults().bus_busy = true;
  else throw std::invalid_argument(kind);
}

// probe's counters line for sensor i, from the daemon's driver.
std::string counters_line(int i, const drivers::MpuCounters& c) {
  std::string s = "  sensor " + std::to_string(i) + ":";
  for (const auto& f : drivers::kMpuCounterFields) s += std::string(" ") + f.name + " " + std::to_string(c.*f.member);
  return s;
}

class ProbeMatchesDaemon : public ::testing::TestWithParam<Case> {};

TEST_P(ProbeMatchesDaemon, OnTheSameConfigAndFault) {
  const Case c = GetParam();
  test::ScratchFile conf("probe_matches_daemon", ".conf");
  std::ofstream(conf.path()) << kConf;

  // The daemon's side: the source the daemon runs, the fault set on the part
  // before bring-up, as probe sets it.
  const config::DaemonConfig cfg = config::load_config_file(conf.path());
  daemon::SimWireOptions opt;
  opt.before_bring_up = [&](drivers::sim::SimMpu& mpu, int sensor) {
    if (sensor == c.sensor) inject(mpu, c.kind);
  };
  daemon::DriverSource src(cfg, opt);
  std::string daemon_error;
  try {
    src.start();
  } catch (const std::runtime_error& e) {
    daemon_error = e.what();
  }
  ASSERT_FALSE(daemon_error.empty()) << "sensor " << c.sensor << " came up despite " << c.kind;

  const test::Ran r =
      run(probe("--config " + conf.path() + " --samples 0 --sim-fault " + std::to_string(c.sensor) + ":" + c.kind));
  EXPECT_EQ(r.status, 66) << r.err;
  const auto err = lines(r.err);
  ASSERT_EQ(err.size(), 2U) << r.err;
  EXPECT_EQ(err[0], "imufuse probe: " + daemon_error) << "one sensor failed: the daemon's line is probe's";
  EXPECT_EQ(err[1], "imufuse probe: 1 of 4 sensors did not come up");

  // Every sensor's counters after bring-up, the failed one's and the others'.
  const auto out = lines(r.out);
  std::vector<std::string> probe_counters;
  for (std::size_t k = 0; k < out.size(); ++k)
    if (out[k] == "counters:") probe_counters.assign(out.begin() + static_cast<long>(k) + 1, out.end());
  ASSERT_EQ(probe_counters.size(), 4U) << r.out;
  for (int i = 0; i < 4; ++i)
    EXPECT_EQ(probe_counters[static_cast<std::size_t>(i)], counters_line(i, src.driver(i)->counters()));
  // And the sensors that came up are named as the daemon names them.
  EXPECT_NE(r.out.find("sensor[2] (bus 1 = sim-wire1, address 0x69): MPU-6050"), std::string::npos) << r.out;
}

INSTANTIATE_TEST_SUITE_P(Faults, ProbeMatchesDaemon,
                         ::testing::Values(Case{3, "nack"}, Case{1, "whoami"}, Case{3, "busy"}),
                         [](const ::testing::TestParamInfo<Case>& i) {
                           return std::string(i.param.kind) + "_on_sensor" + std::to_string(i.param.sensor);
                         });

}  // namespace
