#include "stream_output.hpp"

#include <unistd.h>

#include <cerrno>

#include "csv.hpp"
#include "raw_layout.hpp"

namespace imufuse::tools {

using fusion::kChannels;
using fusion::kNaN;

SampleCsv::SampleCsv(int raw_sensors, std::uint32_t magnetometers)
    : raw_sensors_(raw_sensors), magnetometers_(magnetometers) {
  names_.push_back("t");
  for (int c = 0; c < kChannels; ++c) names_.push_back(channel_name(c));
  names_.push_back("used");
  for (int i = 0; i < raw_sensors_; ++i) {
    for (int c = 0; c < kChannels; ++c) names_.push_back(sensor_channel_name(i, c));
    names_.push_back("temp" + std::to_string(i));
  }
  // The magnetometers last: mag{i}_{x,y,z} in tesla, array frame, for the
  // sensors whose field is read; empty on samples without a new measurement.
  for (int i = 0; i < raw_sensors_; ++i)
    if (magnetometers_ >> i & 1U)
      for (const char* axis : {"_x", "_y", "_z"}) names_.push_back("mag" + std::to_string(i) + axis);
  values_.resize(names_.size());
}

void SampleCsv::header(std::string& out) const { codec::csv_format_header(names_, out); }

void SampleCsv::row(const codec::DecodedSample& s, std::string& out) {
  const fusion::FusedSample& f = s.fused;
  std::size_t j = 0;
  values_[j++] = static_cast<double>(f.t_ns) / 1e9;  // the nearest double: prints as the ns digits
  for (int c = 0; c < kChannels; ++c) values_[j++] = (f.valid >> c & 1u) ? f.channel(c) : kNaN;
  values_[j++] = static_cast<double>(f.used);
  for (int i = 0; i < raw_sensors_; ++i) {
    // A sensor the daemon did not report (no raw part, or fewer sensors than
    // announced) leaves its cells empty, like a dead sensor in a recording.
    const bool have = s.raw && i < s.raw->n_sensors;
    const fusion::SensorSample* r = have ? &s.raw->sensor[i] : nullptr;
    for (int c = 0; c < kChannels; ++c) values_[j++] = r && r->has(c) ? r->channel(c) : kNaN;
    values_[j++] = r && r->temp_valid ? r->temp : kNaN;
  }
  for (int i = 0; i < raw_sensors_; ++i) {
    if (!(magnetometers_ >> i & 1U)) continue;
    const fusion::SensorSample* r = s.raw && i < s.raw->n_sensors ? &s.raw->sensor[i] : nullptr;
    for (std::size_t a = 0; a < 3; ++a) values_[j++] = r && r->mag_valid ? r->mag[a] : kNaN;
  }
  codec::csv_format_row(values_, out);
}

bool write_all(int fd, std::string_view bytes) {
  while (!bytes.empty()) {
    const ssize_t n = ::write(fd, bytes.data(), bytes.size());
    if (n < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    bytes.remove_prefix(static_cast<std::size_t>(n));
  }
  return true;
}

}  // namespace imufuse::tools
