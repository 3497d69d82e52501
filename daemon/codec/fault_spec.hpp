// The text form of a simulated sensor fault, IDX:KIND@T_S (SPEC §5), read by
// `imufuse simulate --fault` and by the daemon's `acquisition.sim.faults`, so
// that a fault tried offline can be replayed on the daemon word for word.
//   KIND  dead | stuck | bias:VALUE[:CH] | step:VALUE:CH | ramp:RATE[:CH] | noise:FACTOR[:CH]
//   CH    gyro_x gyro_y gyro_z accel_x accel_y accel_z (default: every channel)
#pragma once

#include <optional>
#include <string>
#include <string_view>

#include "imufuse/fusion/array_simulator.hpp"

namespace imufuse::codec {

// The grammar in one line, for help texts and error messages.
inline constexpr const char* kFaultSyntax =
    "IDX:KIND@T_S with KIND dead, stuck, bias:VALUE[:CH], step:VALUE:CH, ramp:RATE[:CH] or noise:FACTOR[:CH]";

// Sensor indices are checked against n_sensors. On failure, nullopt and a
// one-line reason in *error (the caller names where the text came from).
std::optional<fusion::Fault> parse_fault(std::string_view text, int n_sensors, std::string* error);

}  // namespace imufuse::codec
