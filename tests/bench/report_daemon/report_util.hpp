// The two helpers that report_daemon's parts all use: printf into a string,
// and the clock the daemon stamps t_ns with.
#pragma once

#include <cstdint>
#include <string>

namespace imufuse::report {

// printf into a std::string (at most 511 characters: these are table cells
// and short messages).
std::string fmt(const char* f, ...) __attribute__((format(printf, 1, 2)));

// CLOCK_MONOTONIC in ns: the clock of the daemon's t_ns, so that now - t_ns
// is a latency.
std::int64_t mono_ns();

}  // namespace imufuse::report
