#include "ros_messages.hpp"

#include <cmath>
#include <cstdio>

namespace imufuse::daemon::dds {

namespace {

void set_header(std_msgs_msg_dds__Header_& h, std::int64_t stamp_ns, const char* frame_id) {
  h.stamp = ros_time(stamp_ns);
  h.frame_id = const_cast<char*>(frame_id);  // the writer only reads it
}

// A 3x3 row-major covariance with `diag` on its diagonal.
void set_diagonal(double (&cov)[9], double x, double y, double z) {
  for (double& c : cov) c = 0;
  cov[0] = x;
  cov[4] = y;
  cov[8] = z;
}

double or_nan(bool valid, double v) { return valid ? v : fusion::kNaN; }

void no_orientation(ImuMsg& m) {
  m.orientation = {0, 0, 0, 1};
  set_diagonal(m.orientation_covariance, 0, 0, 0);
  m.orientation_covariance[0] = -1;  // REP 145 / Imu.msg: no orientation estimate
}

std::string number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

}  // namespace

builtin_interfaces_msg_dds__Time_ ros_time(std::int64_t ns) {
  std::int64_t sec = ns / 1'000'000'000, rem = ns % 1'000'000'000;
  if (rem < 0) {
    rem += 1'000'000'000;
    --sec;
  }
  return {static_cast<std::int32_t>(sec), static_cast<std::uint32_t>(rem)};
}

void fill_imu(ImuMsg& m, const fusion::FusedSample& s, std::int64_t stamp_ns, const char* frame_id) {
  set_header(m.header, stamp_ns, frame_id);
  no_orientation(m);
  const auto v = [&](int c) { return or_nan((s.valid >> c) & 1u, s.channel(c)); };
  // A value without a variance (the firmware fused it, fusion = "firmware")
  // gets 0, which sensor_msgs defines as "covariance unknown".
  const auto var = [&](int c) {
    if (!((s.valid >> c) & 1u)) return fusion::kNaN;
    return std::isfinite(s.variance[c]) ? s.variance[c] : 0.0;
  };
  m.angular_velocity = {v(0), v(1), v(2)};
  m.linear_acceleration = {v(3), v(4), v(5)};
  set_diagonal(m.angular_velocity_covariance, var(0), var(1), var(2));
  set_diagonal(m.linear_acceleration_covariance, var(3), var(4), var(5));
}

void fill_sensor_imu(ImuMsg& m, const fusion::SensorSample& s, const std::array<double, fusion::kChannels>& variance,
                     std::int64_t stamp_ns, const char* frame_id) {
  set_header(m.header, stamp_ns, frame_id);
  no_orientation(m);
  const auto v = [&](int c) { return or_nan(s.has(c), s.channel(c)); };
  const auto var = [&](int c) { return or_nan(s.has(c), variance[c]); };
  m.angular_velocity = {v(0), v(1), v(2)};
  m.linear_acceleration = {v(3), v(4), v(5)};
  set_diagonal(m.angular_velocity_covariance, var(0), var(1), var(2));
  set_diagonal(m.linear_acceleration_covariance, var(3), var(4), var(5));
}

void fill_magnetic_field(MagneticFieldMsg& m, const fusion::Vec3& tesla, std::int64_t stamp_ns,
                         const char* frame_id) {
  set_header(m.header, stamp_ns, frame_id);
  m.magnetic_field = {tesla[0], tesla[1], tesla[2]};
  set_diagonal(m.magnetic_field_covariance, 0, 0, 0);
}

void fill_temperature(TemperatureMsg& m, double degc, std::int64_t stamp_ns, const char* frame_id) {
  set_header(m.header, stamp_ns, frame_id);
  m.temperature = degc;
  m.variance = 0;
}

std::uint8_t diagnostic_level(const std::string& state) {
  if (state == "ok") return kDiagOk;
  if (state == "suspect" || state == "recovering") return kDiagWarn;
  if (state == "excluded") return kDiagError;
  return kDiagStale;
}

char* DiagnosticsMessage::keep(std::string s) {
  strings_.push_back(std::move(s));
  return strings_.back().data();
}

const DiagnosticArrayMsg& DiagnosticsMessage::build(const codec::StatusReport& r, const std::vector<SensorInfo>& sensors,
                                                    const std::map<std::string, std::uint64_t>& publisher,
                                                    const std::string& name, std::int64_t stamp_ns,
                                                    const char* frame_id) {
  strings_.clear();
  values_.assign(1 + r.sensors.size(), {});
  statuses_.assign(1 + r.sensors.size(), {});
  const auto add = [&](std::size_t k, std::string key, std::string value) {
    values_[k].push_back({keep(std::move(key)), keep(std::move(value))});
  };

  // The virtual IMU as a whole.
  int in_use = 0;
  for (const auto& s : r.sensors) in_use += s.in_use;
  add(0, "backend", r.backend);
  add(0, "rate_hz", number(r.rate_hz));
  add(0, "samples", std::to_string(r.samples));
  add(0, "sensors_in_use", std::to_string(in_use) + "/" + std::to_string(r.sensors.size()));
  add(0, "overruns", std::to_string(r.overruns));
  add(0, "dropped", std::to_string(r.dropped));
  add(0, "socket_clients", std::to_string(r.clients));
  add(0, "jitter_p99_ns", std::to_string(r.recent_jitter.p99_ns));
  add(0, "latency_p99_ns", std::to_string(r.recent_latency.p99_ns));
  add(0, "gyro_bandwidth_hz", number(r.settings.gyro_bandwidth_hz));
  add(0, "accel_bandwidth_hz", number(r.settings.accel_bandwidth_hz));
  for (const auto& [key, value] : r.link) add(0, "link_" + key, std::to_string(value));
  for (const auto& [key, value] : publisher) add(0, "dds_" + key, std::to_string(value));
  auto& fused = statuses_[0];
  if (r.samples == 0) {
    fused.level = kDiagStale;
    fused.message = keep("no sample yet");
  } else if (in_use == 0) {
    fused.level = kDiagError;
    fused.message = keep("no sensor in use");
  } else if (in_use < static_cast<int>(r.sensors.size())) {
    fused.level = kDiagWarn;
    fused.message = keep(std::to_string(in_use) + " of " + std::to_string(r.sensors.size()) + " sensors in use");
  } else {
    fused.level = kDiagOk;
    fused.message = keep("all " + std::to_string(in_use) + " sensors in use");
  }
  fused.name = keep(name + ": fused IMU");
  fused.hardware_id = keep(name);

  for (std::size_t i = 0; i < r.sensors.size(); ++i) {
    const codec::SensorStatus& s = r.sensors[i];
    const std::size_t k = i + 1;
    add(k, "health", s.health);
    add(k, "in_use", s.in_use ? "true" : "false");
    for (const auto& [key, value] : s.counters) add(k, key, std::to_string(value));
    for (const auto& [key, value] : s.health_counters) add(k, "health_" + key, std::to_string(value));
    auto& st = statuses_[k];
    st.level = diagnostic_level(s.health);
    st.message = keep(s.reason.empty() || s.reason == "none" ? s.health : s.health + ": " + s.reason);
    st.name = keep(name + ": sensor " + std::to_string(s.index));
    std::string hw = s.model;
    if (i < sensors.size()) {
      char addr[8];
      std::snprintf(addr, sizeof addr, "0x%02x", sensors[i].address);
      hw += " at " + std::string(addr) + " on " + sensors[i].bus;
    }
    st.hardware_id = keep(std::move(hw));
  }
  for (std::size_t k = 0; k < statuses_.size(); ++k) {
    statuses_[k].values._buffer = values_[k].data();
    statuses_[k].values._length = statuses_[k].values._maximum = static_cast<std::uint32_t>(values_[k].size());
    statuses_[k].values._release = false;
  }
  set_header(msg_.header, stamp_ns, frame_id);
  msg_.status._buffer = statuses_.data();
  msg_.status._length = msg_.status._maximum = static_cast<std::uint32_t>(statuses_.size());
  msg_.status._release = false;
  return msg_;
}

}  // namespace imufuse::daemon::dds
