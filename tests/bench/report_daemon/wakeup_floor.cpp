#include "wakeup_floor.hpp"

#include <cstdio>
#include <fstream>
#include <sstream>

#include "child_process.hpp"
#include "report_util.hpp"

namespace imufuse::report {

FloorRun run_wakeup_floor(const std::string& binary, double rate_hz, int clients, double seconds,
                          const std::function<void(double)>& nap, const std::string& scratch_dir) {
  FloorRun r;
  const std::string out = scratch_dir + "/wakeup-floor.txt";
  int status = -1;
  {
    ChildProcess child({binary, "--rate", fmt("%g", rate_hz), "--clients", std::to_string(clients), "--seconds",
                        fmt("%g", seconds)},
                       out);
    status = child.wait(nap);
  }
  std::ifstream in(out);
  std::string text;
  // Its two figure lines:
  //   CPU      acquisition 0.80 % + I/O 1.10 % = 1.90 % of one core
  //   latency  p50 61 us, p99 229 us, max 410 us over 63990 client samples
  for (std::string line; std::getline(in, line);) {
    text += line + "\n";
    double a = 0, b = 0, c = 0;
    if (std::sscanf(line.c_str(), " CPU acquisition %lf %% + I/O %lf %% = %lf", &a, &b, &c) == 3) r.cpu_pct = c;
    if (std::sscanf(line.c_str(), " latency p50 %lf us, p99 %lf us, max %lf", &a, &b, &c) == 3) {
      r.p50_us = a;
      r.p99_us = b;
      r.max_us = c;
    }
  }
  if (status != 0 || std::isnan(r.cpu_pct) || std::isnan(r.p99_us))
    r.error = fmt("%s exited %d: %s", binary.c_str(), status, text.substr(0, 300).c_str());
  return r;
}

}  // namespace imufuse::report
