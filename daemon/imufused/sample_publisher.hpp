// A publisher of the fused stream beside the socket: the DDS one for ROS 2
// (daemon/dds/) when the build has Cyclone DDS. Called on the I/O thread
// only, once per sample and once a second; never from the real-time cycle.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "acquisition_loop.hpp"
#include "acquisition_source.hpp"
#include "daemon_config.hpp"
#include "imufuse/fusion/pipeline.hpp"
#include "protocol_codec.hpp"

namespace imufuse::daemon {

class SamplePublisher {
 public:
  virtual ~SamplePublisher() = default;
  virtual void publish(const OutputSample& sample) = 0;
  // Once a second, with what STATUS would say.
  virtual void publish_status(const codec::StatusReport& report) = 0;
  // Named counters, for STATUS: samples written, write errors, ...
  virtual std::map<std::string, std::uint64_t> counters() const = 0;
  // One line for the start-up log: the domain and the topics.
  virtual std::string describe() const = 0;
};

// The [dds] publisher. Throws config::ConfigError when this build has no DDS,
// std::runtime_error when the middleware cannot start (no network in a
// sandbox, a bad CYCLONEDDS_URI).
std::unique_ptr<SamplePublisher> make_dds_publisher(const config::DdsConfig& config,
                                                    const std::vector<SensorInfo>& sensors,
                                                    const fusion::PipelineConfig& pipeline);

// Whether make_dds_publisher can make one (for --version and the tests).
bool dds_available();

}  // namespace imufuse::daemon
