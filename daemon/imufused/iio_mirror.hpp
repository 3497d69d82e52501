// The IIO-style mirror (SPEC §4): a directory tree shaped like
// /sys/bus/iio/devices, with the kernel ABI's names and formats (those of the
// inv_mpu6050 driver where it has them). iio:device0 is the fused virtual
// IMU, iio:device1..N the physical sensors. Files are replaced atomically
// (write, then rename), so a reader never sees a torn value.
//
// The mirror runs on the I/O thread at 10 Hz with 7 values per device, so it
// is written to be cheap in system calls. A changed value costs three: openat
// of a new file, write, renameat over the old one. That is the least a
// replacement can cost (a new inode, its text, its name), and the new inode
// is what keeps readers whole: nothing is ever written to a file after it has
// a public name, so a reader's open file holds the old value or the new one,
// never a mix. (A pwrite into the public file would not: a read(2) of a
// tmpfs or ext4 file is not atomic against a write(2) to it, even of the same
// length.) The rest is shared: every directory is held open and reached with
// openat/renameat (no path walk per file), the new files' descriptors are
// closed together at the end of an update (close_range(2) over each run of
// consecutive numbers, one call in the usual case), a value whose text has not
// changed is not rewritten, fchmod is called only when the umask would take
// bits the file needs, and the writable bandwidth files are read only when
// inotify says someone wrote to them.
//
// The directory is this daemon's alone: the constructor claims it (PathLock),
// and a second daemon on it exits 78 without touching it. Files removed under
// the daemon (rm -rf of a device, or of the whole tree) are put back at the
// next update, with one line in the log: inotify reports removals and moves
// by anyone else (our own renames are of dot files), and writes to the
// bandwidth files. Its queue is read once per update, in one read(2) of a
// buffer large enough for an update's own events.
#pragma once

#include <sys/types.h>

#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "acquisition_loop.hpp"
#include "acquisition_source.hpp"
#include "daemon_config.hpp"
#include "path_lock.hpp"

namespace imufuse::daemon {

// Fixed-point steps of the fused device: raw x scale = SI value.
inline constexpr double kFusedAnglvelScale = 1e-6;  // rad/s per LSB
inline constexpr double kFusedAccelScale = 1e-5;    // m/s^2 per LSB

std::string format_mount_matrix(const fusion::Mat3& m);

// The Umask line of a /proc/PID/status file (Linux 4.7 on), or nullopt. The
// mirror reads its umask this way because umask() can only be read by
// setting it, for the whole process.
std::optional<mode_t> umask_from_status(const char* path);

class IioMirror {
 public:
  // Claims `root`. Throws std::runtime_error naming mirror.path when another
  // daemon holds it, or the lock file cannot be made.
  IioMirror(std::string root, const config::DaemonConfig& config);
  ~IioMirror();
  IioMirror(const IioMirror&) = delete;
  IioMirror& operator=(const IioMirror&) = delete;

  // Creates the tree and its constant files. Throws std::runtime_error.
  void create(const std::vector<SensorInfo>& sensors, double gyro_bandwidth_hz, double accel_bandwidth_hz);
  // Rewrites the sample files from the latest sample.
  void update(const OutputSample& latest);
  // Every sample, not only those update() sees: a magnetometer's field
  // comes at its own rate (every other sample at 200 Hz), so the mirror
  // keeps each sensor's newest.
  void observe(const OutputSample& sample) {
    for (std::size_t i = 0; i < sensors_.size() && i < latest_mag_.size(); ++i) {
      const fusion::SensorSample& s = sample.input.sensor[i];
      if (!s.mag_valid) continue;
      latest_mag_[i] = s.mag;
      have_mag_[i] = true;
    }
  }

  // A user wrote a bandwidth file: what they asked for. Invalid writes are
  // reverted to `current` here and logged; valid ones are returned for the
  // caller to apply (the same path as the socket's `set`). Also puts back
  // what was removed under the daemon since the last call.
  struct Request {
    std::optional<double> gyro_bandwidth_hz, accel_bandwidth_hz;
  };
  // Valid is what fusion::bandwidth_error() accepts at `rate_hz`.
  Request poll_writes(double current_gyro_hz, double current_accel_hz, double rate_hz);
  // After a change from elsewhere (socket `set`, SIGHUP).
  void set_bandwidths(double gyro_hz, double accel_hz);

  // Removes the tree, then gives up the claim on it.
  void remove();
  const std::string& root() const { return root_; }

 private:
  // The values of a device that change with the samples: seven raw values,
  // and on a physical sensor its health.
  enum RawValue {
    kGyroX, kGyroY, kGyroZ, kAccelX, kAccelY, kAccelZ, kTemp, kMagnX, kMagnY, kMagnZ,
    kHealthState, kHealthReason, kHealthCounters, kRawValues
  };
  struct Device {
    std::string path;
    int fd = -1;                                     // the directory, held open
    int watch = -1;                                  // its inotify watch
    std::array<std::string, kRawValues> raw_text{};  // what each raw file holds now
    bool failing = false;  // warn once per outage of this directory, not 70 times a second
    bool removed = false;  // something in it was removed under us: repair before writing to it
  };

  void write(Device& d, const char* attr, std::string_view value);
  void write_raw(Device& d, RawValue v, long long value);
  // Replaces the file of `v` with `text` (newline included) unless it holds it already.
  void write_changed(Device& d, RawValue v, std::string_view text);
  bool replace(Device& d, const char* attr, std::string_view text);
  // Closes the descriptors of the files replace() made (see the top comment).
  void close_written();
  void failed(Device& d, const char* attr, const char* what);
  // The file's text, or nullopt when it does not exist.
  std::optional<std::string> read_attr(const Device& d, const char* attr) const;
  // Writes device `index`'s files that do not change; with `only_missing`,
  // just those that are not there. Returns how many it wrote.
  int write_constants(std::size_t index, bool only_missing);
  void open_device(Device& d);
  void watch(Device& d);
  // Reads what inotify queued: removals and moves mark their device removed,
  // a write to a bandwidth file marks that file to be read at this poll.
  void notice_events();
  void repair();
  void close_dirs();

  std::string root_;
  const config::DaemonConfig& config_;
  PathLock lock_;
  std::vector<SensorInfo> sensors_;
  std::vector<Device> devices_;  // [0] the fused IMU, [1..N] the sensors
  std::string written_gyro_bw_, written_accel_bw_;
  mode_t umask_ = 022;
  bool created_ = false;
  bool gyro_bw_empty_ = false, accel_bw_empty_ = false;  // that file was empty at the last poll
  bool gyro_bw_written_ = false, accel_bw_written_ = false;  // inotify saw a write to it since the last poll
  std::vector<int> unclosed_;       // descriptors of files replace() made this update
  bool close_range_works_ = true;   // false after ENOSYS/EPERM: close() one by one
  std::vector<char> event_buf_;     // for notice_events(), allocated once
  int inotify_fd_ = -1;  // -1: no inotify; removals are then noticed when a write fails
  int root_watch_ = -1;
  int removals_waiting_ = 0;  // polls the repair has waited for a removal still going on
  std::array<fusion::Vec3, fusion::kMaxSensors> latest_mag_{};
  std::array<bool, fusion::kMaxSensors> have_mag_{};
};

}  // namespace imufuse::daemon
