// The DDS publisher's cost (issue 16), beside the daemon without it: at
// 1 kHz with one DDS subscriber (imufuse_cyclone_listener, on the loopback),
// the daemon's system calls per cycle with and without [dds] (strace -c -f,
// the figure the host's load does not move: at most 2 more), its CPU in
// alternating pairs, and the latency to the DDS subscriber beside a socket
// client's in the same run.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "options.hpp"

namespace imufuse::report {

struct DdsReport {
  double calls_per_cycle_without = 0, calls_per_cycle_with = 0;
  std::string top_without, top_with;  // the calls a second, largest first
  std::vector<double> cpu_without, cpu_with;  // % of one core, pair by pair
  struct Latency {
    double p50_us = 0, p99_us = 0, max_us = 0;
    std::size_t n = 0;
  };
  std::vector<Latency> dds, socket;  // run by run
};

// False in a build without the DDS publisher (dds_runs_absent.cpp).
bool dds_runs_available();

// Throws std::runtime_error when a run fails. `nap` sleeps (and throws on a
// signal); `scratch` is where the configs and the socket go.
DdsReport run_dds(const Options& o, const std::string& scratch, const std::function<void(double)>& nap);

// The rows of the results table and the notes.
bool print_dds(const DdsReport& r, const Options& o,
               const std::function<void(const std::string&, const std::string&, const std::string&,
                                        const std::string&)>& row);

}  // namespace imufuse::report
