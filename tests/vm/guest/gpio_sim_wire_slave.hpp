// Wire-level MPU slaves on a gpio-sim chip, answering a bit-bang master that
// drives the chip's lines through the GPIO character device from another
// thread or process: one SimMpu behind one I2cWireSlave per emulated bus, the
// same slave as the simulator's wires, here fed from the kernel.
//
// What the slave reads. A sysfs round trip under TCG costs far more than a bit
// at any useful clock, and a START or STOP lives in the few microseconds the
// master keeps SCL high, so polling the lines (values or line info) misses
// them. gpiolib's trace events log every master operation in order, per line:
// a bulk set logs each line's direction, "in" = released, "out" = driven low
// (gpiolib's open-drain emulation), and a bulk get logs what the master read.
// The slaves decode the master's intent from that log, in trace instances of
// their own, so START and STOP are exact whatever the timing.
//
// How the slave answers. A line's `pull` is the other side of the wire: a
// released line reads its pull, so writing pull-down drives it low (a wired
// AND). That needs tests/vm/modules/gpio-sim-open-drain.patch: stock gpio-sim
// leaves a released open-drain line at its last driven level.
//
// Why it stretches the clock. The slave is behind the master, so on a bit
// the slave drives, its SDA could land after the master sampled. Each bus has
// a gate: the slave holds its SCL low. The master releases SCL, reads it low
// and waits (the engine's stretch poll); the slave, which has decoded the log
// up to that read, has its SDA in place, and lets go. When the log shows a
// read with every SCL high (the master moves on only then), it gates again,
// so the next rise waits too, except where a STOP may come next: a gate still
// held when the master goes idle would make its next START find the bus busy.
//   - A gate is let go only after a logged read of its SCL low, that is with
//     every earlier master operation decoded and answered.
//   - It goes on again only where no STOP can come before the next rise, and
//     at the ACK of a write byte, so that the rise after it (data, STOP or
//     repeated START) finds the ACK let go.
//   - A bit the slave drives that the master sampled with no gate since its
//     rise is counted in `ungated`: its value was a race.
//
// Timing. Unpinned, the slave must gate again within the master's high + low
// time, which a busy host breaks under TCG. Pinned (WireSlaveConfig::cpu) on
// the master's CPU at a higher priority, it sleeps on the master's reads and
// preempts the master as each read's syscall returns: every read is answered
// before the master's next operation, whatever the host does to the guest.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "imufuse/drivers/mpu_model.hpp"
#include "imufuse/drivers/mpu_sample.hpp"

namespace imufuse::vmtest {

// Where a gpio-sim chip's lines are: the directory of its sim_gpioN attribute
// groups and the global number of its line 0, which the trace events print.
struct GpioSimLines {
  std::string chip_name;  // gpiochipN
  std::string sysfs_dir;  // /sys/devices/platform/gpio-sim.K/gpiochipN
  unsigned base = 0;

  // By chip name ("gpiochip3", "/dev/gpiochip3") or by its bank's label.
  // Throws std::runtime_error naming what was looked for.
  static GpioSimLines find(const std::string& name_or_label);
  std::string attribute_path(unsigned line, const std::string& attr) const;
};

// One line's `pull` attribute, kept open: a write then costs a few
// microseconds under TCG, against ~120 us to open, write and close it.
class SimLinePull {
 public:
  SimLinePull(const GpioSimLines& lines, unsigned line);  // throws
  ~SimLinePull();
  SimLinePull(const SimLinePull&) = delete;
  SimLinePull& operator=(const SimLinePull&) = delete;
  void set(bool up);  // throws; pull-up releases the line, pull-down drives it low
  bool up() const { return up_; }

 private:
  std::string path_;
  int fd_ = -1;
  bool up_ = false;
};

struct WireSlaveConfig {
  std::vector<unsigned> scl;  // one line per bus: a shared SCL is refused
  std::vector<unsigned> sda;  // one line per bus
  std::uint32_t buses = ~0U;  // the buses that get an MPU; the others have no device
  drivers::MpuModel model = drivers::MpuModel::mpu9150;
  std::uint8_t address = 0x68;
  // Bus b's samples, by the SimMpu's running sample index; empty: the
  // SimMpu's own still sample.
  std::function<drivers::MpuRaw(std::size_t bus, std::uint64_t index)> data;
  // >= 0: the reader runs on this CPU at SCHED_FIFO priority 90 (above the
  // daemon's default 50) and sleeps until the master reads. The master must
  // run on the same CPU; the tests run this way.
  int cpu = -1;
  // With cpu < 0, the reader spins this long on an empty log before it
  // sleeps in poll(), whose wake-up takes a millisecond or more under TCG.
  std::uint64_t spin_ns = 500'000'000;
};

struct WireSlaveStats {
  std::uint64_t events = 0;       // trace lines decoded
  std::uint64_t pull_writes = 0;  // SCL and SDA answers
  std::uint64_t gated = 0;        // gates let go once the master read them low, one per bus and rise
  std::uint64_t ungated = 0;      // slave-driven bits sampled without the gate: a race
  std::uint64_t lost = 0;         // events the trace buffer dropped (decoding is off after one)
};

struct WireSlaveBusCounts {
  std::uint64_t samples = 0;  // samples the MPU latched (bursts from ACCEL_XOUT_H)
  std::uint64_t starts = 0;   // START and repeated START
  std::uint64_t stops = 0;
};

class GpioSimWireSlave {
 public:
  // Throws std::invalid_argument for a bad line layout or no device at all.
  GpioSimWireSlave(GpioSimLines lines, WireSlaveConfig config);
  ~GpioSimWireSlave();
  GpioSimWireSlave(const GpioSimWireSlave&) = delete;
  GpioSimWireSlave& operator=(const GpioSimWireSlave&) = delete;

  // Sets up the trace instances, releases the slaves' lines and starts the
  // reader thread: the slaves are live when it returns. Throws
  // std::runtime_error when tracefs or the gpio events are missing, or the
  // reader cannot have its CPU.
  void start();
  // Stops the reader, releases every line and stops the recording; the
  // instances stay for the next slaves on the chip (make_instance).
  void stop();

  // All of these may be called while the slaves run.
  std::size_t bus_count() const { return config_.sda.size(); }
  bool has_device(std::size_t bus) const;
  std::uint8_t peek(std::size_t bus, std::uint8_t reg) const;
  WireSlaveBusCounts counts(std::size_t bus) const;
  WireSlaveStats stats() const;
  std::string error() const;  // empty while healthy; the reader stops at the first error

 private:
  struct Bus;
  struct Read {  // one SCL line of a master's bulk get
    std::size_t bus;
    bool high;
    bool released;
  };
  struct Line {
    int bus = -1;         // emulated bus on this line, -1 none
    bool scl = false;     // SCL (else SDA) of that bus
    bool released = true; // the master's intent: its last direction event was "in"
  };

  int make_instance(const std::string& dir, const char* buffer_kb, const std::string& directions,
                    const std::string& reads);
  void set_up_trace();
  void tear_down_trace();
  void run();
  void process(const char* text, std::size_t size);
  void on_line(const char* begin, const char* end);
  void on_direction(unsigned offset, bool in);
  void on_get(unsigned offset, bool high);
  void end_sample();
  void feed(Bus& b);
  void on_rise(Bus& b, bool master_sda);
  void on_fall(Bus& b);
  void on_start(Bus& b);
  void on_stop(Bus& b);
  bool gate_next(const Bus& b) const;
  void hold(Bus& b, bool low);
  void sync_sda(Bus& b);
  void release_all();
  const Bus* bus(std::size_t index) const;

  GpioSimLines lines_;
  WireSlaveConfig config_;
  std::vector<std::unique_ptr<Bus>> buses_;  // null where there is no device
  std::vector<Line> line_;                   // by line offset
  std::vector<std::string> instances_;       // trace instance directories
  int trace_fd_ = -1;                        // the log: master directions and SCL reads
  int bell_fd_ = -1;                         // the reads alone, to sleep on (pinned)
  int wake_fd_ = -1;
  std::thread thread_;
  std::atomic<bool> stopping_{false};
  mutable std::mutex mutex_;  // the devices, the decoders, stats_, error_
  WireSlaveStats stats_{};
  std::string error_;
  std::string partial_;  // a trace line split across reads
  std::vector<Read> sample_;        // the master's bulk get being read
  std::uint32_t sample_buses_ = 0;  // the buses in sample_
  std::size_t device_count_ = 0;
  bool gated_since_rise_ = false;   // some bus held the master since its last rise
};

}  // namespace imufuse::vmtest
