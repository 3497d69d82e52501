// The array of sensors: one engine for the daemon, `imufuse probe` and the
// firmware alike.
//   - bring-up: every driver stepped together, so their 100 ms reset waits
//     overlap, until each runs or has failed, or a time limit;
//   - the read cycle: sensors that share an address form a group, read in
//     lockstep with one parallel 14-byte burst, then, for the drivers due a
//     configuration re-check, one parallel read per distinct register
//     (normally one: the tables are the same);
//   - re-initialisation: a sensor that fell out (a silent reset, stuck data)
//     is stepped back up, at most one driver step per cycle, so a cycle stays
//     short;
//   - the counters of every sensor (MpuCounters).
// Stepped by its caller, with the caller's clock. No heap, no exceptions, no
// threads: the storage is fixed, so the same object runs on the M3.
#pragma once

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>

#include "imufuse/drivers/bus_lane.hpp"
#include "imufuse/drivers/mpu_driver.hpp"
#include "imufuse/drivers/parallel_bus.hpp"

namespace imufuse::drivers {

// One sensor of the array: where it is and how to set it up.
struct SensorSpec {
  std::size_t bus = 0;
  std::uint8_t address = mpu::kAddress;
  MpuModel hint = MpuModel::mpu6050;  // picks among the parts that share WHO_AM_I 0x68
  MpuSettings settings{};
};

// One MPU at the default address on each of buses 0..buses-1 (sensor b on
// bus b), as `probe`, the tests and the benchmarks want; use the first
// `buses` entries.
std::array<SensorSpec, kMaxBuses> one_sensor_per_bus(std::size_t buses, MpuModel hint, const MpuSettings& settings);

// Why specs were refused; the config checks the same things with its own
// key names first, so a daemon never sees these.
enum class SensorArrayError : std::uint8_t { none, no_sensors, too_many, no_such_bus, duplicate };

class SensorArray {
 public:
  // 8 on the host, the firmware's 4 in its build (fusion/types.hpp says why).
  static constexpr std::size_t kMaxSensors = IMUFUSE_MAX_SENSORS;
  static constexpr std::uint64_t kNever = MpuDriver::kNever;
  // Bring-up gives up on a sensor that neither runs nor has failed by then
  // (one whose configuration keeps reading back wrong).
  static constexpr std::uint64_t kBringUpLimitNs = 3000000000ULL;

  // Sensor i is specs[i]. Refused specs (error() != none) leave an empty
  // array that reads nothing.
  SensorArray(ParallelBus& bus, std::span<const SensorSpec> specs);
  SensorArray(const SensorArray&) = delete;
  SensorArray& operator=(const SensorArray&) = delete;

  SensorArrayError error() const { return error_; }
  std::size_t size() const { return count_; }
  const SensorSpec& spec(std::size_t i) const { return specs_[i]; }
  const MpuDriver& driver(std::size_t i) const { return *drivers_[i]; }
  MpuDriver& driver(std::size_t i) { return *drivers_[i]; }
  const MpuCounters& counters(std::size_t i) const { return drivers_[i]->counters(); }
  // How the last failed transfer on sensor i's bus failed (ok: none has).
  BusStatus last_failure(std::size_t i) const { return lanes_[specs_[i].bus]->last_failure(); }

  // Bit i: sensor i runs.
  std::uint32_t running_mask() const;
  // Every sensor runs or has given up.
  bool settled() const;

  // Bring-up with the caller's clock: `clock.now()` gives the time and
  // `clock.sleep_until(t)` waits for it (a real sleep, or a simulator's
  // virtual clock). Returns when settled() or after kBringUpLimitNs.
  template <class Clock>
  void bring_up(Clock& clock) {
    const std::uint64_t limit = clock.now() + kBringUpLimitNs;
    for (;;) {
      std::uint64_t next = kNever;
      for (std::size_t i = 0; i < count_; ++i) {
        if (!coming_up(i)) continue;
        const std::uint64_t t = clock.now();
        if (due_[i] <= t) due_[i] = drivers_[i]->step(t);
        if (coming_up(i)) next = std::min(next, due_[i]);
      }
      if (next == kNever || clock.now() >= limit) break;
      clock.sleep_until(std::min(next, limit));
    }
    for (std::size_t i = 0; i < count_; ++i) {
      was_running_[i] = drivers_[i]->running();
      if (was_running_[i]) due_[i] = 0;
    }
  }

  // One read cycle: out[i] gets sensor i's sample (valid or not; a sensor
  // that is not running gets status inactive). Returns the valid ones' mask.
  std::uint32_t read(std::span<MpuSample> out);

  // The magnetometers (an MPU-9150's AK8975, at 0x0C behind each MPU's
  // bypass): when a measurement has had its 9 ms, one parallel 8-byte read
  // on every bus with a running one, then one parallel write starting the
  // next. mag[i] gets sensor i's measurement when one was read this call
  // (valid), else valid = false. Returns the mask of valid ones. At most one
  // magnetometer a bus (the config refuses two: both answer at 0x0C).
  std::uint32_t read_magnetometers(std::uint64_t now_ns, std::span<MagSample> mag);

  // After read(): steps at most one sensor that fell out back towards
  // running, taking them in turn; the 100 ms reset waits overlap.
  void recover(std::uint64_t now_ns);

  // Start-time spread of the last cycle's bursts (the largest over groups).
  std::uint64_t last_skew_ns() const { return skew_ns_; }

 private:
  // Sensors at one address, at most one per bus: read in lockstep.
  struct Group {
    std::uint8_t address = 0;
    std::uint32_t buses = 0;                      // bit b: a sensor of this group is on bus b
    std::array<std::uint8_t, kMaxBuses> sensor{};  // its index, by bus
  };

  bool coming_up(std::size_t i) const;
  void read_group(const Group& g, std::span<MpuSample> out, std::uint32_t& valid);

  ParallelBus& bus_;
  SensorArrayError error_ = SensorArrayError::none;
  std::size_t count_ = 0;
  std::size_t groups_ = 0;
  std::array<SensorSpec, kMaxSensors> specs_{};
  std::array<std::optional<BusLane>, kMaxBuses> lanes_{};
  std::array<std::optional<MpuDriver>, kMaxSensors> drivers_{};
  std::array<Group, kMaxSensors> group_{};
  std::array<std::uint64_t, kMaxSensors> due_{};
  std::array<bool, kMaxSensors> was_running_{};
  std::array<std::uint64_t, kMaxSensors> mag_due_{};  // when sensor i's measurement is done
  std::array<std::uint8_t, kMaxSensors> mag_waits_{};  // reads in a row that found it not ready
  std::size_t recover_next_ = 0;
  std::uint64_t skew_ns_ = 0;
};

}  // namespace imufuse::drivers
