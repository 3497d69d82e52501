#include "client_messages.hpp"

#include <nlohmann/json.hpp>

namespace imufuse::tools {

namespace {

using nlohmann::json;

// Fields are read through json's checked accessors; a missing or mistyped one
// throws, and the parse functions turn that into their one-line error.
json object_of_class(std::string_view line, std::string_view cls) {
  json j = json::parse(line.begin(), line.end(), nullptr, false);
  if (j.is_discarded() || !j.is_object()) throw std::invalid_argument("not a JSON object");
  const auto c = j.find("class");
  if (c == j.end() || !c->is_string() || c->get<std::string>() != cls)
    throw std::invalid_argument("not a " + std::string(cls) + " message");
  return j;
}

void read_settings(const json& j, codec::FilterSettings& s) {
  s.gyro_bandwidth_hz = j.at("gyro_bandwidth").get<double>();
  s.accel_bandwidth_hz = j.at("accel_bandwidth").get<double>();
  s.decimate = j.at("decimate").get<std::uint32_t>();
}

template <class Fn>
bool checked(std::string_view what, std::string& err, Fn&& fn) {
  try {
    fn();
    return true;
  } catch (const std::exception& e) {
    err = std::string(what) + ": " + e.what();
    return false;
  }
}

}  // namespace

std::string watch_command(const codec::WatchCommand& w) {
  json j{{"cmd", "watch"},
         {"format", w.format == codec::StreamFormat::Binary ? "binary" : "json"},
         {"decimate", w.decimate},
         {"raw", w.raw}};
  return j.dump();
}

std::string set_command(const codec::SetCommand& s) {
  json j{{"cmd", "set"}};
  if (s.gyro_bandwidth_hz) j["gyro_bandwidth"] = *s.gyro_bandwidth_hz;
  if (s.accel_bandwidth_hz) j["accel_bandwidth"] = *s.accel_bandwidth_hz;
  if (s.decimate) j["decimate"] = *s.decimate;
  return j.dump();
}

bool parse_version(std::string_view line, VersionReply& out, std::string& err) {
  return checked("bad VERSION message", err, [&] {
    const json j = object_of_class(line, "VERSION");
    VersionReply v;
    v.proto_major = j.at("proto_major").get<int>();
    v.proto_minor = j.value("proto_minor", 0);
    v.info.release = j.value("release", std::string());
    v.info.rate_hz = j.value("rate", 0.0);
    v.info.sensors = j.value("sensors", 0);
    v.info.magnetometers = j.value("magnetometers", 0u);  // protocol 1.4; older daemons have none
    out = std::move(v);
  });
}

bool parse_status(std::string_view line, codec::StatusReport& out, std::string& err) {
  return checked("bad STATUS message", err, [&] {
    const json j = object_of_class(line, "STATUS");
    codec::StatusReport r;
    r.rate_hz = j.at("rate").get<double>();
    r.samples = j.at("samples").get<std::uint64_t>();
    r.overruns = j.at("overruns").get<std::uint64_t>();
    const json& jit = j.at("jitter_ns");
    r.jitter_p50_ns = jit.at("p50").get<std::int64_t>();
    r.jitter_p99_ns = jit.at("p99").get<std::int64_t>();
    r.jitter_max_ns = jit.at("max").get<std::int64_t>();
    if (auto lat = j.find("latency_ns"); lat != j.end()) {  // protocol 1.1: a 1.0 daemon lacks it
      r.latency_p50_ns = lat->at("p50").get<std::int64_t>();
      r.latency_p99_ns = lat->at("p99").get<std::int64_t>();
      r.latency_max_ns = lat->at("max").get<std::int64_t>();
    } else {
      r.latency_known = false;
    }
    if (auto rec = j.find("recent"); rec != j.end()) {  // protocol 1.2
      auto pct = [](const json& p) {
        codec::Percentiles out;
        out.count = p.at("count").get<std::uint64_t>();
        out.p50_ns = p.at("p50").get<std::int64_t>();
        out.p99_ns = p.at("p99").get<std::int64_t>();
        out.max_ns = p.at("max").get<std::int64_t>();
        out.seconds = p.at("seconds").get<double>();
        return out;
      };
      r.recent_jitter = pct(rec->at("jitter_ns"));
      r.recent_latency = pct(rec->at("latency_ns"));
    } else {
      r.recent_known = false;
    }
    r.clients = j.at("clients").get<std::uint32_t>();
    r.dropped = j.at("dropped").get<std::uint64_t>();
    r.uptime_s = j.value("uptime_s", 0.0);
    read_settings(j, r.settings);
    r.backend = j.at("backend").get<std::string>();
    if (const auto l = j.find("link"); l != j.end())
      for (const auto& [name, value] : l->items()) r.link[name] = value.get<std::uint64_t>();
    if (const auto d = j.find("dds"); d != j.end())
      for (const auto& [name, value] : d->items()) r.dds[name] = value.get<std::uint64_t>();
    for (const json& e : j.at("sensors")) {
      codec::SensorStatus s;
      s.index = e.at("index").get<int>();
      s.model = e.at("model").get<std::string>();
      s.in_use = e.at("in_use").get<bool>();
      for (const auto& [name, value] : e.at("counters").items()) s.counters[name] = value.get<std::uint64_t>();
      if (const auto h = e.find("health"); h != e.end()) {
        s.health = h->value("state", std::string("unknown"));
        s.reason = h->value("reason", std::string("none"));
        if (const auto c = h->find("counters"); c != h->end())
          for (const auto& [name, value] : c->items()) s.health_counters[name] = value.get<std::uint64_t>();
      } else {
        s.health_known = false;
      }
      r.sensors.push_back(std::move(s));
    }
    out = std::move(r);
  });
}

bool parse_set_reply(std::string_view line, codec::FilterSettings& out, std::string& err) {
  return checked("bad SET message", err, [&] { read_settings(object_of_class(line, "SET"), out); });
}

bool parse_dropped(std::string_view line, std::uint64_t& count) {
  std::string err;
  return checked("", err, [&] { count = object_of_class(line, "DROPPED").at("count").get<std::uint64_t>(); });
}

std::string error_message(std::string_view line) {
  std::string message, err;
  checked("", err, [&] {
    message = object_of_class(line, "ERROR").value("message", std::string("(no message)"));
  });
  return message;
}

}  // namespace imufuse::tools
