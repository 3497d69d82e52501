// The line port on libgpiod 1.6 (Debian 12's libgpiod2): CMake builds this
// file or gpiod_v2_line_port.cpp, by the libgpiod it finds. One of the two
// files that include gpiod.h; the guest of tests/vm runs it on gpio-sim.
#include <gpiod.h>

#include <cerrno>
#include <cstring>

#include "gpiod_port_common.hpp"
#include "imufuse/drivers/gpiod_line_port.hpp"

namespace imufuse::drivers {

struct GpiodLinePort::Impl {
  gpiod_chip* chip = nullptr;
  gpiod_line_bulk lines{};   // SCL lines first, then SDA lines
  gpiod_line_bulk events{};  // INT lines
  bool lines_requested = false;
  bool events_requested = false;
  std::size_t scl_count = 0;
  std::size_t sda_count = 0;
  int values[GPIOD_LINE_BULK_MAX_LINES] = {};

  ~Impl() {
    if (events_requested) gpiod_line_release_bulk(&events);
    if (lines_requested) gpiod_line_release_bulk(&lines);
    if (chip) gpiod_chip_close(chip);
  }
};

namespace {

GpiodOpenResult request_failure(const GpiodPortConfig& c, gpiod_line_bulk& bulk, int err) {
  if (err == EBUSY) {
    for (unsigned i = 0; i < gpiod_line_bulk_num_lines(&bulk); ++i) {
      gpiod_line* line = gpiod_line_bulk_get_line(&bulk, i);
      if (gpiod_line_is_used(line))
        return gpiod_port::request_failure(c, err, static_cast<int>(gpiod_line_offset(line)), gpiod_line_consumer(line));
    }
  }
  return gpiod_port::request_failure(c, err, -1, nullptr);
}

bool add_lines(gpiod_chip* chip, const std::vector<unsigned>& offsets, gpiod_line_bulk& bulk, unsigned& bad) {
  for (unsigned off : offsets) {
    gpiod_line* line = gpiod_chip_get_line(chip, off);
    if (!line) {
      bad = off;
      return false;
    }
    gpiod_line_bulk_add(&bulk, line);
  }
  return true;
}

}  // namespace

GpiodLinePort::GpiodLinePort() = default;
GpiodLinePort::~GpiodLinePort() = default;

void GpiodLinePort::close() { impl_.reset(); }

GpiodOpenResult GpiodLinePort::open(const GpiodPortConfig& c) {
  close();
  if (auto bad_config = gpiod_port::check_config(c); !bad_config) return bad_config;
  auto impl = std::make_unique<Impl>();
  impl->chip = gpiod_chip_open_lookup(c.chip.c_str());
  if (!impl->chip) return gpiod_port::open_failure(c, errno);
  gpiod_line_bulk_init(&impl->lines);
  gpiod_line_bulk_init(&impl->events);
  unsigned bad = 0;
  if (!add_lines(impl->chip, c.scl, impl->lines, bad) || !add_lines(impl->chip, c.sda, impl->lines, bad)) {
    return gpiod_port::no_such_line(c, bad, errno);
  }
  impl->scl_count = c.scl.size();
  impl->sda_count = c.sda.size();
  const std::size_t n = impl->scl_count + impl->sda_count;
  for (std::size_t i = 0; i < n; ++i) impl->values[i] = 1;  // released: the bus starts idle
  int flags = GPIOD_LINE_REQUEST_FLAG_OPEN_DRAIN;
  if (c.pull_up) flags |= GPIOD_LINE_REQUEST_FLAG_BIAS_PULL_UP;
  if (gpiod_line_request_bulk_output_flags(&impl->lines, c.consumer.c_str(), flags, impl->values) < 0) {
    return request_failure(c, impl->lines, errno);
  }
  impl->lines_requested = true;
  if (!c.data_ready.empty()) {
    if (!add_lines(impl->chip, c.data_ready, impl->events, bad)) {
      return gpiod_port::no_such_line(c, bad, errno);
    }
    if (gpiod_line_request_bulk_both_edges_events(&impl->events, c.consumer.c_str()) < 0) {
      return request_failure(c, impl->events, errno);
    }
    impl->events_requested = true;
  }
  impl_ = std::move(impl);
  return {};
}

std::size_t GpiodLinePort::bus_count() const { return impl_ ? impl_->sda_count : 0; }
bool GpiodLinePort::shared_scl() const { return impl_ && impl_->scl_count == 1; }
std::size_t GpiodLinePort::data_ready_count() const {
  return impl_ && impl_->events_requested ? gpiod_line_bulk_num_lines(&impl_->events) : 0;
}

// One GPIOHANDLE_SET_LINE_VALUES ioctl sets every line of the bulk, so the
// SDA values ride along unchanged when SCL moves and vice versa.
bool GpiodLinePort::set_scl(std::uint32_t levels) {
  ++calls_;
  if (!impl_) return false;
  for (std::size_t i = 0; i < impl_->scl_count; ++i) impl_->values[i] = static_cast<int>(levels >> i & 1U);
  return gpiod_line_set_value_bulk(&impl_->lines, impl_->values) == 0;
}

bool GpiodLinePort::set_sda(std::uint32_t levels) {
  ++calls_;
  if (!impl_) return false;
  for (std::size_t i = 0; i < impl_->sda_count; ++i) {
    impl_->values[impl_->scl_count + i] = static_cast<int>(levels >> i & 1U);
  }
  return gpiod_line_set_value_bulk(&impl_->lines, impl_->values) == 0;
}

bool GpiodLinePort::sample(LineLevels& out) {
  ++calls_;
  if (!impl_) return false;
  int read[GPIOD_LINE_BULK_MAX_LINES];
  if (gpiod_line_get_value_bulk(&impl_->lines, read) != 0) return false;
  out = gpiod_port::levels_of(read, impl_->scl_count, impl_->sda_count, [](int v) { return v != 0; });
  return true;
}

int GpiodLinePort::wait_data_ready(std::uint64_t timeout_ns, std::span<std::uint64_t> stamps) {
  if (!impl_ || !impl_->events_requested) return -ENODEV;
  timespec timeout{static_cast<time_t>(timeout_ns / 1000000000ULL), static_cast<long>(timeout_ns % 1000000000ULL)};
  gpiod_line_bulk fired;
  gpiod_line_bulk_init(&fired);
  const int rc = gpiod_line_event_wait_bulk(&impl_->events, &timeout, &fired);
  if (rc <= 0) return rc < 0 ? -errno : 0;
  int mask = 0;
  const unsigned n = gpiod_line_bulk_num_lines(&impl_->events);
  for (unsigned f = 0; f < gpiod_line_bulk_num_lines(&fired); ++f) {
    gpiod_line* line = gpiod_line_bulk_get_line(&fired, f);
    gpiod_line_event ev{};
    if (gpiod_line_event_read(line, &ev) < 0) return -errno;
    if (ev.event_type != GPIOD_LINE_EVENT_RISING_EDGE) continue;  // INT is active high by default
    for (unsigned i = 0; i < n; ++i) {
      if (gpiod_line_bulk_get_line(&impl_->events, i) != line) continue;
      mask |= 1 << i;
      if (i < stamps.size()) {
        stamps[i] = static_cast<std::uint64_t>(ev.ts.tv_sec) * 1000000000ULL + static_cast<std::uint64_t>(ev.ts.tv_nsec);
      }
    }
  }
  return mask;
}

}  // namespace imufuse::drivers
