// The [dds] publisher on Eclipse Cyclone DDS, with ROS 2's conventions on the
// wire (README, "ROS 2"): topics rt/<prefix>/..., the rmw type names, the
// sensor-data QoS. Only this file and its .cpp call the DDS API.
#pragma once

#include <dds/dds.h>

#include <string>
#include <vector>

#include "realtime_stamp.hpp"
#include "ros_messages.hpp"
#include "sample_publisher.hpp"

namespace imufuse::daemon::dds {

class DdsPublisher final : public SamplePublisher {
 public:
  // Throws std::runtime_error naming what failed (the participant: most
  // often no network, as in imufused.service's default sandbox).
  DdsPublisher(const config::DdsConfig& config, const std::vector<SensorInfo>& sensors,
               const fusion::PipelineConfig& pipeline);
  ~DdsPublisher() override;
  DdsPublisher(const DdsPublisher&) = delete;
  DdsPublisher& operator=(const DdsPublisher&) = delete;

  void publish(const OutputSample& sample) override;
  void publish_status(const codec::StatusReport& report) override;
  std::map<std::string, std::uint64_t> counters() const override;
  std::string describe() const override;

 private:
  dds_entity_t writer(const char* what, const dds_topic_descriptor_t* type, const std::string& topic,
                      const dds_qos_t* qos);
  void write(dds_entity_t w, const void* msg);

  config::DdsConfig config_;
  std::vector<SensorInfo> sensors_;
  std::string frame_id_;
  // Deleting it deletes every topic and writer in it.
  struct Participant {
    dds_entity_t id = 0;
    ~Participant() { reset(0); }
    void reset(dds_entity_t e);
  };
  Participant participant_;
  dds_entity_t imu_ = 0, temperature_ = 0, diagnostics_ = 0;
  std::vector<dds_entity_t> sensor_imu_, sensor_mag_;  // 0: not published
  std::vector<std::array<double, fusion::kChannels>> sensor_variance_;
  std::vector<std::string> topics_;
  RealtimeStamp stamp_;
  ImuMsg imu_msg_{};
  MagneticFieldMsg mag_msg_{};
  TemperatureMsg temperature_msg_{};
  DiagnosticsMessage diagnostics_msg_;
  // written_, write_errors_: every topic's writes; diagnostics_sent_: the
  // DiagnosticArrays among them.
  std::uint64_t written_ = 0, write_errors_ = 0, diagnostics_sent_ = 0, unregistered_ = 0;
};

}  // namespace imufuse::daemon::dds
