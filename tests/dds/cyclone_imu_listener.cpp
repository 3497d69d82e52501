// A plain Cyclone DDS subscriber to an IMU topic, as a ROS 2 node on
// rmw_cyclonedds would make one: the test suite's view of what the daemon
// publishes. It prints what it receives in the same line format as
// imufuse_fastdds_listener, so the tests read both alike.
#include <dds/dds.h>

#include <time.h>

#include <algorithm>
#include <boost/program_options.hpp>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include "sensor_msgs/msg/Imu.h"

namespace po = boost::program_options;

namespace {

void print(const sensor_msgs_msg_dds__Imu_& m) {
  std::printf("imu %d %u %s %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g\n",
              m.header.stamp.sec, m.header.stamp.nanosec, m.header.frame_id, m.angular_velocity.x,
              m.angular_velocity.y, m.angular_velocity.z, m.linear_acceleration.x, m.linear_acceleration.y,
              m.linear_acceleration.z, m.angular_velocity_covariance[0], m.angular_velocity_covariance[4],
              m.angular_velocity_covariance[8], m.linear_acceleration_covariance[0],
              m.linear_acceleration_covariance[4], m.linear_acceleration_covariance[8], m.orientation_covariance[0]);
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  int domain = 0;
  std::string topic;
  long count = 0;
  double timeout = 20;
  po::options_description opts("imufuse_cyclone_listener: print the sensor_msgs/Imu samples of a DDS topic");
  opts.add_options()("help", "this text")("domain", po::value(&domain)->required(), "DDS domain id")(
      "topic", po::value(&topic)->default_value("rt/imufuse/imu"), "DDS topic name")(
      "count", po::value(&count)->default_value(0), "exit 0 after this many samples (0: run until the timeout)")(
      "timeout", po::value(&timeout)->default_value(20), "give up after this many seconds (exit 1)")(
      "reliable", "a reliable reader (default: best effort, ROS 2's sensor-data QoS)")(
      "quiet", "no line a sample")(
      "latency", "at the end, print `latency N P50 P99 MAX` (us): CLOCK_REALTIME at the take minus header.stamp");
  po::variables_map vm;
  try {
    po::store(po::parse_command_line(argc, argv, opts), vm);
    if (vm.count("help")) {
      std::cout << opts << "\nPrints `matched` once a writer is matched, then one line a sample:\n"
                           "imu SEC NANOSEC FRAME GX GY GZ AX AY AZ GVX GVY GVZ AVX AVY AVZ ORIENTATION_COV0\n";
      return 0;
    }
    po::notify(vm);
  } catch (const std::exception& e) {
    std::cerr << "imufuse_cyclone_listener: " << e.what() << "\n";
    return 2;
  }
  const dds_entity_t participant = dds_create_participant(static_cast<dds_domainid_t>(domain), nullptr, nullptr);
  if (participant < 0) {
    std::cerr << "imufuse_cyclone_listener: domain " << domain << ": " << dds_strretcode(participant) << "\n";
    return 1;
  }
  const dds_entity_t t = dds_create_topic(participant, &sensor_msgs_msg_dds__Imu__desc, topic.c_str(), nullptr, nullptr);
  dds_qos_t* q = dds_create_qos();
  dds_qset_reliability(q, vm.count("reliable") ? DDS_RELIABILITY_RELIABLE : DDS_RELIABILITY_BEST_EFFORT, DDS_SECS(1));
  dds_qset_history(q, DDS_HISTORY_KEEP_LAST, vm.count("reliable") ? 1000 : 5);
  const dds_entity_t reader = dds_create_reader(participant, t, q, nullptr);
  dds_delete_qos(q);
  if (t < 0 || reader < 0) {
    std::cerr << "imufuse_cyclone_listener: cannot read " << topic << "\n";
    dds_delete(participant);
    return 1;
  }
  dds_set_status_mask(reader, DDS_DATA_AVAILABLE_STATUS | DDS_SUBSCRIPTION_MATCHED_STATUS);
  const dds_entity_t ws = dds_create_waitset(participant);
  dds_waitset_attach(ws, reader, reader);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout);
  bool matched = false;
  long got = 0;
  const bool quiet = vm.count("quiet") > 0, latency = vm.count("latency") > 0;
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
      for (int i = 0; i < n; ++i)
        if (infos[i].valid_data) {
          const auto& m = *static_cast<sensor_msgs_msg_dds__Imu_*>(samples[i]);
          if (latency) {
            timespec now{};
            clock_gettime(CLOCK_REALTIME, &now);
            lat.push_back((now.tv_sec - m.header.stamp.sec) * 1'000'000'000LL + (now.tv_nsec - m.header.stamp.nanosec));
          }
          if (!quiet) print(m);
          ++got;
        }
      dds_return_loan(reader, samples, n);
      if (count > 0 && got >= count) break;
    }
    if (count > 0 && got >= count) {
      rc = 0;
      break;
    }
  }
  if (latency && !lat.empty()) {
    std::sort(lat.begin(), lat.end());
    const auto at = [&](double p) { return 1e-3 * static_cast<double>(lat[static_cast<std::size_t>(p * static_cast<double>(lat.size() - 1))]); };
    std::printf("latency %zu %.1f %.1f %.1f\n", lat.size(), at(0.5), at(0.99), at(1.0));
    std::fflush(stdout);
  }
  if (rc != 0) std::cerr << "imufuse_cyclone_listener: " << got << " of " << count << " samples in " << timeout << " s\n";
  dds_delete(participant);
  return rc;
}
