// The factory of a build without Cyclone DDS (IMUFUSE_DDS=OFF, or the library
// not found): [dds] enabled is a configuration this daemon cannot run.
#include "daemon_config.hpp"
#include "sample_publisher.hpp"

namespace imufuse::daemon {

std::unique_ptr<SamplePublisher> make_dds_publisher(const config::DdsConfig&, const std::vector<SensorInfo>&,
                                                    const fusion::PipelineConfig&) {
  throw config::ConfigError(
      "dds.enabled = true, but this imufused was built without Cyclone DDS (install cyclonedds-dev and "
      "cyclonedds-tools and build again, or set dds.enabled = false)");
}

bool dds_available() { return false; }

}  // namespace imufuse::daemon
