// A plain Cyclone DDS subscriber, as a ROS 2 node on rmw_cyclonedds would
// make one: the test suite's view of what the daemon publishes. IMU samples
// print in the same line format as imufuse_fastdds_listener, so the tests
// read both alike; magnetic fields and diagnostics have lines of their own.
#include <dds/dds.h>
#include <time.h>

#include <algorithm>
#include <boost/program_options.hpp>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include "diagnostic_msgs/msg/DiagnosticArray.h"
#include "sensor_msgs/msg/Imu.h"
#include "sensor_msgs/msg/MagneticField.h"

namespace po = boost::program_options;

namespace {

using Imu = sensor_msgs_msg_dds__Imu_;
using Mag = sensor_msgs_msg_dds__MagneticField_;
using Diagnostics = diagnostic_msgs_msg_dds__DiagnosticArray_;

void print_imu(const Imu& m) {
  std::printf("imu %d %u %s %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g\n",
              m.header.stamp.sec, m.header.stamp.nanosec, m.header.frame_id, m.angular_velocity.x,
              m.angular_velocity.y, m.angular_velocity.z, m.linear_acceleration.x, m.linear_acceleration.y,
              m.linear_acceleration.z, m.angular_velocity_covariance[0], m.angular_velocity_covariance[4],
              m.angular_velocity_covariance[8], m.linear_acceleration_covariance[0],
              m.linear_acceleration_covariance[4], m.linear_acceleration_covariance[8], m.orientation_covariance[0]);
}

void print_mag(const Mag& m) {
  std::printf("mag %d %u %s %.17g %.17g %.17g %.17g\n", m.header.stamp.sec, m.header.stamp.nanosec,
              m.header.frame_id, m.magnetic_field.x, m.magnetic_field.y, m.magnetic_field.z,
              m.magnetic_field_covariance[0]);
}

// One line a status, tab-separated: level, name, message, hardware_id, then
// key=value pairs.
void print_diagnostics(const Diagnostics& d) {
  for (std::uint32_t i = 0; i < d.status._length; ++i) {
    const auto& s = d.status._buffer[i];
    std::printf("diag\t%u\t%s\t%s\t%s", s.level, s.name, s.message, s.hardware_id);
    for (std::uint32_t k = 0; k < s.values._length; ++k)
      std::printf("\t%s=%s", s.values._buffer[k].key, s.values._buffer[k].value);
    std::printf("\n");
  }
  std::printf("diag-end %d %u\n", d.header.stamp.sec, d.header.stamp.nanosec);
}

std::int64_t stamp_ns(const void* msg) {  // every type here starts with a Header
  const auto& h = *static_cast<const std_msgs_msg_dds__Header_*>(msg);
  return static_cast<std::int64_t>(h.stamp.sec) * 1'000'000'000 + h.stamp.nanosec;
}

}  // namespace

int main(int argc, char** argv) {
  int domain = 0;
  std::string topic, type;
  long count = 0;
  double timeout = 20;
  po::options_description opts("imufuse_cyclone_listener: print the samples of a DDS topic of the daemon's");
  opts.add_options()("help", "this text")("domain", po::value(&domain)->required(), "DDS domain id")(
      "topic", po::value(&topic)->default_value("rt/imufuse/imu"), "DDS topic name")(
      "type", po::value(&type)->default_value("imu"),
      "imu (sensor_msgs/Imu), mag (sensor_msgs/MagneticField) or diagnostics (diagnostic_msgs/DiagnosticArray)")(
      "count", po::value(&count)->default_value(0), "exit 0 after this many samples (0: run until the timeout)")(
      "timeout", po::value(&timeout)->default_value(20), "give up after this many seconds (exit 1)")(
      "reliable", "a reliable reader (default: best effort, ROS 2's sensor-data QoS)")(
      "quiet", "no line a sample")(
      "progress", "every 0.2 s, a line `got N`: the samples taken so far")(
      "latency", "at the end, print `latency N P50 P99 MAX` (us): CLOCK_REALTIME at the take minus header.stamp");
  po::variables_map vm;
  try {
    po::store(po::parse_command_line(argc, argv, opts), vm);
    if (vm.count("help")) {
      std::cout << opts << "\nPrints `matched` once a writer is matched, then a line a sample:\n"
                           "imu SEC NANOSEC FRAME GX GY GZ AX AY AZ GVX GVY GVZ AVX AVY AVZ ORIENTATION_COV0\n"
                           "mag SEC NANOSEC FRAME X Y Z COV0\n"
                           "diag<TAB>LEVEL<TAB>NAME<TAB>MESSAGE<TAB>HARDWARE_ID[<TAB>KEY=VALUE...], a line a "
                           "status, then diag-end SEC NANOSEC\n";
      return 0;
    }
    po::notify(vm);
    if (type != "imu" && type != "mag" && type != "diagnostics")
      throw po::error("--type must be imu, mag or diagnostics, not '" + type + "'");
  } catch (const std::exception& e) {
    std::cerr << "imufuse_cyclone_listener: " << e.what() << "\n";
    return 2;
  }
  const dds_topic_descriptor_t* desc = type == "imu"   ? &sensor_msgs_msg_dds__Imu__desc
                                       : type == "mag" ? &sensor_msgs_msg_dds__MagneticField__desc
                                                       : &diagnostic_msgs_msg_dds__DiagnosticArray__desc;
  const dds_entity_t participant = dds_create_participant(static_cast<dds_domainid_t>(domain), nullptr, nullptr);
  if (participant < 0) {
    std::cerr << "imufuse_cyclone_listener: domain " << domain << ": " << dds_strretcode(participant) << "\n";
    return 1;
  }
  const dds_entity_t t = dds_create_topic(participant, desc, topic.c_str(), nullptr, nullptr);
  dds_qos_t* q = dds_create_qos();
  dds_qset_reliability(q, vm.count("reliable") ? DDS_RELIABILITY_RELIABLE : DDS_RELIABILITY_BEST_EFFORT, DDS_SECS(1));
  dds_qset_history(q, DDS_HISTORY_KEEP_LAST, vm.count("reliable") ? 1000 : 5);
  const dds_entity_t reader = t < 0 ? t : dds_create_reader(participant, t, q, nullptr);
  dds_delete_qos(q);
  if (reader < 0) {
    std::cerr << "imufuse_cyclone_listener: cannot read " << topic << ": " << dds_strretcode(reader) << "\n";
    dds_delete(participant);
    return 1;
  }
  dds_set_status_mask(reader, DDS_DATA_AVAILABLE_STATUS | DDS_SUBSCRIPTION_MATCHED_STATUS);
  const dds_entity_t ws = dds_create_waitset(participant);
  dds_waitset_attach(ws, reader, reader);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout);
  bool matched = false;
  long got = 0;
  const bool quiet = vm.count("quiet") > 0, latency = vm.count("latency") > 0, progress = vm.count("progress") > 0;
  auto next_progress = std::chrono::steady_clock::now();
  std::vector<std::int64_t> lat;
  int rc = 1;
  while (std::chrono::steady_clock::now() < deadline) {
    dds_waitset_wait(ws, nullptr, 0, DDS_MSECS(100));
    if (!matched) {
      dds_subscription_matched_status_t m{};
      if (dds_get_subscription_matched_status(reader, &m) == DDS_RETCODE_OK && m.current_count > 0) {
        matched = true;
        std::printf("matched\n");
        std::fflush(stdout);
      }
    }
    void* samples[16] = {};
    dds_sample_info_t infos[16];
    int n;
    while ((n = dds_take(reader, samples, infos, 16, 16)) > 0) {
      for (int i = 0; i < n; ++i) {
        if (!infos[i].valid_data) continue;
        if (latency) {
          timespec now{};
          clock_gettime(CLOCK_REALTIME, &now);
          lat.push_back(static_cast<std::int64_t>(now.tv_sec) * 1'000'000'000 + now.tv_nsec - stamp_ns(samples[i]));
        }
        if (!quiet) {
          if (type == "imu") print_imu(*static_cast<const Imu*>(samples[i]));
          else if (type == "mag") print_mag(*static_cast<const Mag*>(samples[i]));
          else print_diagnostics(*static_cast<const Diagnostics*>(samples[i]));
          std::fflush(stdout);
        }
        ++got;
      }
      dds_return_loan(reader, samples, n);
      if (count > 0 && got >= count) break;
    }
    if (progress && std::chrono::steady_clock::now() >= next_progress) {
      std::printf("got %ld\n", got);
      std::fflush(stdout);
      next_progress += std::chrono::milliseconds(200);
    }
    if (count > 0 && got >= count) {
      rc = 0;
      break;
    }
  }
  if (latency && !lat.empty()) {
    std::sort(lat.begin(), lat.end());
    const auto at = [&](double p) {
      return 1e-3 * static_cast<double>(lat[static_cast<std::size_t>(p * static_cast<double>(lat.size() - 1))]);
    };
    std::printf("latency %zu %.1f %.1f %.1f\n", lat.size(), at(0.5), at(0.99), at(1.0));
    std::fflush(stdout);
  }
  if (rc != 0) std::cerr << "imufuse_cyclone_listener: " << got << " of " << count << " samples in " << timeout << " s\n";
  dds_delete(participant);
  return rc;
}
