// The JSON half of protocol v1: the incremental line splitter, the commands
// a client sends, the server's JSON messages, and their reading back. The
// binary frames are in protocol_frames.cpp.
#include "protocol_codec.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <initializer_list>

namespace imufuse::codec {

using nlohmann::json;
using nlohmann::ordered_json;
using fusion::kAxes;

// -------------------------------------------------------------- LineSplitter

void LineSplitter::feed(std::string_view bytes) {
  if (failed_) return;
  buf_.erase(0, head_);
  head_ = 0;
  buf_.append(bytes);
}

LineSplitter::Status LineSplitter::next(std::string_view& line) {
  while (!failed_) {
    const std::string_view rest = std::string_view(buf_).substr(head_);
    const std::size_t nl = rest.find('\n', scan_);
    if (nl == std::string_view::npos) {
      scan_ = rest.size();
      // A trailing '\r' may be the first half of "\r\n", so it does not count yet.
      const std::size_t content = rest.size() - (!rest.empty() && rest.back() == '\r');
      if (content <= kMaxCommandLine) return Status::Incomplete;
      failed_ = true;
      break;
    }
    std::size_t len = nl;
    if (len > 0 && rest[len - 1] == '\r') --len;
    head_ += nl + 1;
    scan_ = 0;
    if (len > kMaxCommandLine) {
      failed_ = true;
      break;
    }
    if (len == 0) continue;
    line = rest.substr(0, len);
    return Status::Line;
  }
  buf_ = std::string();
  head_ = scan_ = 0;
  if (reported_) return Status::Incomplete;
  reported_ = true;
  return Status::Overflow;
}

// ------------------------------------------------------------------ commands

namespace {

CommandError command_error(CommandErrorKind kind, std::string message) {
  return CommandError{kind, std::move(message)};
}

std::optional<CommandError> reject_unknown_fields(const json& j, const std::string& cmd,
                                                  std::initializer_list<std::string_view> known) {
  for (const auto& item : j.items()) {
    const std::string& key = item.key();
    if (key == "cmd") continue;
    bool ok = false;
    for (auto k : known) ok = ok || key == k;
    if (!ok)
      return command_error(CommandErrorKind::UnknownField,
                           cmd + ": unknown field \"" + key.substr(0, 64) + "\"");
  }
  return std::nullopt;
}

CommandError bad_field(const std::string& cmd, std::string_view field, std::string_view want) {
  return command_error(CommandErrorKind::BadField,
                       cmd + ": \"" + std::string(field) + "\" must be " + std::string(want));
}

// Floats are refused even when integral: a client sending 2.5 has a bug we
// should tell it about, not round away.
bool read_decimate(const json& v, std::uint32_t& out) {
  if (!v.is_number_unsigned()) return false;
  const auto n = v.get<std::uint64_t>();
  if (n < 1 || n > kMaxDecimate) return false;
  out = static_cast<std::uint32_t>(n);
  return true;
}

// A number; whether the filter takes it is the daemon's one rule
// (fusion::bandwidth_error), which knows the rate.
bool read_bandwidth(const json& v, double& out) {
  if (!v.is_number()) return false;
  out = v.get<double>();
  return std::isfinite(out);
}

// An absent field leaves `slot` empty; a present one must pass `read`.
template <class T, class Read>
bool read_optional(const json& j, const char* field, std::optional<T>& slot, Read read) {
  const auto it = j.find(field);
  if (it == j.end()) return true;
  T v{};
  if (!read(*it, v)) return false;
  slot = v;
  return true;
}

const std::string kDecimateRange = "an integer from 1 to " + std::to_string(kMaxDecimate);

Command parse_watch(const json& j) {
  const std::string cmd = "watch";
  if (auto e = reject_unknown_fields(j, cmd, {"format", "decimate", "raw"})) return *e;
  WatchCommand w;
  if (auto it = j.find("format"); it != j.end()) {
    if (*it == "json")
      w.format = StreamFormat::Json;
    else if (*it == "binary")
      w.format = StreamFormat::Binary;
    else
      return bad_field(cmd, "format", "\"json\" or \"binary\"");
  }
  if (auto it = j.find("decimate"); it != j.end() && !read_decimate(*it, w.decimate))
    return bad_field(cmd, "decimate", kDecimateRange);
  if (auto it = j.find("raw"); it != j.end()) {
    if (!it->is_boolean()) return bad_field(cmd, "raw", "true or false");
    w.raw = it->get<bool>();
  }
  return w;
}

Command parse_set(const json& j) {
  const std::string cmd = "set";
  if (auto e = reject_unknown_fields(j, cmd, {"gyro_bandwidth", "accel_bandwidth", "decimate"}))
    return *e;
  SetCommand s;
  if (!read_optional(j, "gyro_bandwidth", s.gyro_bandwidth_hz, read_bandwidth))
    return bad_field(cmd, "gyro_bandwidth", "a number of Hz");
  if (!read_optional(j, "accel_bandwidth", s.accel_bandwidth_hz, read_bandwidth))
    return bad_field(cmd, "accel_bandwidth", "a number of Hz");
  if (!read_optional(j, "decimate", s.decimate, read_decimate))
    return bad_field(cmd, "decimate", kDecimateRange);
  if (!s.gyro_bandwidth_hz && !s.accel_bandwidth_hz && !s.decimate)
    return command_error(CommandErrorKind::BadField,
                         "set: nothing to set (gyro_bandwidth, accel_bandwidth, decimate)");
  return s;
}

template <class C>
Command parse_plain(const json& j, const std::string& cmd) {
  if (auto e = reject_unknown_fields(j, cmd, {})) return *e;
  return C{};
}

Command parse_command_or_throw(std::string_view line) {
  json j;
  try {
    j = json::parse(line.begin(), line.end());
  } catch (const json::parse_error& e) {
    return command_error(CommandErrorKind::Malformed,
                         "malformed JSON at byte " + std::to_string(e.byte));
  }
  if (!j.is_object())
    return command_error(CommandErrorKind::NotObject,
                         "a command is a JSON object, e.g. {\"cmd\":\"status\"}");
  const auto c = j.find("cmd");
  if (c == j.end()) return command_error(CommandErrorKind::MissingCmd, "missing \"cmd\"");
  if (!c->is_string()) return command_error(CommandErrorKind::BadField, "\"cmd\" must be a string");
  const auto& name = c->get_ref<const std::string&>();
  if (name == "watch") return parse_watch(j);
  if (name == "set") return parse_set(j);
  if (name == "unwatch") return parse_plain<UnwatchCommand>(j, name);
  if (name == "status") return parse_plain<StatusCommand>(j, name);
  if (name == "get") return parse_plain<GetCommand>(j, name);
  if (name == "version") return parse_plain<VersionCommand>(j, name);
  return command_error(CommandErrorKind::UnknownCmd,
                       "unknown command \"" + name.substr(0, 64) +
                           "\" (watch, unwatch, status, get, set, version)");
}

}  // namespace

Command parse_command(std::string_view line) {
  try {
    return parse_command_or_throw(line);
  } catch (const std::exception& e) {
    return command_error(CommandErrorKind::Malformed, std::string("cannot parse command: ") + e.what());
  }
}

// ------------------------------------------------------------------ JSON out

namespace {

void append_line(const ordered_json& j, std::string& out) {
  // A message from a client or a driver may hold invalid UTF-8; replace it
  // rather than throw from an encoder.
  out += j.dump(-1, ' ', false, json::error_handler_t::replace);
  out += '\n';
}

// The sample is encoded by hand, not through a json tree: it is the one
// message sent at the full rate, and this path makes no allocation beyond
// the growth of `out`.
void put_double(double v, std::string& out) {
  if (!std::isfinite(v)) {
    out += "null";
    return;
  }
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);  // shortest form that round-trips
  out.append(buf, r.ptr);
}

template <class Int>
void put_int(Int v, std::string& out) {
  char buf[24];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

void put_vec(const fusion::Vec3& v, unsigned valid3, std::string& out) {
  out += '[';
  for (int a = 0; a < kAxes; ++a) {
    if (a) out += ',';
    if ((valid3 >> a) & 1u)
      put_double(v[a], out);
    else
      out += "null";
  }
  out += ']';
}

void put_raw(const fusion::ArraySample& raw, std::string& out) {
  out += ",\"raw\":[";
  for (int i = 0; i < raw.n_sensors; ++i) {
    const auto& s = raw.sensor[i];
    if (i) out += ',';
    out += "{\"sensor\":";
    put_int(i, out);
    out += ",\"gyro\":";
    put_vec(s.gyro, s.valid, out);
    out += ",\"accel\":";
    put_vec(s.accel, s.valid >> kAxes, out);
    out += ",\"temp\":";
    put_double(s.temp_valid ? s.temp : fusion::kNaN, out);
    out += ",\"valid\":";
    put_int(s.valid & fusion::kAllChannels, out);
    if (s.mag_valid) {
      out += ",\"mag\":";
      put_vec(s.mag, 7u, out);
    }
    out += '}';
  }
  out += ']';
}

void put_settings(const FilterSettings& s, ordered_json& j) {
  j["gyro_bandwidth"] = s.gyro_bandwidth_hz;
  j["accel_bandwidth"] = s.accel_bandwidth_hz;
  j["decimate"] = s.decimate;
}

}  // namespace

void encode_version(const VersionInfo& v, std::string& out) {
  append_line({{"class", "VERSION"}, {"proto_major", IMUFUSE_PROTO_MAJOR},
               {"proto_minor", IMUFUSE_PROTO_MINOR}, {"release", v.release},
               {"rate", v.rate_hz}, {"sensors", v.sensors}, {"magnetometers", v.magnetometers}},
              out);
}

void encode_sample_json(const fusion::FusedSample& s, const fusion::ArraySample* raw,
                        std::string& out) {
  out += "{\"class\":\"IMU\",\"seq\":";
  put_int(s.seq, out);
  out += ",\"t_ns\":";
  put_int(s.t_ns, out);
  out += ",\"gyro\":";
  put_vec(s.gyro, s.valid, out);
  out += ",\"accel\":";
  put_vec(s.accel, s.valid >> kAxes, out);
  out += ",\"temp\":";
  put_double(s.temp, out);
  out += ",\"used\":";
  put_int(s.used, out);
  // The filter's posterior variance per axis (protocol 1.5): what ROS 2's
  // covariances carry, so a bridge needs nothing but this line.
  const fusion::Vec3 gyro_var{s.variance[0], s.variance[1], s.variance[2]};
  const fusion::Vec3 accel_var{s.variance[3], s.variance[4], s.variance[5]};
  out += ",\"var\":{\"gyro\":";
  put_vec(gyro_var, s.valid, out);
  out += ",\"accel\":";
  put_vec(accel_var, s.valid >> kAxes, out);
  out += '}';
  if (raw) put_raw(*raw, out);
  out += "}\n";
}

void encode_error(std::string_view message, std::string& out) {
  append_line({{"class", "ERROR"}, {"message", std::string(message)}}, out);
}

void encode_dropped(std::uint64_t count, std::string& out) {
  append_line({{"class", "DROPPED"}, {"count", count}}, out);
}

void encode_watch_ack(const WatchCommand& w, std::string& out) {
  append_line({{"class", "WATCH"}, {"enable", true},
               {"format", w.format == StreamFormat::Binary ? "binary" : "json"},
               {"decimate", w.decimate}, {"raw", w.raw}},
              out);
}

void encode_unwatch_ack(std::string& out) {
  append_line({{"class", "WATCH"}, {"enable", false}}, out);
}

void encode_set_ack(const FilterSettings& now_in_effect, std::string& out) {
  ordered_json j{{"class", "SET"}};
  put_settings(now_in_effect, j);
  append_line(j, out);
}

void encode_status(const StatusReport& r, std::string& out) {
  ordered_json sensors = ordered_json::array();
  for (const auto& s : r.sensors)
    sensors.push_back(ordered_json{
        {"index", s.index},
        {"model", s.model},
        {"in_use", s.in_use},
        {"counters", ordered_json(s.counters)},
        {"health",
         ordered_json{{"state", s.health}, {"reason", s.reason}, {"counters", ordered_json(s.health_counters)}}}});
  ordered_json j{{"class", "STATUS"}, {"rate", r.rate_hz}, {"samples", r.samples},
                 {"overruns", r.overruns},
                 {"jitter_ns", {{"p50", r.jitter_p50_ns}, {"p99", r.jitter_p99_ns}, {"max", r.jitter_max_ns}}},
                 {"latency_ns", {{"p50", r.latency_p50_ns}, {"p99", r.latency_p99_ns}, {"max", r.latency_max_ns}}},
                 {"clients", r.clients}, {"dropped", r.dropped}, {"uptime_s", r.uptime_s}};
  if (r.recent_known) {
    auto pct = [](const Percentiles& p) {
      return ordered_json{
          {"p50", p.p50_ns}, {"p99", p.p99_ns}, {"max", p.max_ns}, {"count", p.count}, {"seconds", p.seconds}};
    };
    j["recent"] = ordered_json{{"jitter_ns", pct(r.recent_jitter)}, {"latency_ns", pct(r.recent_latency)}};
  }
  put_settings(r.settings, j);
  j["backend"] = r.backend;
  if (!r.link.empty()) j["link"] = ordered_json(r.link);
  if (!r.dds.empty()) j["dds"] = ordered_json(r.dds);
  j["sensors"] = std::move(sensors);
  append_line(j, out);
}

// ------------------------------------------------------------------ decoding

namespace {

std::string class_of(const json& j) {
  if (!j.is_object()) return {};
  const auto c = j.find("class");
  return c != j.end() && c->is_string() ? c->get<std::string>() : std::string();
}

// Reads [x,y,z] with nulls into v, setting the valid bits of the present axes.
bool read_vec(const json& j, fusion::Vec3& v, unsigned& valid3) {
  valid3 = 0;
  if (!j.is_array() || j.size() != kAxes) return false;
  for (int a = 0; a < kAxes; ++a) {
    if (j[a].is_null()) {
      v[a] = fusion::kNaN;
    } else if (j[a].is_number()) {
      v[a] = j[a].get<double>();
      valid3 |= 1u << a;
    } else {
      return false;
    }
  }
  return true;
}

bool read_temp(const json& j, double& t) {
  if (j.is_null()) {
    t = fusion::kNaN;
    return true;
  }
  if (!j.is_number()) return false;
  t = j.get<double>();
  return true;
}

bool read_raw(const json& j, fusion::ArraySample& raw, std::string& err) {
  if (!j.is_array() || j.size() > fusion::kMaxSensors) {
    err = "\"raw\" must be an array of at most " + std::to_string(fusion::kMaxSensors) + " sensors";
    return false;
  }
  raw.n_sensors = static_cast<int>(j.size());
  for (std::size_t i = 0; i < j.size(); ++i) {
    const json& e = j[i];
    auto& s = raw.sensor[i];
    unsigned g = 0, a = 0;
    const bool ok = e.is_object() && e.contains("sensor") && e["sensor"].is_number_unsigned() &&
                    e["sensor"].get<std::size_t>() == i &&
                    e.contains("gyro") && read_vec(e["gyro"], s.gyro, g) &&
                    e.contains("accel") && read_vec(e["accel"], s.accel, a) &&
                    e.contains("temp") && read_temp(e["temp"], s.temp);
    if (!ok) {
      err = "bad \"raw\" entry " + std::to_string(i);
      return false;
    }
    s.valid = static_cast<std::uint8_t>(g | a << kAxes);
    s.temp_valid = !std::isnan(s.temp);
    if (const auto m = e.find("mag"); m != e.end()) {  // protocol 1.4
      unsigned mv = 0;
      if (!read_vec(*m, s.mag, mv) || mv != 7u) {
        err = "bad \"mag\" in \"raw\" entry " + std::to_string(i);
        return false;
      }
      s.mag_valid = true;
    }
  }
  return true;
}

}  // namespace

bool parse_sample_json(std::string_view line, DecodedSample& out, std::string& err) {
  const json j = json::parse(line.begin(), line.end(), nullptr, false);
  if (j.is_discarded() || !j.is_object()) {
    err = "not a JSON object";
    return false;
  }
  if (class_of(j) != "IMU") {
    err = "not an IMU message";
    return false;
  }
  out = DecodedSample{};
  auto& s = out.fused;
  unsigned g = 0, a = 0;
  const auto seq = j.find("seq"), t = j.find("t_ns"), used = j.find("used");
  const bool ok = seq != j.end() && seq->is_number_unsigned() && t != j.end() &&
                  t->is_number_integer() && used != j.end() && used->is_number_unsigned() &&
                  j.contains("gyro") && read_vec(j["gyro"], s.gyro, g) && j.contains("accel") &&
                  read_vec(j["accel"], s.accel, a) && j.contains("temp") &&
                  read_temp(j["temp"], s.temp);
  if (!ok) {
    err = "IMU message with a missing or mistyped field";
    return false;
  }
  s.seq = seq->get<std::uint64_t>();
  s.t_ns = t->get<std::int64_t>();
  s.used = used->get<std::uint32_t>();
  s.valid = static_cast<std::uint8_t>(g | a << kAxes);
  if (auto v = j.find("var"); v != j.end()) {  // 1.5; older daemons send none
    fusion::Vec3 gv{}, av{};
    unsigned gm = 0, am = 0;
    if (!v->is_object() || !v->contains("gyro") || !read_vec((*v)["gyro"], gv, gm) || !v->contains("accel") ||
        !read_vec((*v)["accel"], av, am)) {
      err = "IMU message with a mistyped var";
      return false;
    }
    for (int c = 0; c < kAxes; ++c) {
      s.variance[c] = (gm >> c) & 1u ? gv[c] : fusion::kNaN;
      s.variance[kAxes + c] = (am >> c) & 1u ? av[c] : fusion::kNaN;
    }
  }
  if (auto r = j.find("raw"); r != j.end()) {
    out.raw.emplace();
    if (!read_raw(*r, *out.raw, err)) return false;
  }
  return true;
}

std::string message_class(std::string_view line) {
  return class_of(json::parse(line.begin(), line.end(), nullptr, false));
}

}  // namespace imufuse::codec
