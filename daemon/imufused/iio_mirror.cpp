#include "iio_mirror.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <charconv>
#include <filesystem>
#include <stdexcept>
#include <utility>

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
constexpr const char* kRawAttr[] = {"in_anglvel_x_raw", "in_anglvel_y_raw", "in_anglvel_z_raw", "in_accel_x_raw",
                                    "in_accel_y_raw",   "in_accel_z_raw",   "in_temp_raw"};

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

IioMirror::IioMirror(std::string root, const config::DaemonConfig& config, const std::vector<SensorInfo>& sensors)
    : root_(std::move(root)), config_(config), sensors_(sensors) {}

IioMirror::~IioMirror() { close_dirs(); }

void IioMirror::close_dirs() {
  for (Device& d : devices_)
    if (d.fd >= 0) {
      ::close(d.fd);
      d.fd = -1;
    }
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
    failed(d, attr, "write");
    return false;
  }
  if (mode & umask_) ::fchmod(fd, mode);  // the mode is the ABI's, not the umask's
  const ssize_t n = ::write(fd, text.data(), text.size());
  ::close(fd);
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
  const std::string_view text(buf, static_cast<std::size_t>(end - buf));
  std::string& held = d.raw_text[v];
  if (text == held) return;  // a rename for an unchanged value is wasted work
  if (replace(d, kRawAttr[v], text)) held.assign(text);
}

void IioMirror::create(double gyro_bw, double accel_bw) {
  std::error_code ec;
  fs::create_directories(root_, ec);
  if (ec) throw std::runtime_error("mirror.path: cannot create " + root_ + ": " + ec.message());
  created_ = true;
  umask_ = current_umask();
  close_dirs();
  devices_.assign(sensors_.size() + 1, Device{});
  for (std::size_t d = 0; d < devices_.size(); ++d) {
    Device& dev = devices_[d];
    dev.path = root_ + "/iio:device" + std::to_string(d);
    fs::create_directories(dev.path, ec);
    if (ec) throw std::runtime_error("mirror.path: cannot create " + dev.path + ": " + ec.message());
    dev.fd = ::open(dev.path.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (dev.fd < 0) throw std::runtime_error("mirror.path: cannot open " + dev.path + ": " + std::strerror(errno));
    write(dev, "current_timestamp_clock", "monotonic");
    write(dev, "sampling_frequency", integer(config_.rate_hz));
    if (d == 0) {
      write(dev, "name", "imufuse");
      write(dev, "in_anglvel_scale", nano(kFusedAnglvelScale));
      write(dev, "in_accel_scale", nano(kFusedAccelScale));
      write(dev, "in_temp_scale", nano(1.0));  // raw is m degC already
      write(dev, "in_temp_offset", "0");
      write(dev, "in_anglvel_mount_matrix", format_mount_matrix(fusion::kIdentity3));
      write(dev, "in_accel_mount_matrix", format_mount_matrix(fusion::kIdentity3));
      write(dev, "sampling_frequency_available", integer(config_.rate_hz));
      set_bandwidths(gyro_bw, accel_bw);
    } else {
      const SensorInfo& s = sensors_[d - 1];
      const config::SensorConfig& sc = config_.sensors[d - 1];
      write(dev, "name", s.model);
      write(dev, "in_anglvel_scale", nano(s.gyro_scale));
      write(dev, "in_accel_scale", nano(s.accel_scale));
      write(dev, "in_temp_scale", nano(s.temp_scale * 1000));
      write(dev, "in_temp_offset", micro(s.temp_offset));
      write(dev, "in_anglvel_mount_matrix", format_mount_matrix(sc.mount_matrix));
      write(dev, "in_accel_mount_matrix", format_mount_matrix(sc.mount_matrix));
      write(dev, "sampling_frequency_available", "10 20 50 100 200 500");
    }
  }
}

void IioMirror::set_bandwidths(double gyro_hz, double accel_hz) {
  if (devices_.empty()) return;
  written_gyro_bw_ = micro(gyro_hz) + "\n";
  written_accel_bw_ = micro(accel_hz) + "\n";
  write(devices_[0], kGyroBwAttr, micro(gyro_hz));
  write(devices_[0], kAccelBwAttr, micro(accel_hz));
}

void IioMirror::update(const OutputSample& o) {
  if (devices_.empty()) return;
  auto lsb = [](double v, double scale) { return std::llround(v / scale); };
  Device& fused = devices_[0];
  for (int a = 0; a < 3; ++a) {
    if (o.fused.valid >> a & 1u) write_raw(fused, RawValue(kGyroX + a), lsb(o.fused.gyro[a], kFusedAnglvelScale));
    if (o.fused.valid >> (3 + a) & 1u)
      write_raw(fused, RawValue(kAccelX + a), lsb(o.fused.accel[a], kFusedAccelScale));
  }
  if (std::isfinite(o.fused.temp)) write_raw(fused, kTemp, std::llround(o.fused.temp * 1000));
  for (std::size_t i = 0; i < sensors_.size(); ++i) {
    const fusion::SensorSample& s = o.input.sensor[i];
    const SensorInfo& info = sensors_[i];
    Device& dev = devices_[i + 1];
    for (int a = 0; a < 3; ++a) {
      if (s.has(a)) write_raw(dev, RawValue(kGyroX + a), lsb(s.gyro[a], info.gyro_scale));
      if (s.has(3 + a)) write_raw(dev, RawValue(kAccelX + a), lsb(s.accel[a], info.accel_scale));
    }
    if (s.temp_valid) write_raw(dev, kTemp, std::llround(s.temp / info.temp_scale - info.temp_offset));
  }
}

std::string IioMirror::read_attr(const Device& d, const char* attr) const {
  std::string text;
  const int fd = ::openat(d.fd, attr, O_RDONLY | O_CLOEXEC);
  if (fd < 0) return text;
  char buf[256];
  for (ssize_t n; (n = ::read(fd, buf, sizeof buf)) > 0 && text.size() < 4096;) text.append(buf, static_cast<std::size_t>(n));
  ::close(fd);
  return text;
}

IioMirror::Request IioMirror::poll_writes(double current_gyro, double current_accel, double nyquist) {
  Request r;
  if (devices_.empty()) return r;
  Device& dev0 = devices_[0];
  auto check = [&](const char* attr, std::string& written, bool& empty_seen, double current,
                   std::optional<double>& out) {
    const std::string text = read_attr(dev0, attr);
    // A writer that has truncated the file but not yet written to it: look
    // again at the next poll rather than revert what is on its way.
    if (text.empty() && !std::exchange(empty_seen, true)) return;
    empty_seen = false;
    if (text == written) return;
    char* end = nullptr;
    const double v = std::strtod(text.c_str(), &end);
    while (end && (*end == '\n' || *end == ' ')) ++end;
    if (end == text.c_str() || (end && *end) || !(v > 0) || !(v < nyquist)) {
      written = micro(current) + "\n";
      write(dev0, attr, micro(current));  // first, so the log line means it is done
      log_warning("mirror: %s: rejected '%.*s' (need a number in (0, %g) Hz); reverted", attr,
                  static_cast<int>(text.find('\n') == std::string::npos ? text.size() : text.find('\n')),
                  text.c_str(), nyquist);
      return;
    }
    out = v;
    written = micro(v) + "\n";
  };
  check(kGyroBwAttr, written_gyro_bw_, gyro_bw_empty_, current_gyro, r.gyro_bandwidth_hz);
  check(kAccelBwAttr, written_accel_bw_, accel_bw_empty_, current_accel, r.accel_bandwidth_hz);
  return r;
}

void IioMirror::remove() {
  if (!created_) return;
  close_dirs();
  std::error_code ec;
  for (const Device& d : devices_) fs::remove_all(d.path, ec);
  devices_.clear();
  fs::remove(root_, ec);  // only if empty: never take what is not ours
  created_ = false;
}

}  // namespace imufuse::daemon
