// report_daemon in a build without the DDS publisher: no DDS runs.
#include "dds_runs.hpp"

namespace imufuse::report {

bool dds_runs_available() { return false; }

DdsReport run_dds(const Options&, const std::string&, const std::function<void(double)>&) { return {}; }

bool print_dds(const DdsReport&, const Options&,
               const std::function<void(const std::string&, const std::string&, const std::string&,
                                        const std::string&)>&) {
  return true;
}

}  // namespace imufuse::report
