// A sensor's error counters, named once: the driver keeps them, and status,
// `imufuse top`, `probe` and the firmware's frames all take them from here,
// by these names, in this order.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

namespace imufuse::drivers {

// Named as PX4's perf counters are: what happened, counted.
struct MpuCounters {
  std::uint64_t bad_transfer = 0;       // any transfer that did not complete
  std::uint64_t nack = 0;               // of those, the ones NACKed
  std::uint64_t register_mismatch = 0;  // a configuration register read back wrong
  std::uint64_t reset = 0;              // re-initialisations after a fault (bring-up not counted)
  std::uint64_t stuck = 0;              // runs of identical samples
};

struct MpuCounterField {
  const char* name;
  std::uint64_t MpuCounters::*member;
};

inline constexpr std::array<MpuCounterField, 5> kMpuCounterFields{{
    {"bad_transfer", &MpuCounters::bad_transfer},
    {"nack", &MpuCounters::nack},
    {"register_mismatch", &MpuCounters::register_mismatch},
    {"reset", &MpuCounters::reset},
    {"stuck", &MpuCounters::stuck},
}};

}  // namespace imufuse::drivers
