#include "raw_layout.hpp"

#include <charconv>
#include <cmath>
#include <string_view>

#include "quote.hpp"

namespace imufuse::tools {

using fusion::kAxes;
using fusion::kChannels;
using fusion::kMaxSensors;

namespace {

constexpr const char* kAxisNames = "xyz";

// Splits "gyro12_x" into type "gyro", index 12, axis 'x'.
bool split_sensor_column(std::string_view name, std::string_view& type, int& index, char& axis) {
  for (std::string_view t : {"gyro", "accel"}) {
    if (name.substr(0, t.size()) != t) continue;
    std::string_view rest = name.substr(t.size());
    auto [p, ec] = std::from_chars(rest.data(), rest.data() + rest.size(), index);
    if (ec != std::errc() || p == rest.data()) return false;
    std::string_view tail(p, static_cast<std::size_t>(rest.data() + rest.size() - p));
    if (tail.size() != 2 || tail[0] != '_' || (tail[1] < 'x' || tail[1] > 'z')) return false;
    type = t;
    axis = tail[1];
    return true;
  }
  return false;
}

}  // namespace

std::string channel_name(int c) {
  return std::string(c < kAxes ? "gyro_" : "accel_") + kAxisNames[c % kAxes];
}

std::string sensor_channel_name(int sensor, int c) {
  return std::string(c < kAxes ? "gyro" : "accel") + std::to_string(sensor) + "_" + kAxisNames[c % kAxes];
}

bool RawLayout::from_header(const std::vector<std::string>& header, RawLayout& out, std::string* err) {
  RawLayout l;
  for (auto& row : l.col) row.fill(-1);
  l.temp_col.fill(-1);
  l.truth_col.fill(-1);
  for (std::size_t k = 0; k < header.size(); ++k) {
    const std::string& name = header[k];
    const int col = static_cast<int>(k);
    if (name == "t") {
      l.t_col = col;
      continue;
    }
    for (int c = 0; c < kChannels; ++c)
      if (name == "true_" + channel_name(c)) l.truth_col[c] = col;
    std::string_view type;
    int index = -1;
    char axis = 0;
    if (split_sensor_column(name, type, index, axis)) {
      if (index < 0 || index >= kMaxSensors) {
        *err = "column " + codec::quote(name) + ": sensor index must be 0.." + std::to_string(kMaxSensors - 1);
        return false;
      }
      const int c = (type == "gyro" ? 0 : kAxes) + (axis - 'x');
      l.col[index][c] = col;
      l.channels |= static_cast<std::uint8_t>(1u << c);
      l.n_sensors = std::max(l.n_sensors, index + 1);
    } else if (name.size() > 4 && name.compare(0, 4, "temp") == 0) {
      int index2 = -1;
      auto [p, ec] = std::from_chars(name.data() + 4, name.data() + name.size(), index2);
      if (ec == std::errc() && p == name.data() + name.size() && index2 >= 0 && index2 < kMaxSensors)
        l.temp_col[index2] = col;
    }
  }
  if (l.n_sensors == 0) {
    *err = "no sensor columns (expected gyro0_x, accel0_z, ... as in a raw recording)";
    return false;
  }
  out = l;
  return true;
}

void RawLayout::to_sample(const std::vector<double>& row, std::int64_t t_ns, fusion::ArraySample& s) const {
  s.t_ns = t_ns;
  s.n_sensors = n_sensors;
  for (int i = 0; i < n_sensors; ++i) {
    fusion::SensorSample& ss = s.sensor[i];
    ss.valid = 0;
    for (int c = 0; c < kChannels; ++c) {
      const int k = col[i][c];
      const double v = k >= 0 ? row[static_cast<std::size_t>(k)] : fusion::kNaN;
      ss.channel(c) = v;
      if (!std::isnan(v)) ss.valid |= static_cast<std::uint8_t>(1u << c);
    }
    const int tk = temp_col[i];
    ss.temp = tk >= 0 ? row[static_cast<std::size_t>(tk)] : fusion::kNaN;
    ss.temp_valid = !std::isnan(ss.temp);
  }
}

}  // namespace imufuse::tools
