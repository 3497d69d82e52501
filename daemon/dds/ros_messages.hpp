// The daemon's data as ROS 2 messages (REP 103 units: rad/s, m/s^2, tesla,
// degC; REP 145's conventions for an IMU without orientation), filled into
// the C structs idlc makes from daemon/dds/idl. Pure: no DDS calls, so the
// tests check every field without a network.
#pragma once

#include <cstdint>
#include <deque>
#include <map>
#include <string>
#include <vector>

#include "acquisition_source.hpp"
#include "diagnostic_msgs/msg/DiagnosticArray.h"
#include "imufuse/fusion/types.hpp"
#include "protocol_codec.hpp"
#include "sensor_msgs/msg/Imu.h"
#include "sensor_msgs/msg/MagneticField.h"
#include "sensor_msgs/msg/Temperature.h"

namespace imufuse::daemon::dds {

using ImuMsg = sensor_msgs_msg_dds__Imu_;
using MagneticFieldMsg = sensor_msgs_msg_dds__MagneticField_;
using TemperatureMsg = sensor_msgs_msg_dds__Temperature_;
using DiagnosticArrayMsg = diagnostic_msgs_msg_dds__DiagnosticArray_;

// builtin_interfaces/Time from ns since the epoch (negative times floor).
builtin_interfaces_msg_dds__Time_ ros_time(std::int64_t realtime_ns);

// The fused IMU: values, and on the covariances' diagonals the filter's
// posterior variance per axis; a channel without an output is NaN in both.
// `frame_id` must outlive the message.
void fill_imu(ImuMsg& m, const fusion::FusedSample& s, std::int64_t stamp_ns, const char* frame_id);

// One physical sensor, calibrated into the array frame, with its per-sample
// noise variance (the configured noise density squared times the rate).
void fill_sensor_imu(ImuMsg& m, const fusion::SensorSample& s, const std::array<double, fusion::kChannels>& variance,
                     std::int64_t stamp_ns, const char* frame_id);

// The field in tesla; the covariance all zeros, which the message defines as
// "unknown".
void fill_magnetic_field(MagneticFieldMsg& m, const fusion::Vec3& tesla, std::int64_t stamp_ns, const char* frame_id);

// Temperature in degC, NaN when no sensor read one; variance 0 = unknown.
void fill_temperature(TemperatureMsg& m, double degc, std::int64_t stamp_ns, const char* frame_id);

// diagnostic_msgs/DiagnosticArray from a STATUS report: one status for the
// fused IMU (rates, drops, latency, the publisher's counters) and one a
// sensor (health, reason, its counters). Owns every string and sequence the
// message points to, until the next build().
class DiagnosticsMessage {
 public:
  const DiagnosticArrayMsg& build(const codec::StatusReport& r, const std::vector<SensorInfo>& sensors,
                                  const std::map<std::string, std::uint64_t>& publisher, const std::string& name,
                                  std::int64_t stamp_ns, const char* frame_id);

 private:
  char* keep(std::string s);

  std::deque<std::string> strings_;  // a deque: pointers into it stay valid as it grows
  std::vector<std::vector<diagnostic_msgs_msg_dds__KeyValue_>> values_;
  std::vector<diagnostic_msgs_msg_dds__DiagnosticStatus_> statuses_;
  DiagnosticArrayMsg msg_{};
};

// diagnostic_msgs/DiagnosticStatus levels.
inline constexpr std::uint8_t kDiagOk = 0, kDiagWarn = 1, kDiagError = 2, kDiagStale = 3;

// A sensor's health state as a diagnostics level: ok -> OK, suspect and
// recovering -> WARN, excluded -> ERROR, no sample yet -> STALE.
std::uint8_t diagnostic_level(const std::string& health_state);

}  // namespace imufuse::daemon::dds
