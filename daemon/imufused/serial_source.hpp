// backend = "serial" (SPEC §7): the LPC1768 firmware's frames over a UART,
// opened and set up with Boost.Asio's serial_port (8N1, no flow control, at
// acquisition.serial.baud). start() sets the firmware's rate and raw mode and
// waits for its acks; every read() is then the next sample frame, decoded
// with the datasheet scales into the normal pipeline, so config, fusion,
// health, socket and mirror work as on any backend. With
// acquisition.serial.fusion = "firmware" the firmware fuses too (raw and
// fused mode, the config's bandwidths, retuned by `set`) and device_fused()
// publishes its output in place of the daemon's. Frames arrive at the
// firmware's rate: the source paces the cycle. A corrupted frame is counted
// (CRC, COBS, over-long, malformed) and the reader is back in step at the
// next delimiter; a lost one shows as a gap in the frames' seq, counted too.
// Samples are stamped on CLOCK_MONOTONIC when their frame is complete.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "acquisition_source.hpp"

namespace imufuse::daemon {

class SerialSource final : public AcquisitionSource {
 public:
  explicit SerialSource(const config::DaemonConfig& config);
  ~SerialSource() override;
  SerialSource(const SerialSource&) = delete;
  SerialSource& operator=(const SerialSource&) = delete;

  void start() override;
  bool read(fusion::ArraySample& out, std::int64_t& start_ns, std::int64_t& end_ns) override;
  bool paces_itself() const override { return true; }
  bool device_fused(fusion::FusedSample& out) override;
  void retune(fusion::SensorType type, fusion::FilterTuning tuning) override;
  void interrupt() override;
  const std::vector<SensorInfo>& sensors() const override;
  drivers::MpuCounters counters(int sensor) const override;
  const char* name() const override { return "serial"; }
  std::vector<std::pair<const char*, std::uint64_t>> link_counters() const override;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace imufuse::daemon
