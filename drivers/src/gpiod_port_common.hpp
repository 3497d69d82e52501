// What the two libgpiod ports (gpiod_v1_line_port.cpp on the 1.6 API,
// gpiod_v2_line_port.cpp on the 2.x API) share: the checks of a port config
// and the messages of every failure, so that both say the same thing in the
// same words whichever libgpiod the build found. No gpiod.h here.
#pragma once

#include <cerrno>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>

#include "imufuse/drivers/gpiod_line_port.hpp"
#include "imufuse/drivers/parallel_bus.hpp"

namespace imufuse::drivers::gpiod_port {

inline GpiodOpenResult failure(GpiodError e, int err, std::string message) {
  return GpiodOpenResult{e, err, std::move(message)};
}

// The line counts, before any chip is opened.
inline GpiodOpenResult check_config(const GpiodPortConfig& c) {
  if (c.sda.empty() || c.sda.size() > kMaxBuses) return failure(GpiodError::bad_config, EINVAL, "need 1 to 8 SDA lines");
  if (c.scl.size() != 1 && c.scl.size() != c.sda.size())
    return failure(GpiodError::bad_config, EINVAL, "need one SCL line (shared) or one per SDA line");
  return {};
}

inline GpiodOpenResult open_failure(const GpiodPortConfig& c, int err) {
  if (err == EACCES || err == EPERM)
    return failure(GpiodError::permission, err, "permission denied opening GPIO chip " + c.chip);
  return failure(GpiodError::chip_not_found, err, "GPIO chip " + c.chip + " not found");
}

inline GpiodOpenResult no_such_line(const GpiodPortConfig& c, unsigned offset, int err) {
  return failure(GpiodError::invalid_line, err, c.chip + " has no line " + std::to_string(offset));
}

// A request the kernel refused. For EBUSY the caller names the line in use
// and its holder when it found one (busy_offset >= 0): what the user needs.
inline GpiodOpenResult request_failure(const GpiodPortConfig& c, int err, int busy_offset, const char* consumer) {
  if (err == EBUSY) {
    if (busy_offset >= 0)
      return failure(GpiodError::line_busy, err,
                     c.chip + " line " + std::to_string(busy_offset) + " is busy (used by " +
                         (consumer && *consumer ? consumer : "another consumer") + ")");
    return failure(GpiodError::line_busy, err, c.chip + ": a requested line is busy");
  }
  if (err == EACCES || err == EPERM)
    return failure(GpiodError::permission, err, "permission denied requesting lines on " + c.chip);
  return failure(GpiodError::request_failed, err,
                 "cannot request lines on " + c.chip + ": " + std::strerror(err) +
                     (c.pull_up ? " (bias pull-up needs Linux 5.5 or later)" : ""));
}

// The levels of one bulk read, SCL lines first and then SDA lines, as the
// engine takes them; `high` says which library value is a released line.
template <class Value, class High>
LineLevels levels_of(const Value* values, std::size_t scl_count, std::size_t sda_count, High high) {
  LineLevels out;
  for (std::size_t i = 0; i < scl_count; ++i) out.scl |= static_cast<std::uint32_t>(high(values[i])) << i;
  for (std::size_t i = 0; i < sda_count; ++i) out.sda |= static_cast<std::uint32_t>(high(values[scl_count + i])) << i;
  return out;
}

}  // namespace imufuse::drivers::gpiod_port
