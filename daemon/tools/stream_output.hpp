// Turning the daemon's stream into output: the SPEC §5 CSV rows of received
// samples (`stream --format csv` and `record` write the same file), and
// whole-buffer writes to a descriptor.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "protocol_codec.hpp"

namespace imufuse::tools {

// Columns: t (s, the sample's CLOCK_MONOTONIC time), gyro_{x,y,z},
// accel_{x,y,z}, used; with raw_sensors > 0 also gyro{i}_{x,y,z},
// accel{i}_{x,y,z}, temp{i} for each sensor i < raw_sensors, the calibrated
// samples, which is what `imufuse fuse` reads back as a raw recording, then
// mag{i}_{x,y,z} for the sensors in `magnetometers` (VERSION's mask; tesla,
// empty without a new magnetometer measurement).
class SampleCsv {
 public:
  explicit SampleCsv(int raw_sensors, std::uint32_t magnetometers = 0);
  void header(std::string& out) const;
  // Appends one row; a channel without a value is an empty cell.
  void row(const codec::DecodedSample& s, std::string& out);

 private:
  int raw_sensors_;
  std::uint32_t magnetometers_;
  std::vector<std::string> names_;
  std::vector<double> values_;
};

// Writes all of `bytes`, resuming after short writes. False with errno set
// on failure (EPIPE: the reader has gone).
bool write_all(int fd, std::string_view bytes);

}  // namespace imufuse::tools
