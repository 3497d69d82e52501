// The line port on libgpiod 2.x (Debian 13's libgpiod3): CMake builds this
// file or gpiod_v1_line_port.cpp, by the libgpiod it finds. One request
// holds every SCL and SDA line, open drain with the pull-up through the line
// settings, so set_scl, set_sda and sample are each one GPIO_V2 ioctl
// (set_values_subset / get_values_subset over all of them) whatever the
// number of buses: the v1 port's property, kept. The INT lines are a second
// request with edge detection, read through an edge-event buffer, stamped on
// CLOCK_MONOTONIC as the v1 port's are.
#include <dirent.h>
#include <gpiod.h>

#include <array>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "gpiod_port_common.hpp"
#include "imufuse/drivers/gpiod_line_port.hpp"

namespace imufuse::drivers {

namespace {

constexpr std::size_t kMaxLines = 2 * kMaxBuses;  // a SCL per bus and a SDA per bus
constexpr std::size_t kEventBuffer = 64;

template <class T, void (*Free)(T*)>
struct Freer {
  void operator()(T* p) const { Free(p); }
};
using Settings = std::unique_ptr<gpiod_line_settings, Freer<gpiod_line_settings, gpiod_line_settings_free>>;
using LineConfig = std::unique_ptr<gpiod_line_config, Freer<gpiod_line_config, gpiod_line_config_free>>;
using RequestConfig = std::unique_ptr<gpiod_request_config, Freer<gpiod_request_config, gpiod_request_config_free>>;
using ChipInfo = std::unique_ptr<gpiod_chip_info, Freer<gpiod_chip_info, gpiod_chip_info_free>>;
using LineInfo = std::unique_ptr<gpiod_line_info, Freer<gpiod_line_info, gpiod_line_info_free>>;

bool all_digits(const std::string& s) {
  if (s.empty()) return false;
  for (char ch : s)
    if (!std::isdigit(static_cast<unsigned char>(ch))) return false;
  return true;
}

// libgpiod 1.6's gpiod_chip_open_lookup() took a path, a name, a number or a
// label; 2.x opens paths only. The same four forms, so configs carry over.
gpiod_chip* open_chip(const std::string& name) {
  if (name.find('/') != std::string::npos) return gpiod_chip_open(name.c_str());
  if (all_digits(name)) return gpiod_chip_open(("/dev/gpiochip" + name).c_str());
  if (name.rfind("gpiochip", 0) == 0) return gpiod_chip_open(("/dev/" + name).c_str());
  // A label: ask every chip. A chip we may not open does not answer.
  DIR* dev = opendir("/dev");
  if (!dev) return nullptr;
  gpiod_chip* found = nullptr;
  int denied = 0;
  while (const dirent* e = readdir(dev)) {
    if (std::strncmp(e->d_name, "gpiochip", 8) != 0) continue;
    gpiod_chip* chip = gpiod_chip_open(("/dev/" + std::string(e->d_name)).c_str());
    if (!chip) {
      if (errno == EACCES || errno == EPERM) denied = errno;
      continue;
    }
    ChipInfo info(gpiod_chip_get_info(chip));
    if (info && name == gpiod_chip_info_get_label(info.get())) {
      found = chip;
      break;
    }
    gpiod_chip_close(chip);
  }
  closedir(dev);
  errno = found ? 0 : (denied ? denied : ENOENT);
  return found;
}

}  // namespace

struct GpiodLinePort::Impl {
  gpiod_chip* chip = nullptr;
  gpiod_line_request* lines = nullptr;   // SCL lines first, then SDA lines
  gpiod_line_request* events = nullptr;  // INT lines
  gpiod_edge_event_buffer* buffer = nullptr;
  std::size_t scl_count = 0;
  std::size_t sda_count = 0;
  std::array<unsigned, kMaxLines> offsets{};
  std::array<gpiod_line_value, kMaxLines> values{};
  std::vector<unsigned> int_offsets;

  std::size_t line_count() const { return scl_count + sda_count; }

  ~Impl() {
    if (buffer) gpiod_edge_event_buffer_free(buffer);
    if (events) gpiod_line_request_release(events);
    if (lines) gpiod_line_request_release(lines);
    if (chip) gpiod_chip_close(chip);
  }

  // The chip's own answer to a request that failed with `err`: which of
  // `offs` is in use, and by whom.
  GpiodOpenResult request_failure(const GpiodPortConfig& c, const std::vector<unsigned>& offs, int err) const {
    if (err == EBUSY) {
      for (unsigned off : offs) {
        LineInfo info(gpiod_chip_get_line_info(chip, off));
        if (info && gpiod_line_info_is_used(info.get()))
          return gpiod_port::request_failure(c, err, static_cast<int>(off), gpiod_line_info_get_consumer(info.get()));
      }
    }
    return gpiod_port::request_failure(c, err, -1, nullptr);
  }

  // One request of `offs` with `settings`, or the reason it failed.
  GpiodOpenResult request(const GpiodPortConfig& c, const std::vector<unsigned>& offs, gpiod_line_settings* settings,
                          std::size_t event_buffer, gpiod_line_request*& out) const {
    LineConfig config(gpiod_line_config_new());
    RequestConfig request(gpiod_request_config_new());
    if (!config || !request) return gpiod_port::failure(GpiodError::request_failed, ENOMEM, "out of memory");
    if (gpiod_line_config_add_line_settings(config.get(), offs.data(), offs.size(), settings) < 0)
      return request_failure(c, offs, errno);
    gpiod_request_config_set_consumer(request.get(), c.consumer.c_str());
    if (event_buffer) gpiod_request_config_set_event_buffer_size(request.get(), event_buffer);
    out = gpiod_chip_request_lines(chip, request.get(), config.get());
    if (!out) return request_failure(c, offs, errno);
    return {};
  }
};

GpiodLinePort::GpiodLinePort() = default;
GpiodLinePort::~GpiodLinePort() = default;

void GpiodLinePort::close() { impl_.reset(); }

GpiodOpenResult GpiodLinePort::open(const GpiodPortConfig& c) {
  close();
  if (auto bad_config = gpiod_port::check_config(c); !bad_config) return bad_config;
  auto impl = std::make_unique<Impl>();
  impl->chip = open_chip(c.chip);
  if (!impl->chip) return gpiod_port::open_failure(c, errno);
  // Offsets beyond the chip are named before the kernel refuses them with a
  // bare EINVAL.
  ChipInfo info(gpiod_chip_get_info(impl->chip));
  const std::size_t lines_on_chip = info ? gpiod_chip_info_get_num_lines(info.get()) : 0;
  for (const auto* set : {&c.scl, &c.sda, &c.data_ready})
    for (unsigned off : *set)
      if (off >= lines_on_chip) return gpiod_port::no_such_line(c, off, EINVAL);

  impl->scl_count = c.scl.size();
  impl->sda_count = c.sda.size();
  std::vector<unsigned> offs(c.scl);
  offs.insert(offs.end(), c.sda.begin(), c.sda.end());
  for (std::size_t i = 0; i < offs.size(); ++i) {
    impl->offsets[i] = offs[i];
    impl->values[i] = GPIOD_LINE_VALUE_ACTIVE;  // released: the bus starts idle
  }
  Settings out(gpiod_line_settings_new());
  if (!out) return gpiod_port::failure(GpiodError::request_failed, ENOMEM, "out of memory");
  gpiod_line_settings_set_direction(out.get(), GPIOD_LINE_DIRECTION_OUTPUT);
  gpiod_line_settings_set_drive(out.get(), GPIOD_LINE_DRIVE_OPEN_DRAIN);
  gpiod_line_settings_set_output_value(out.get(), GPIOD_LINE_VALUE_ACTIVE);
  if (c.pull_up) gpiod_line_settings_set_bias(out.get(), GPIOD_LINE_BIAS_PULL_UP);
  if (auto r = impl->request(c, offs, out.get(), 0, impl->lines); !r) return r;

  if (!c.data_ready.empty()) {
    Settings in(gpiod_line_settings_new());
    if (!in) return gpiod_port::failure(GpiodError::request_failed, ENOMEM, "out of memory");
    gpiod_line_settings_set_direction(in.get(), GPIOD_LINE_DIRECTION_INPUT);
    gpiod_line_settings_set_edge_detection(in.get(), GPIOD_LINE_EDGE_BOTH);
    gpiod_line_settings_set_event_clock(in.get(), GPIOD_LINE_CLOCK_MONOTONIC);
    if (auto r = impl->request(c, c.data_ready, in.get(), kEventBuffer, impl->events); !r) return r;
    impl->buffer = gpiod_edge_event_buffer_new(kEventBuffer);
    if (!impl->buffer) return gpiod_port::failure(GpiodError::request_failed, ENOMEM, "out of memory");
    impl->int_offsets = c.data_ready;
  }
  impl_ = std::move(impl);
  return {};
}

std::size_t GpiodLinePort::bus_count() const { return impl_ ? impl_->sda_count : 0; }
bool GpiodLinePort::shared_scl() const { return impl_ && impl_->scl_count == 1; }
std::size_t GpiodLinePort::data_ready_count() const { return impl_ && impl_->events ? impl_->int_offsets.size() : 0; }

// One GPIO_V2_LINE_SET_VALUES ioctl sets every line of the request, so the
// SDA values ride along unchanged when SCL moves and vice versa.
bool GpiodLinePort::set_scl(std::uint32_t levels) {
  ++calls_;
  if (!impl_) return false;
  for (std::size_t i = 0; i < impl_->scl_count; ++i)
    impl_->values[i] = levels >> i & 1U ? GPIOD_LINE_VALUE_ACTIVE : GPIOD_LINE_VALUE_INACTIVE;
  return gpiod_line_request_set_values_subset(impl_->lines, impl_->line_count(), impl_->offsets.data(),
                                              impl_->values.data()) == 0;
}

bool GpiodLinePort::set_sda(std::uint32_t levels) {
  ++calls_;
  if (!impl_) return false;
  for (std::size_t i = 0; i < impl_->sda_count; ++i)
    impl_->values[impl_->scl_count + i] = levels >> i & 1U ? GPIOD_LINE_VALUE_ACTIVE : GPIOD_LINE_VALUE_INACTIVE;
  return gpiod_line_request_set_values_subset(impl_->lines, impl_->line_count(), impl_->offsets.data(),
                                              impl_->values.data()) == 0;
}

bool GpiodLinePort::sample(LineLevels& out) {
  ++calls_;
  if (!impl_) return false;
  std::array<gpiod_line_value, kMaxLines> read{};
  if (gpiod_line_request_get_values_subset(impl_->lines, impl_->line_count(), impl_->offsets.data(), read.data()) != 0)
    return false;
  out = gpiod_port::levels_of(read.data(), impl_->scl_count, impl_->sda_count,
                              [](gpiod_line_value v) { return v == GPIOD_LINE_VALUE_ACTIVE; });
  return true;
}

int GpiodLinePort::wait_data_ready(std::uint64_t timeout_ns, std::span<std::uint64_t> stamps) {
  if (!impl_ || !impl_->events) return -ENODEV;
  const int rc = gpiod_line_request_wait_edge_events(impl_->events, static_cast<std::int64_t>(timeout_ns));
  if (rc <= 0) return rc < 0 ? -errno : 0;
  const int n = gpiod_line_request_read_edge_events(impl_->events, impl_->buffer, kEventBuffer);
  if (n < 0) return -errno;
  int mask = 0;
  for (int k = 0; k < n; ++k) {
    gpiod_edge_event* ev = gpiod_edge_event_buffer_get_event(impl_->buffer, static_cast<unsigned long>(k));
    if (gpiod_edge_event_get_event_type(ev) != GPIOD_EDGE_EVENT_RISING_EDGE) continue;  // INT is active high by default
    const unsigned off = gpiod_edge_event_get_line_offset(ev);
    for (std::size_t i = 0; i < impl_->int_offsets.size(); ++i) {
      if (impl_->int_offsets[i] != off) continue;
      mask |= 1 << i;
      if (i < stamps.size()) stamps[i] = gpiod_edge_event_get_timestamp_ns(ev);
    }
  }
  return mask;
}

}  // namespace imufuse::drivers
