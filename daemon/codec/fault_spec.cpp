#include "fault_spec.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <vector>

#include "quote.hpp"
#include "text_fields.hpp"

namespace imufuse::codec {
namespace {

using fusion::Fault;

constexpr std::array<std::string_view, fusion::kChannels> kChannelNames{"gyro_x",  "gyro_y",  "gyro_z",
                                                                       "accel_x", "accel_y", "accel_z"};

bool parse_index(std::string_view s, int& v) {
  const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  return !s.empty() && ec == std::errc() && p == s.data() + s.size();
}

}  // namespace

std::optional<Fault> parse_fault(std::string_view text, int n_sensors, std::string* error) {
  *error = std::string("expected ") + kFaultSyntax;
  const std::size_t at = text.rfind('@');
  if (at == std::string_view::npos) return std::nullopt;
  Fault fault;
  if (!parse_finite(text.substr(at + 1), fault.t_s)) return std::nullopt;
  if (fault.t_s < 0) {
    *error = "the time must be >= 0";
    return std::nullopt;
  }
  const std::vector<std::string_view> f = split_fields(text.substr(0, at), ':');
  if (f.size() < 2 || !parse_index(f[0], fault.sensor)) return std::nullopt;
  if (fault.sensor < 0 || fault.sensor >= n_sensors) {
    *error = "sensor index " + quote(f[0]) + " is not in 0.." + std::to_string(n_sensors - 1);
    return std::nullopt;
  }
  const std::string_view kind = f[1];
  if (kind == "dead" || kind == "stuck") {
    if (f.size() != 2) return std::nullopt;
    fault.kind = kind == "dead" ? Fault::Kind::Dead : Fault::Kind::Stuck;
    return fault;
  }
  if (kind != "bias" && kind != "step" && kind != "ramp" && kind != "noise") return std::nullopt;
  if (f.size() < 3 || f.size() > 4 || !parse_finite(f[2], fault.value)) return std::nullopt;
  if (f.size() == 4) {
    const auto it = std::find(kChannelNames.begin(), kChannelNames.end(), f[3]);
    if (it == kChannelNames.end()) {
      *error = "channel " + quote(f[3]) + " is not one of gyro_x, gyro_y, gyro_z, accel_x, accel_y, accel_z";
      return std::nullopt;
    }
    fault.channel = static_cast<int>(it - kChannelNames.begin());
  } else if (kind == "step") {
    *error = "a step is on one channel: IDX:step:VALUE:CH@T_S, e.g. 0:step:0.01:gyro_x@5";
    return std::nullopt;
  }
  if (kind == "noise") {
    fault.kind = Fault::Kind::Noise;
    if (fault.value < 0) {
      *error = "the noise factor must be >= 0";
      return std::nullopt;
    }
  } else {
    fault.kind = kind == "ramp" ? Fault::Kind::Ramp : Fault::Kind::Bias;
  }
  return fault;
}

}  // namespace imufuse::codec
