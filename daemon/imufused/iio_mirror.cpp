#include "iio_mirror.hpp"

#include <fcntl.h>
#include <limits.h>
#include <sys/inotify.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <charconv>
#include <filesystem>
#include <stdexcept>
#include <utility>

#include "imufuse/fusion/steady_state_filter.hpp"
#include "quote.hpp"
#include "log.hpp"

namespace imufuse::daemon {
namespace {

namespace fs = std::filesystem;

constexpr const char* kGyroBwAttr = "in_anglvel_filter_low_pass_3db_frequency";
constexpr const char* kAccelBwAttr = "in_accel_filter_low_pass_3db_frequency";

// IIO_VAL_INT_PLUS_NANO / _MICRO style numbers.
std::string nano(double v) {
  char b[48];
  std::snprintf(b, sizeof b, "%.9f", v);
  return b;
}
std::string micro(double v) {
  char b[48];
  std::snprintf(b, sizeof b, "%.6f", v);
  return b;
}
std::string integer(double v) { return std::to_string(static_cast<long long>(std::llround(v))); }

bool is_writable(std::string_view attr) { return attr == kGyroBwAttr || attr == kAccelBwAttr; }

// The raw files of a device, in the order of IioMirror::RawValue.
// The last three are not IIO ABI (there is none for health): the health
// model's state, its reason and its counters ("name value" lines), on the
// physical devices only (docs/iio-mirror.md).
constexpr const char* kRawAttr[] = {"in_anglvel_x_raw", "in_anglvel_y_raw", "in_anglvel_z_raw",
                                    "in_accel_x_raw",   "in_accel_y_raw",   "in_accel_z_raw",
                                    "in_temp_raw",      "in_magn_x_raw",    "in_magn_y_raw",
                                    "in_magn_z_raw",    "health_state",     "health_reason",
                                    "health_counters"};
constexpr const char* kMagnScaleAttr[] = {"in_magn_x_scale", "in_magn_y_scale", "in_magn_z_scale"};

// As the kernel's ak8975 driver prints in_magn_*_scale: gauss per count,
// truncated to a whole micro-gauss (IIO_VAL_INT_PLUS_MICRO).
std::string magn_scale(double tesla_per_count) {
  char b[32];
  const auto ugauss = static_cast<long>(std::floor(tesla_per_count * 1e4 * 1e6 + 1e-6));
  std::snprintf(b, sizeof b, "%ld.%06ld", ugauss / 1000000, ugauss % 1000000);
  return b;
}

// What a device's watch reports: anything in it removed or moved away, or the
// directory itself. (A rename over an existing file, which is how we write,
// is reported as a move of our dot file, which notice_events() skips.)
constexpr std::uint32_t kDeviceEvents = IN_DELETE | IN_MOVED_FROM | IN_DELETE_SELF | IN_MOVE_SELF | IN_ONLYDIR;
constexpr std::uint32_t kRootEvents = IN_DELETE_SELF | IN_MOVE_SELF | IN_ONLYDIR;
// The fused device's watch also reports writes, for its bandwidth files:
// written in place (open, write, close) or replaced (a rename over it).
constexpr std::uint32_t kWriteEvents = IN_MODIFY | IN_CLOSE_WRITE | IN_MOVED_TO;
// An update's own events (one or two per value) fit many times over.
constexpr std::size_t kEventBufBytes = 64 * 1024;
// Polls a repair waits while removals go on (rm -rf takes a moment), so that
// one removal is one repair and one line.
constexpr int kMaxRepairWait = 10;
// Descriptors replace() may hold before they are closed together.
constexpr std::size_t kMaxUnclosed = 64;

// Runs `f` when the scope ends, however it ends.
template <class F>
struct AtExit {
  F f;
  ~AtExit() { f(); }
};

// Without /proc: a round trip through umask(), which another thread creating
// a file in between would feel.
mode_t current_umask() {
  if (auto m = umask_from_status("/proc/self/status")) return *m;
  const mode_t m = ::umask(0);
  ::umask(m);
  return m;
}

}  // namespace

std::optional<mode_t> umask_from_status(const char* path) {
  std::FILE* f = std::fopen(path, "re");
  if (!f) return std::nullopt;
  char line[256];
  unsigned m = 0;
  bool found = false;
  while (!found && std::fgets(line, sizeof line, f)) found = std::sscanf(line, "Umask: %o", &m) == 1;
  std::fclose(f);
  if (!found) return std::nullopt;
  return static_cast<mode_t>(m);
}

std::string format_mount_matrix(const fusion::Mat3& m) {
  std::string out;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      const double v = m[r * 3 + c];
      char b[32];
      if (v == std::round(v))
        std::snprintf(b, sizeof b, "%lld", static_cast<long long>(v));
      else
        std::snprintf(b, sizeof b, "%.6g", v);
      out += b;
      if (c < 2) out += ", ";
    }
    if (r < 2) out += "; ";
  }
  return out;
}

IioMirror::IioMirror(std::string root, const config::DaemonConfig& config)
    : root_(std::move(root)), config_(config) {
  PathLock::Failure why;
  if (!lock_.acquire(root_, &why)) throw std::runtime_error(why.describe("mirror.path", root_));
}

IioMirror::~IioMirror() { close_dirs(); }

void IioMirror::close_written() {
  if (unclosed_.empty()) return;
  std::sort(unclosed_.begin(), unclosed_.end());
  for (std::size_t i = 0, j; i < unclosed_.size(); i = j) {
    // unclosed_[i..j) are consecutive numbers, all ours: one call closes them.
    for (j = i + 1; j < unclosed_.size() && unclosed_[j] == unclosed_[j - 1] + 1;) ++j;
    const auto first = static_cast<unsigned>(unclosed_[i]), last = static_cast<unsigned>(unclosed_[j - 1]);
    if (close_range_works_ && ::close_range(first, last, 0) == 0) continue;
    close_range_works_ = false;  // ENOSYS (Linux before 5.9) or a filter without it: it closed nothing
    for (std::size_t k = i; k < j; ++k) ::close(unclosed_[k]);
  }
  unclosed_.clear();
}

void IioMirror::close_dirs() {
  close_written();
  for (Device& d : devices_)
    if (d.fd >= 0) {
      ::close(d.fd);
      d.fd = -1;
    }
  if (inotify_fd_ >= 0) ::close(inotify_fd_);  // and every watch with it
  inotify_fd_ = root_watch_ = -1;
}

void IioMirror::failed(Device& d, const char* attr, const char* what) {
  if (!d.failing)
    log_warning("mirror: cannot %s %s/%s: %s (further failures there are not logged until a write succeeds)", what,
                d.path.c_str(), attr, errno ? std::strerror(errno) : "short write");
  d.failing = true;
}

bool IioMirror::replace(Device& d, const char* attr, std::string_view text) {
  char tmp[96];
  std::snprintf(tmp, sizeof tmp, ".%s.tmp", attr);
  const mode_t mode = is_writable(attr) ? 0664 : 0444;
  errno = 0;
  const int fd = ::openat(d.fd, tmp, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, mode);
  if (fd < 0) {
    // ENOENT: the directory itself was removed. Not a failure to report:
    // the next poll puts it back (even without inotify).
    if (errno == ENOENT) d.removed = true;
    else failed(d, attr, "write");
    return false;
  }
  if (unclosed_.size() >= kMaxUnclosed) close_written();
  unclosed_.push_back(fd);  // closed with the others at the end of the update
  if (mode & umask_) ::fchmod(fd, mode);  // the mode is the ABI's, not the umask's
  // All of the text goes in before the file has its name, and nothing after.
  const ssize_t n = ::write(fd, text.data(), text.size());
  if (n != static_cast<ssize_t>(text.size()) || ::renameat(d.fd, tmp, d.fd, attr) != 0) {
    failed(d, attr, "replace");
    ::unlinkat(d.fd, tmp, 0);
    return false;
  }
  if (d.failing) {
    log_info("mirror: writing %s again", d.path.c_str());
    d.failing = false;
  }
  return true;
}

void IioMirror::write(Device& d, const char* attr, std::string_view value) {
  std::string text(value);
  text += '\n';
  replace(d, attr, text);
}

void IioMirror::write_raw(Device& d, RawValue v, long long value) {
  char buf[24];
  auto [end, ec] = std::to_chars(buf, buf + sizeof buf - 1, value);
  *end++ = '\n';
  write_changed(d, v, std::string_view(buf, static_cast<std::size_t>(end - buf)));
}

void IioMirror::write_changed(Device& d, RawValue v, std::string_view text) {
  std::string& held = d.raw_text[v];
  if (text == held) return;  // a rename for an unchanged value is wasted work
  if (replace(d, kRawAttr[v], text)) held.assign(text);
}

void IioMirror::create(const std::vector<SensorInfo>& sensors, double gyro_bw, double accel_bw) {
  const AtExit done{[this] { close_written(); }};
  std::error_code ec;
  fs::create_directories(root_, ec);
  if (ec) throw std::runtime_error("mirror.path: cannot create " + root_ + ": " + ec.message());
  created_ = true;
  umask_ = current_umask();
  close_dirs();
  sensors_ = sensors;
  written_gyro_bw_ = micro(gyro_bw) + "\n";
  written_accel_bw_ = micro(accel_bw) + "\n";
  inotify_fd_ = ::inotify_init1(IN_NONBLOCK | IN_CLOEXEC);
  gyro_bw_written_ = accel_bw_written_ = false;
  if (inotify_fd_ >= 0) event_buf_.resize(kEventBufBytes);
  if (inotify_fd_ < 0)
    log_warning("mirror: no inotify (%s): files removed under the daemon come back only when next rewritten",
                std::strerror(errno));
  else
    root_watch_ = ::inotify_add_watch(inotify_fd_, root_.c_str(), kRootEvents);
  devices_.assign(sensors_.size() + 1, Device{});
  for (std::size_t d = 0; d < devices_.size(); ++d) {
    Device& dev = devices_[d];
    dev.path = root_ + "/iio:device" + std::to_string(d);
    fs::create_directories(dev.path, ec);
    if (ec) throw std::runtime_error("mirror.path: cannot create " + dev.path + ": " + ec.message());
    open_device(dev);
    if (dev.fd < 0) throw std::runtime_error("mirror.path: cannot open " + dev.path + ": " + std::strerror(errno));
    write_constants(d, false);
  }
}

void IioMirror::open_device(Device& d) {
  // First, so that the directory's descriptor, held for good, takes a low
  // number and not one between those of the files an update makes (which
  // would split their close_range into two).
  close_written();
  if (d.fd >= 0) ::close(d.fd);
  d.fd = ::open(d.path.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  d.raw_text = {};  // a new directory holds none of them
  watch(d);
}

void IioMirror::watch(Device& d) {
  if (inotify_fd_ < 0) return;
  if (d.watch >= 0) ::inotify_rm_watch(inotify_fd_, d.watch);  // gone already if the directory is
  const bool fused = &d == &devices_.front();
  d.watch = ::inotify_add_watch(inotify_fd_, d.path.c_str(), kDeviceEvents | (fused ? kWriteEvents : 0));
}

int IioMirror::write_constants(std::size_t index, bool only_missing) {
  Device& dev = devices_[index];
  int written = 0;
  const auto put = [&](const char* attr, std::string_view value) {
    if (only_missing && ::faccessat(dev.fd, attr, F_OK, AT_SYMLINK_NOFOLLOW) == 0) return;
    write(dev, attr, value);
    ++written;
  };
  put("current_timestamp_clock", "monotonic");
  put("sampling_frequency", integer(config_.rate_hz));
  if (index == 0) {
    put("name", "imufuse");
    put("in_anglvel_scale", nano(kFusedAnglvelScale));
    put("in_accel_scale", nano(kFusedAccelScale));
    put("in_temp_scale", nano(1.0));  // raw is m degC already
    put("in_temp_offset", "0");
    put("in_anglvel_mount_matrix", format_mount_matrix(fusion::kIdentity3));
    put("in_accel_mount_matrix", format_mount_matrix(fusion::kIdentity3));
    put("sampling_frequency_available", integer(config_.rate_hz));
    // The bandwidths as they are now (written_* end in the newline write() adds).
    put(kGyroBwAttr, std::string_view(written_gyro_bw_).substr(0, written_gyro_bw_.size() - 1));
    put(kAccelBwAttr, std::string_view(written_accel_bw_).substr(0, written_accel_bw_.size() - 1));
  } else {
    const SensorInfo& s = sensors_[index - 1];
    const config::SensorConfig& sc = config_.sensors[index - 1];
    put("name", s.model);
    put("in_anglvel_scale", nano(s.gyro_scale));
    put("in_accel_scale", nano(s.accel_scale));
    put("in_temp_scale", nano(s.temp_scale * 1000));
    put("in_temp_offset", micro(s.temp_offset));
    put("in_anglvel_mount_matrix", format_mount_matrix(sc.mount_matrix));
    put("in_accel_mount_matrix", format_mount_matrix(sc.mount_matrix));
    put("sampling_frequency_available", "10 20 50 100 200 500");
    if (s.magn_scale) {
      for (int a = 0; a < 3; ++a) put(kMagnScaleAttr[a], magn_scale((*s.magn_scale)[static_cast<std::size_t>(a)]));
      put("in_magn_mount_matrix", format_mount_matrix(sc.mount_matrix));
    }
  }
  if (only_missing)  // a raw file that is missing is rewritten at the next update
    for (int v = 0; v < kRawValues; ++v)
      if (::faccessat(dev.fd, kRawAttr[v], F_OK, AT_SYMLINK_NOFOLLOW) != 0 && !dev.raw_text[v].empty()) {
        dev.raw_text[v].clear();
        ++written;
      }
  return written;
}

void IioMirror::notice_events() {
  if (inotify_fd_ < 0) return;
  constexpr std::size_t kLargestEvent = sizeof(inotify_event) + NAME_MAX + 1;
  const int fused_watch = devices_.empty() ? -1 : devices_.front().watch;
  bool removal = false;
  for (;;) {
    const ssize_t n = ::read(inotify_fd_, event_buf_.data(), event_buf_.size());
    if (n <= 0) break;
    for (const char* p = event_buf_.data(); p < event_buf_.data() + n;) {
      const auto* e = reinterpret_cast<const inotify_event*>(p);
      p += sizeof(inotify_event) + e->len;
      if (e->mask & IN_Q_OVERFLOW) {  // events were lost: assume the worst of each kind
        removal = gyro_bw_written_ = accel_bw_written_ = true;
        for (Device& d : devices_) d.removed = true;
        continue;
      }
      if (e->mask & IN_IGNORED) continue;             // a watch went with its directory
      if (e->len > 0 && e->name[0] == '.') continue;  // our own temporary files
      if (e->mask & kWriteEvents) {  // only the fused device's watch asks for these
        if (e->wd == fused_watch && e->len > 0) {
          gyro_bw_written_ |= std::strcmp(e->name, kGyroBwAttr) == 0;
          accel_bw_written_ |= std::strcmp(e->name, kAccelBwAttr) == 0;
        }
        continue;
      }
      removal = true;
      for (Device& d : devices_)
        if (e->wd == d.watch || e->wd == root_watch_) d.removed = true;
    }
    // Room left for the largest event: the queue was empty. (Else read on.)
    if (static_cast<std::size_t>(n) + kLargestEvent <= event_buf_.size()) break;
  }
  if (removal) ++removals_waiting_;
  else removals_waiting_ = 0;
}

void IioMirror::repair() {
  notice_events();
  // While removals go on, wait for them to end (a few polls at most).
  if (removals_waiting_ > 0 && removals_waiting_ < kMaxRepairWait) return;
  removals_waiting_ = 0;
  std::string what;
  for (std::size_t i = 0; i < devices_.size(); ++i) {
    Device& d = devices_[i];
    if (!d.removed) continue;
    d.removed = false;
    // Still the directory we hold? Not if it was removed or moved away.
    struct stat held{}, named{};
    const bool same = d.fd >= 0 && ::fstat(d.fd, &held) == 0 && held.st_nlink > 0 &&
                      ::stat(d.path.c_str(), &named) == 0 && held.st_ino == named.st_ino &&
                      held.st_dev == named.st_dev;
    if (!same) {
      std::error_code ec;
      fs::create_directories(d.path, ec);
      // The root may be new too (the same watch if it is not).
      if (inotify_fd_ >= 0) root_watch_ = ::inotify_add_watch(inotify_fd_, root_.c_str(), kRootEvents);
      open_device(d);
      if (d.fd < 0) {
        failed(d, "", ec ? "recreate" : "open");
        d.removed = true;  // again at the next poll
        continue;
      }
    }
    const int files = write_constants(i, same);
    if (!same) what += (what.empty() ? "" : ", ") + d.path.substr(root_.size() + 1) + " (recreated)";
    else if (files > 0)
      what += (what.empty() ? "" : ", ") + d.path.substr(root_.size() + 1) + " (" + std::to_string(files) + " files)";
  }
  if (!what.empty()) log_warning("mirror: repaired %s: removed under the daemon", what.c_str());
}

void IioMirror::set_bandwidths(double gyro_hz, double accel_hz) {
  if (devices_.empty()) return;
  const AtExit done{[this] { close_written(); }};
  written_gyro_bw_ = micro(gyro_hz) + "\n";
  written_accel_bw_ = micro(accel_hz) + "\n";
  write(devices_[0], kGyroBwAttr, micro(gyro_hz));
  write(devices_[0], kAccelBwAttr, micro(accel_hz));
}

void IioMirror::update(const OutputSample& o) {
  if (devices_.empty()) return;
  const AtExit done{[this] { close_written(); }};
  auto lsb = [](double v, double scale) { return std::llround(v / scale); };
  Device& fused = devices_[0];
  if (!fused.removed) {  // else put back first, at the next poll_writes()
    for (int a = 0; a < 3; ++a) {
      if (o.fused.valid >> a & 1u) write_raw(fused, RawValue(kGyroX + a), lsb(o.fused.gyro[a], kFusedAnglvelScale));
      if (o.fused.valid >> (3 + a) & 1u)
        write_raw(fused, RawValue(kAccelX + a), lsb(o.fused.accel[a], kFusedAccelScale));
    }
    if (std::isfinite(o.fused.temp)) write_raw(fused, kTemp, std::llround(o.fused.temp * 1000));
  }
  for (std::size_t i = 0; i < sensors_.size(); ++i) {
    const fusion::SensorSample& s = o.input.sensor[i];
    const SensorInfo& info = sensors_[i];
    Device& dev = devices_[i + 1];
    if (dev.removed) continue;
    for (int a = 0; a < 3; ++a) {
      if (s.has(a)) write_raw(dev, RawValue(kGyroX + a), lsb(s.gyro[a], info.gyro_scale));
      if (s.has(3 + a)) write_raw(dev, RawValue(kAccelX + a), lsb(s.accel[a], info.accel_scale));
    }
    if (s.temp_valid) write_raw(dev, kTemp, std::llround(s.temp / info.temp_scale - info.temp_offset));
    if (have_mag_[i] && info.magn_scale) {
      for (std::size_t a = 0; a < 3; ++a)
        write_raw(dev, RawValue(kMagnX + static_cast<int>(a)), std::llround(latest_mag_[i][a] / (*info.magn_scale)[a]));
    }
    const HealthSnapshot& h = o.health[i];
    std::string text = fusion::health_state_name(h.state);
    write_changed(dev, kHealthState, text += '\n');
    text = fusion::health_reason_name(h.reason);
    write_changed(dev, kHealthReason, text += '\n');
    text.clear();
    for (const fusion::NamedCounter& c : fusion::health_counter_list(h.counters))
      ((text += c.name) += ' ') += std::to_string(c.value) += '\n';
    write_changed(dev, kHealthCounters, text);
  }
}

std::optional<std::string> IioMirror::read_attr(const Device& d, const char* attr) const {
  const int fd = ::openat(d.fd, attr, O_RDONLY | O_CLOEXEC);
  if (fd < 0) return errno == ENOENT ? std::nullopt : std::optional<std::string>(std::string());
  std::string text;
  char buf[256];
  for (ssize_t n; (n = ::read(fd, buf, sizeof buf)) > 0 && text.size() < 4096;) text.append(buf, static_cast<std::size_t>(n));
  ::close(fd);
  return text;
}

IioMirror::Request IioMirror::poll_writes(double current_gyro, double current_accel, double rate_hz) {
  Request r;
  if (devices_.empty()) return r;
  const AtExit done{[this] { close_written(); }};
  repair();
  Device& dev0 = devices_[0];
  if (dev0.removed) return r;
  auto check = [&](const char* attr, std::string& written, bool& written_to, bool& empty_seen, double current,
                   std::optional<double>& out) {
    // Only a file someone wrote to since the last poll, or one found empty
    // then, can hold a request. Without inotify, every poll reads.
    if (inotify_fd_ >= 0 && !std::exchange(written_to, false) && !empty_seen) return;
    const std::optional<std::string> read = read_attr(dev0, attr);
    if (!read) {  // removed under us: not a write to reject; put back at the next poll
      dev0.removed = true;
      return;
    }
    const std::string& text = *read;
    // A writer that has truncated the file but not yet written to it: look
    // again at the next poll rather than revert what is on its way.
    if (text.empty() && !std::exchange(empty_seen, true)) return;
    empty_seen = false;
    if (text == written) return;
    char* end = nullptr;
    const double v = std::strtod(text.c_str(), &end);
    while (end && (*end == '\n' || *end == ' ')) ++end;
    const bool number = end != text.c_str() && !(end && *end);
    if (const char* why = number ? fusion::bandwidth_error(v, rate_hz) : "must be a number of Hz") {
      written = micro(current) + "\n";
      write(dev0, attr, micro(current));  // first, so the log line means it is done
      const std::string shown = codec::quote(std::string_view(text).substr(0, text.find('\n')));
      log_warning("mirror: %s: rejected %s: %s (sample rate %g Hz); reverted", attr, shown.c_str(), why, rate_hz);
      return;
    }
    out = v;
    written = micro(v) + "\n";
  };
  check(kGyroBwAttr, written_gyro_bw_, gyro_bw_written_, gyro_bw_empty_, current_gyro, r.gyro_bandwidth_hz);
  check(kAccelBwAttr, written_accel_bw_, accel_bw_written_, accel_bw_empty_, current_accel, r.accel_bandwidth_hz);
  return r;
}

void IioMirror::remove() {
  if (created_) {
    close_dirs();
    std::error_code ec;
    for (const Device& d : devices_) fs::remove_all(d.path, ec);
    devices_.clear();
    fs::remove(root_, ec);  // only if empty: never take what is not ours
    created_ = false;
  }
  lock_.release();  // after the tree has gone: until then it is ours
}

}  // namespace imufuse::daemon
