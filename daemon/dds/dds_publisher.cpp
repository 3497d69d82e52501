#include "dds_publisher.hpp"

#include <cmath>
#include <stdexcept>

namespace imufuse::daemon {

namespace dds {

namespace {

// rmw's own topic prefix: ROS 2 shows "rt/a/b" as /a/b.
std::string ros_topic(const std::string& name) { return "rt/" + name; }

struct Qos {
  dds_qos_t* q = dds_create_qos();
  ~Qos() { dds_delete_qos(q); }
};

}  // namespace

DdsPublisher::DdsPublisher(const config::DdsConfig& config, const std::vector<SensorInfo>& sensors,
                           const fusion::PipelineConfig& pipeline)
    : config_(config), sensors_(sensors), frame_id_(config.frame_id) {
  const dds_entity_t participant = dds_create_participant(static_cast<dds_domainid_t>(config_.domain_id), nullptr, nullptr);
  if (participant < 0)
    throw std::runtime_error("dds: cannot join DDS domain " + std::to_string(config_.domain_id) + ": " +
                             dds_strretcode(participant) +
                             " (Cyclone DDS needs an IP network; under systemd, see README \"ROS 2\" for the "
                             "drop-in that opens imufused.service's sandbox to it; CYCLONEDDS_URI, if set, must "
                             "name a valid configuration)");
  participant_.reset(participant);
  // ROS 2's sensor-data profile: best effort, volatile, keep last 5. A
  // reliable writer never waits for a reader (max_blocking_time 0): a late
  // subscriber loses samples, the daemon is never held.
  Qos sensor;
  dds_qset_reliability(sensor.q, config_.reliable ? DDS_RELIABILITY_RELIABLE : DDS_RELIABILITY_BEST_EFFORT, 0);
  dds_qset_durability(sensor.q, DDS_DURABILITY_VOLATILE);
  dds_qset_history(sensor.q, DDS_HISTORY_KEEP_LAST, config_.depth);
  // Diagnostics as ROS 2's default profile (reliable, keep last 10), which
  // is what diagnostic_aggregator and `ros2 topic echo` ask for.
  Qos status;
  dds_qset_reliability(status.q, DDS_RELIABILITY_RELIABLE, 0);
  dds_qset_durability(status.q, DDS_DURABILITY_VOLATILE);
  dds_qset_history(status.q, DDS_HISTORY_KEEP_LAST, 10);

  const std::string& prefix = config_.topic_prefix;
  if (config_.has(config::DdsStream::Imu))
    imu_ = writer("imu", &sensor_msgs_msg_dds__Imu__desc, prefix + "/imu", sensor.q);
  const std::size_t n = sensors_.size();
  sensor_imu_.assign(n, 0);
  sensor_mag_.assign(n, 0);
  sensor_variance_.assign(n, {});
  for (std::size_t i = 0; i < n; ++i) {
    const std::string base = prefix + "/sensor" + std::to_string(i);
    if (config_.has(config::DdsStream::Sensors)) {
      sensor_imu_[i] = writer("sensors", &sensor_msgs_msg_dds__Imu__desc, base + "/imu", sensor.q);
      for (int c = 0; c < fusion::kChannels; ++c)
        sensor_variance_[i][c] = fusion::per_sample_variance(pipeline, static_cast<int>(i), c);
    }
    if (config_.has(config::DdsStream::Mag) && sensors_[i].magn_scale)
      sensor_mag_[i] = writer("mag", &sensor_msgs_msg_dds__MagneticField__desc, base + "/mag", sensor.q);
  }
  if (config_.has(config::DdsStream::Temperature))
    temperature_ = writer("temperature", &sensor_msgs_msg_dds__Temperature__desc, prefix + "/temperature", sensor.q);
  if (config_.has(config::DdsStream::Diagnostics))
    diagnostics_ = writer("diagnostics", &diagnostic_msgs_msg_dds__DiagnosticArray__desc, "diagnostics", status.q);
}

DdsPublisher::~DdsPublisher() = default;

void DdsPublisher::Participant::reset(dds_entity_t e) {
  if (id > 0) dds_delete(id);  // and every topic and writer in it
  id = e;
}

dds_entity_t DdsPublisher::writer(const char* what, const dds_topic_descriptor_t* type, const std::string& topic,
                                  const dds_qos_t* qos) {
  const std::string name = ros_topic(topic);
  const dds_entity_t t = dds_create_topic(participant_.id, type, name.c_str(), nullptr, nullptr);
  if (t < 0)
    throw std::runtime_error(std::string("dds: stream ") + what + ": cannot create topic " + name + ": " +
                             dds_strretcode(t));
  const dds_entity_t w = dds_create_writer(participant_.id, t, qos, nullptr);
  if (w < 0)
    throw std::runtime_error(std::string("dds: stream ") + what + ": cannot create a writer on " + name + ": " +
                             dds_strretcode(w));
  // Registered once, the topic's one (keyless) instance stays in Cyclone's
  // instance map. Unregistered, each write would create it and drop it
  // again, and its deferred free wakes Cyclone's gc thread: measured, four
  // futex calls a sample on top of the one sendmsg.
  // The sample only names the instance, and these topics have no key; a
  // zeroed buffer with an empty frame_id is a valid empty message of every
  // type here, as each starts with a Header.
  union Blank {
    ImuMsg imu;
    MagneticFieldMsg mag;
    TemperatureMsg temperature;
    DiagnosticArrayMsg diagnostics;
  } blank{};
  blank.imu.header.frame_id = const_cast<char*>("");
  dds_instance_handle_t handle = 0;
  if (dds_register_instance(w, &handle, &blank) < 0) ++unregistered_;
  topics_.push_back(name);
  return w;
}

void DdsPublisher::write(dds_entity_t w, const void* msg) {
  if (dds_write(w, msg) < 0)
    ++write_errors_;
  else
    ++written_;
}

void DdsPublisher::publish(const OutputSample& o) {
  const std::int64_t stamp = stamp_.to_realtime(o.fused.t_ns);
  const char* frame = frame_id_.c_str();
  if (imu_) {
    fill_imu(imu_msg_, o.fused, stamp, frame);
    write(imu_, &imu_msg_);
  }
  const std::size_t n = std::min<std::size_t>(sensors_.size(), static_cast<std::size_t>(o.calibrated.n_sensors));
  for (std::size_t i = 0; i < n; ++i) {
    const fusion::SensorSample& s = o.calibrated.sensor[i];
    if (sensor_imu_[i] && s.valid) {
      fill_sensor_imu(imu_msg_, s, sensor_variance_[i], stamp, frame);
      write(sensor_imu_[i], &imu_msg_);
    }
    if (sensor_mag_[i] && s.mag_valid) {
      fill_magnetic_field(mag_msg_, s.mag, stamp, frame);
      write(sensor_mag_[i], &mag_msg_);
    }
  }
  if (temperature_ && std::isfinite(o.fused.temp)) {
    fill_temperature(temperature_msg_, o.fused.temp, stamp, frame);
    write(temperature_, &temperature_msg_);
  }
}

void DdsPublisher::publish_status(const codec::StatusReport& report) {
  stamp_.recheck();  // a step of the system clock shows as counters()["clock_steps"]
  if (!diagnostics_) return;
  timespec now{};
  clock_gettime(CLOCK_REALTIME, &now);
  const std::int64_t stamp = static_cast<std::int64_t>(now.tv_sec) * 1'000'000'000 + now.tv_nsec;
  ++diagnostics_sent_;
  write(diagnostics_, &diagnostics_msg_.build(report, sensors_, counters(), config_.topic_prefix, stamp,
                                              frame_id_.c_str()));
}

std::map<std::string, std::uint64_t> DdsPublisher::counters() const {
  std::map<std::string, std::uint64_t> c{{"written", written_},
                                         {"write_errors", write_errors_},
                                         {"diagnostics", diagnostics_sent_},
                                         {"clock_steps", stamp_.steps()}};
  if (unregistered_) c["unregistered_instances"] = unregistered_;
  if (imu_) {
    dds_publication_matched_status_t m{};
    if (dds_get_publication_matched_status(imu_, &m) == DDS_RETCODE_OK) c["imu_subscribers"] = m.current_count;
  }
  return c;
}

std::string DdsPublisher::describe() const {
  std::string s = "DDS domain " + std::to_string(config_.domain_id) + ", " +
                  (config_.reliable ? "reliable" : "best effort") + ", keep last " + std::to_string(config_.depth) +
                  ":";
  for (const std::string& t : topics_) s += " " + t;
  return s;
}

}  // namespace dds

std::unique_ptr<SamplePublisher> make_dds_publisher(const config::DdsConfig& config,
                                                    const std::vector<SensorInfo>& sensors,
                                                    const fusion::PipelineConfig& pipeline) {
  return std::make_unique<dds::DdsPublisher>(config, sensors, pipeline);
}

bool dds_available() { return true; }

}  // namespace imufuse::daemon
