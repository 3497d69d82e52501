#include "noise_file.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <toml++/toml.h>

#include "quote.hpp"

namespace imufuse::tools {
namespace {

using fusion::AxisErrors;
using fusion::SensorModel;
using fusion::Vec3;

struct FileError {
  std::string message;
};

// The per-axis keys of a [[sensor]] table, by the member they fill: a table
// rather than one getter call per key, so adding a key is one line here.
struct AxisKey {
  std::string_view name;
  AxisErrors SensorModel::*type;
  Vec3 AxisErrors::*field;
  bool non_negative;
};

constexpr AxisKey kAxisKeys[] = {
    {"gyroscope_noise_density", &SensorModel::gyro, &AxisErrors::noise_density, true},
    {"accelerometer_noise_density", &SensorModel::accel, &AxisErrors::noise_density, true},
    {"gyroscope_random_walk", &SensorModel::gyro, &AxisErrors::random_walk, true},
    {"accelerometer_random_walk", &SensorModel::accel, &AxisErrors::random_walk, true},
    {"gyroscope_bias_instability", &SensorModel::gyro, &AxisErrors::bias_instability, true},
    {"accelerometer_bias_instability", &SensorModel::accel, &AxisErrors::bias_instability, true},
    {"gyroscope_bias", &SensorModel::gyro, &AxisErrors::bias, false},
    {"accelerometer_bias", &SensorModel::accel, &AxisErrors::bias, false},
    {"gyroscope_scale_error", &SensorModel::gyro, &AxisErrors::scale_error, false},
    {"accelerometer_scale_error", &SensorModel::accel, &AxisErrors::scale_error, false},
};

constexpr std::string_view kChannelKeys[fusion::kChannels] = {"gyro_x",  "gyro_y",  "gyro_z",
                                                               "accel_x", "accel_y", "accel_z"};

class Reader {
 public:
  explicit Reader(const std::string& name) : name_(name) {}

  [[noreturn]] void fail(const toml::source_region& where, std::string_view key,
                         std::string_view msg) const {
    std::ostringstream s;
    // A quoted TOML key can hold any byte: escaped before it reaches a terminal.
    s << name_ << ':' << where.begin.line << ':' << where.begin.column << ": " << codec::escaped(key) << ": "
      << msg;
    throw FileError{s.str()};
  }

  double number(const toml::node& n, std::string_view key, bool non_negative) const {
    if (!n.is_number()) fail(n.source(), key, "expected a number");
    const double v = *n.value<double>();
    if (!std::isfinite(v)) fail(n.source(), key, "expected a finite number");
    if (non_negative && v < 0) fail(n.source(), key, "must be >= 0");
    return v;
  }

  // A number (the same on x, y and z) or an array [x, y, z].
  Vec3 vec3(const toml::node& n, std::string_view key, bool non_negative) const {
    if (n.is_number()) {
      const double v = number(n, key, non_negative);
      return {v, v, v};
    }
    const toml::array* a = n.as_array();
    if (!a || a->size() != 3) fail(n.source(), key, "expected a number or an array of 3 numbers");
    return {number((*a)[0], key, non_negative), number((*a)[1], key, non_negative),
            number((*a)[2], key, non_negative)};
  }

  SensorModel sensor(const toml::table& t, std::size_t index) const {
    SensorModel m;
    const std::string prefix = "sensor[" + std::to_string(index) + "].";
    for (auto&& [k, v] : t) {
      const std::string key = prefix + std::string(k.str());
      if (k.str() == "position") {
        m.position = vec3(v, key, false);
      } else if (k.str() == "temperature") {
        m.temp_c = number(v, key, false);
      } else if (const AxisKey* ak = axis_key(k.str())) {
        (m.*(ak->type)).*(ak->field) = vec3(v, key, ak->non_negative);
        if (ak->field == &AxisErrors::scale_error)
          for (double s : (m.*(ak->type)).*(ak->field))
            if (s <= -1) fail(v.source(), key, "must be > -1");
      } else {
        fail(k.source(), key, "unknown key (see docs/noise-file.md)");
      }
    }
    return m;
  }

  // n x n array of arrays of numbers, symmetric, non-negative diagonal.
  std::vector<double> matrix(const toml::node& n, std::string_view key, std::size_t size) const {
    const std::string shape = "expected " + std::to_string(size) + " rows of " +
                              std::to_string(size) + " numbers (one per sensor)";
    const toml::array* rows = n.as_array();
    if (!rows || rows->size() != size) fail(n.source(), key, shape);
    std::vector<double> out(size * size);
    for (std::size_t i = 0; i < size; ++i) {
      const toml::array* row = (*rows)[i].as_array();
      if (!row || row->size() != size) fail((*rows)[i].source(), key, shape);
      for (std::size_t j = 0; j < size; ++j) out[i * size + j] = number((*row)[j], key, false);
    }
    for (std::size_t i = 0; i < size; ++i) {
      if (out[i * size + i] < 0) fail((*(*rows)[i].as_array())[i].source(), key, "negative variance");
      for (std::size_t j = 0; j < i; ++j)
        if (std::abs(out[i * size + j] - out[j * size + i]) >
            1e-12 * std::max(std::abs(out[i * size + j]), std::abs(out[j * size + i])))
          fail((*(*rows)[i].as_array())[j].source(), key, "matrix is not symmetric");
    }
    return out;
  }

  NoiseFile file(const toml::table& root) const {
    NoiseFile out;
    for (auto&& [k, v] : root) {
      if (k.str() == "sensor" || k.str() == "covariance") continue;  // below, in order
      const std::string key(k.str());
      if (key == "correlation") {
        const double rho = number(v, key, false);
        if (rho < -1 || rho > 1) fail(v.source(), key, "must be in [-1, 1]");
        out.correlation = rho;
      } else if (key == "bias_instability_correlation_time") {
        const double tau = number(v, key, true);
        if (!(tau > 0)) fail(v.source(), key, "must be > 0");
        out.bias_instability_tau_s = tau;
      } else {
        fail(k.source(), key, "unknown key (see docs/noise-file.md)");
      }
    }
    const toml::node* sensors = root.get("sensor");
    if (!sensors) fail(root.source(), "sensor", "no [[sensor]] table");
    const toml::array* list = sensors->as_array();
    if (!list || !list->is_array_of_tables() || list->empty())
      fail(sensors->source(), "sensor", "expected [[sensor]] tables");
    for (std::size_t i = 0; i < list->size(); ++i) {
      if (i == static_cast<std::size_t>(fusion::kMaxSensors))
        fail((*list)[i].source(), "sensor", "at most 8 sensors");
      out.sensors.push_back(sensor(*(*list)[i].as_table(), i));
    }
    if (const toml::node* cov = root.get("covariance")) {
      const toml::table* t = cov->as_table();
      if (!t) fail(cov->source(), "covariance", "expected a [covariance] table");
      for (auto&& [k, v] : *t) {
        const std::string key = "covariance." + std::string(k.str());
        std::size_t c = 0;
        while (c < fusion::kChannels && kChannelKeys[c] != k.str()) ++c;
        if (c == fusion::kChannels) fail(k.source(), key, "unknown channel (gyro_x ... accel_z)");
        out.covariance[c] = matrix(v, key, out.sensors.size());
      }
    }
    return out;
  }

 private:
  static const AxisKey* axis_key(std::string_view name) {
    for (const AxisKey& k : kAxisKeys)
      if (k.name == name) return &k;
    return nullptr;
  }

  const std::string& name_;
};

}  // namespace

std::optional<NoiseFile> parse_noise_file(std::string_view text, const std::string& name,
                                          std::string* err) {
  try {
    const toml::table root = toml::parse(text, name);
    return Reader(name).file(root);
  } catch (const toml::parse_error& e) {
    std::ostringstream s;
    s << name << ':' << e.source().begin.line << ':' << e.source().begin.column << ": "
      << codec::escaped(e.description(), std::string_view::npos);
    *err = s.str();
  } catch (const FileError& e) {
    *err = e.message;
  }
  return std::nullopt;
}

}  // namespace imufuse::tools
