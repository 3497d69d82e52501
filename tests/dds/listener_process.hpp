// A DDS listener program (imufuse_cyclone_listener, imufuse_fastdds_listener)
// run as a child process, its stdout read line by line with a timeout.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <optional>
#include <string>
#include <vector>

namespace imufuse::test {

// One `imu ...` line of a listener.
struct ListenedImu {
  std::int64_t stamp_ns = 0;
  std::string frame_id;
  double gyro[3]{}, accel[3]{}, gyro_var[3]{}, accel_var[3]{};
  double orientation_cov0 = 0;
};
std::optional<ListenedImu> parse_listened(const std::string& line);

class ListenerProcess {
 public:
  // Runs `binary args...` with CYCLONEDDS_URI set to the loopback config.
  ListenerProcess(const std::string& binary, const std::vector<std::string>& args);
  ~ListenerProcess();
  std::optional<std::string> line(std::chrono::milliseconds timeout);
  void signal(int sig) const;
  pid_t pid() const { return pid_; }
  // Its exit status once it ends (or is killed after `timeout`).
  int wait(std::chrono::milliseconds timeout);

 private:
  pid_t pid_ = -1;
  int fd_ = -1;
  std::string buf_;
  bool exited_ = false;
  int status_ = -1;
};

}  // namespace imufuse::test
