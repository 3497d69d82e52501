// A device's own sample clock, mapped onto CLOCK_MONOTONIC: for the serial
// backend, whose frames carry the firmware's microsecond stamp of each
// sampling instant. Stamping a sample when its frame arrives would put the
// link's latency into every timestamp, and a USB serial adapter delivers in
// bursts (its latency timer holds bytes for up to 16 ms): the samples would
// look jittered by milliseconds when the device sampled them microseconds
// apart.
//
// arrival - device time = the clocks' offset + this frame's latency, and the
// latency is never negative, so the smallest difference seen is the offset
// (plus the link's least latency). The estimate is that lower envelope: a
// smaller difference lowers it at once; otherwise it rises by kMaxDrift of
// the device time since the last sample, which follows a device clock slower
// than the host's by up to that much. A sample is stamped at its device time
// plus the estimate: spaced as the device sampled it, never after it
// arrived, and never before the sample ahead of it. Should
// every frame for kLagNs of device time arrive more than kMaxLag after its
// stamp (a clock far slower than any crystal), the estimate is taken again
// from the arrival, forward, and counted.
// Pure: no clock of its own, no allocation; the real-time cycle calls it.
#pragma once

#include <cstdint>

namespace imufuse::daemon {

class DeviceClock {
 public:
  static constexpr double kMaxDrift = 200e-6;             // 200 ppm: any crystal, not an RC oscillator
  static constexpr std::int64_t kMaxLag = 100'000'000;    // 100 ms
  static constexpr std::int64_t kLagNs = 2'000'000'000;   // 2 s of frames all that late: a step

  // The sample stamped t_us by the device (its 32-bit microsecond clock,
  // which wraps every 71.6 minutes), whose frame arrived at arrival_ns.
  // Returns its time on CLOCK_MONOTONIC.
  std::int64_t map(std::uint32_t t_us, std::int64_t arrival_ns);
  // The device restarted: its clock started again from zero.
  void restart() { have_ = false; }

  std::uint64_t steps() const { return steps_; }  // estimates taken again (kMaxLag)

 private:
  bool have_ = false;
  std::uint32_t last_us_ = 0;
  std::int64_t device_ns_ = 0;  // the device clock unwrapped, ns
  std::int64_t offset_ = 0;     // monotonic - device
  std::int64_t late_ns_ = 0;    // device time since the last frame within kMaxLag
  std::uint64_t steps_ = 0;
};

}  // namespace imufuse::daemon
