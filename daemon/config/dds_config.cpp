// The [dds] section's own rules (its keys are read with the others in
// daemon_config.cpp).
#include <algorithm>
#include <cctype>

#include "daemon_config.hpp"

namespace imufuse::config {

// ROS 2's rule for a topic name's tokens, so that `ros2 topic` can name
// what the daemon publishes: tokens of [A-Za-z0-9_], not starting with a
// digit, joined by single slashes.
const char* ros_name_error(const std::string& name) {
  if (name.empty()) return "must name at least one token (such as \"imufuse\")";
  // rmw's names end at 255 characters, "rt/" and "/sensor7/imu" included.
  if (name.size() > 200) return "longer than 200 characters";
  std::size_t start = 0;
  while (start <= name.size()) {
    const std::size_t end = std::min(name.find('/', start), name.size());
    if (end == start) return "must not start or end with '/' or hold '//'";
    if (std::isdigit(static_cast<unsigned char>(name[start]))) return "a token must not start with a digit";
    for (std::size_t i = start; i < end; ++i)
      if (!std::isalnum(static_cast<unsigned char>(name[i])) && name[i] != '_')
        return "may hold only letters, digits, '_' and '/' (a ROS 2 topic name)";
    start = end + 1;
  }
  return nullptr;
}

std::optional<unsigned> dds_stream_bit(const std::string& name) {
  static const std::pair<const char*, DdsStream> kStreams[] = {
      {"imu", DdsStream::Imu}, {"sensors", DdsStream::Sensors}, {"mag", DdsStream::Mag},
      {"temperature", DdsStream::Temperature}, {"diagnostics", DdsStream::Diagnostics}};
  for (const auto& [n, bit] : kStreams)
    if (name == n) return static_cast<unsigned>(bit);
  return std::nullopt;
}

}  // namespace imufuse::config
