#include "acquisition_source.hpp"
#include "sim_source.hpp"
#include "driver_source.hpp"
#include "serial_source.hpp"

namespace imufuse::daemon {

std::unique_ptr<AcquisitionSource> make_source(const config::DaemonConfig& config) {
  if (config.backend == config::Backend::Sim) return std::make_unique<SimSource>(config);
  if (config.backend == config::Backend::Serial) return std::make_unique<SerialSource>(config);
  return make_driver_source(config);
}

}  // namespace imufuse::daemon
