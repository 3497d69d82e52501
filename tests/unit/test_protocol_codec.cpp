#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "protocol_codec.hpp"
#include "protocol_samples.hpp"

using namespace imufuse::codec;
using imufuse::fusion::ArraySample;
using imufuse::fusion::FusedSample;
using imufuse::fusion::kNaN;
using nlohmann::json;
using imufuse::codec::test::expect_same;
using imufuse::codec::test::make_fused;
using imufuse::codec::test::make_raw;

namespace {

// Feeds `input` in chunks of `chunk` bytes and collects every line.
std::vector<std::string> split_lines(std::string_view input, std::size_t chunk, bool* overflow = nullptr) {
  LineSplitter s;
  std::vector<std::string> lines;
  for (std::size_t i = 0; i < input.size(); i += chunk) {
    s.feed(input.substr(i, chunk));
    std::string_view line;
    for (LineSplitter::Status st; (st = s.next(line)) != LineSplitter::Status::Incomplete;) {
      if (st == LineSplitter::Status::Overflow) {
        if (overflow) *overflow = true;
        return lines;
      }
      lines.emplace_back(line);
    }
  }
  return lines;
}

template <class T>
T expect_command(std::string_view line) {
  const Command c = parse_command(line);
  if (const auto* e = std::get_if<CommandError>(&c)) ADD_FAILURE() << line << ": " << e->message;
  EXPECT_TRUE(std::holds_alternative<T>(c)) << line;
  return std::holds_alternative<T>(c) ? std::get<T>(c) : T{};
}

void expect_error(std::string_view line, CommandErrorKind kind, std::string_view fragment) {
  const Command c = parse_command(line);
  const auto* e = std::get_if<CommandError>(&c);
  ASSERT_NE(e, nullptr) << line;
  EXPECT_EQ(static_cast<int>(e->kind), static_cast<int>(kind)) << line << ": " << e->message;
  EXPECT_NE(e->message.find(fragment), std::string::npos) << e->message;
  EXPECT_EQ(e->message.find('\n'), std::string::npos);
}

}  // namespace

// ---------------------------------------------------------------- lines

TEST(ProtocolLineSplitter, SameLinesForEveryChunkSize) {
  const std::string input = "{\"cmd\":\"status\"}\r\n\n{\"cmd\":\"get\"}\nno newline at the end";
  for (std::size_t chunk = 1; chunk <= input.size(); ++chunk) {
    const auto lines = split_lines(input, chunk);
    ASSERT_EQ(lines.size(), 2u) << "chunk " << chunk;
    EXPECT_EQ(lines[0], "{\"cmd\":\"status\"}");
    EXPECT_EQ(lines[1], "{\"cmd\":\"get\"}");
  }
}

TEST(ProtocolLineSplitter, OnlyTheCrBeforeLfIsDropped) {
  const auto lines = split_lines("a\rb\r\r\n", 3);
  ASSERT_EQ(lines.size(), 1u);
  EXPECT_EQ(lines[0], "a\rb\r");
}

TEST(ProtocolLineSplitter, ExactlyTheLimitIsALine) {
  const std::string max(kMaxCommandLine, 'x');
  for (std::size_t chunk : {1ul, 7ul, 4096ul, 5000ul}) {
    bool overflow = false;
    auto lines = split_lines(max + "\n" + max + "\r\nok\n", chunk, &overflow);
    EXPECT_FALSE(overflow) << chunk;
    ASSERT_EQ(lines.size(), 3u);
    EXPECT_EQ(lines[0], max);
    EXPECT_EQ(lines[1], max);
  }
}

TEST(ProtocolLineSplitter, OneOverTheLimitOverflowsOnceAfterEarlierLines) {
  const std::string over(kMaxCommandLine + 1, 'x');
  for (std::size_t chunk : {1ul, 100ul, 10000ul}) {
    bool overflow = false;
    auto lines = split_lines("first\n" + over + "\nafter\n", chunk, &overflow);
    EXPECT_TRUE(overflow);
    ASSERT_EQ(lines.size(), 1u);
    EXPECT_EQ(lines[0], "first");
  }
  // Reported before any newline arrives, exactly once, and the splitter stays dead.
  LineSplitter s;
  std::string_view line;
  s.feed(std::string(kMaxCommandLine, 'y'));
  EXPECT_EQ(s.next(line), LineSplitter::Status::Incomplete);
  s.feed("\r");  // may still be a CRLF
  EXPECT_EQ(s.next(line), LineSplitter::Status::Incomplete);
  s.feed("z");
  EXPECT_EQ(s.next(line), LineSplitter::Status::Overflow);
  EXPECT_TRUE(s.failed());
  s.feed("\n{\"cmd\":\"status\"}\n");
  EXPECT_EQ(s.next(line), LineSplitter::Status::Incomplete);
}

// ---------------------------------------------------------------- commands

TEST(ProtocolCommand, WatchDefaultsAndFields) {
  auto w = expect_command<WatchCommand>(R"({"cmd":"watch"})");
  EXPECT_EQ(w.format, StreamFormat::Json);
  EXPECT_EQ(w.decimate, 1u);
  EXPECT_FALSE(w.raw);
  w = expect_command<WatchCommand>(R"( {"cmd":"watch","format":"binary","decimate":10,"raw":true} )");
  EXPECT_EQ(w.format, StreamFormat::Binary);
  EXPECT_EQ(w.decimate, 10u);
  EXPECT_TRUE(w.raw);
  EXPECT_EQ(expect_command<WatchCommand>(R"({"cmd":"watch","decimate":100000})").decimate, 100000u);
}

TEST(ProtocolCommand, PlainCommands) {
  expect_command<UnwatchCommand>(R"({"cmd":"unwatch"})");
  expect_command<StatusCommand>(R"({"cmd":"status"})");
  expect_command<GetCommand>(R"({"cmd":"get"})");
  expect_command<VersionCommand>(R"({"cmd":"version"})");
}

TEST(ProtocolCommand, SetTakesAnySubset) {
  auto s = expect_command<SetCommand>(R"({"cmd":"set","gyro_bandwidth":12.5})");
  EXPECT_EQ(s.gyro_bandwidth_hz, 12.5);
  EXPECT_FALSE(s.accel_bandwidth_hz);
  EXPECT_FALSE(s.decimate);
  s = expect_command<SetCommand>(R"({"cmd":"set","accel_bandwidth":5,"decimate":2,"gyro_bandwidth":1e1})");
  EXPECT_EQ(s.accel_bandwidth_hz, 5.0);
  EXPECT_EQ(s.gyro_bandwidth_hz, 10.0);
  EXPECT_EQ(s.decimate, 2u);
}

TEST(ProtocolCommand, MalformedJson) {
  expect_error(R"({"cmd":"status")", CommandErrorKind::Malformed, "malformed JSON at byte");
  expect_error("{cmd:status}", CommandErrorKind::Malformed, "malformed JSON");
  expect_error("{\"cmd\":\"st\xff\"}", CommandErrorKind::Malformed, "malformed JSON");
  expect_error(R"({"cmd":"status"} {"cmd":"get"})", CommandErrorKind::Malformed, "malformed JSON");
  expect_error("   ", CommandErrorKind::Malformed, "malformed JSON");
}

TEST(ProtocolCommand, NotAnObject) {
  expect_error(R"(["cmd","status"])", CommandErrorKind::NotObject, "object");
  expect_error("42", CommandErrorKind::NotObject, "object");
  expect_error(R"("status")", CommandErrorKind::NotObject, "object");
}

TEST(ProtocolCommand, MissingOrUnknownCmd) {
  expect_error("{}", CommandErrorKind::MissingCmd, "missing \"cmd\"");
  expect_error(R"({"format":"json"})", CommandErrorKind::MissingCmd, "cmd");
  expect_error(R"({"cmd":"reboot"})", CommandErrorKind::UnknownCmd, "unknown command \"reboot\"");
  expect_error(R"({"cmd":"WATCH"})", CommandErrorKind::UnknownCmd, "WATCH");
  expect_error(R"({"cmd":7})", CommandErrorKind::BadField, "\"cmd\" must be a string");
}

TEST(ProtocolCommand, WrongTypeOrOutOfRange) {
  using K = CommandErrorKind;
  expect_error(R"({"cmd":"watch","format":"csv"})", K::BadField, "watch: \"format\"");
  expect_error(R"({"cmd":"watch","format":1})", K::BadField, "\"format\"");
  expect_error(R"({"cmd":"watch","decimate":0})", K::BadField, "from 1 to 100000");
  expect_error(R"({"cmd":"watch","decimate":-3})", K::BadField, "decimate");
  expect_error(R"({"cmd":"watch","decimate":2.5})", K::BadField, "decimate");
  expect_error(R"({"cmd":"watch","decimate":2.0})", K::BadField, "decimate");
  expect_error(R"({"cmd":"watch","decimate":"2"})", K::BadField, "decimate");
  expect_error(R"({"cmd":"watch","decimate":100001})", K::BadField, "decimate");
  expect_error(R"({"cmd":"watch","raw":1})", K::BadField, "\"raw\" must be true or false");
  expect_error(R"({"cmd":"set","gyro_bandwidth":null})", K::BadField, "gyro_bandwidth");
  expect_error(R"({"cmd":"set","accel_bandwidth":"5"})", K::BadField, "accel_bandwidth");
  expect_error(R"({"cmd":"set","accel_bandwidth":true})", K::BadField, "accel_bandwidth");
  expect_error(R"({"cmd":"set","decimate":0})", K::BadField, "set: \"decimate\"");
  expect_error(R"({"cmd":"set"})", K::BadField, "nothing to set");
}

TEST(ProtocolCommand, ABandwidthIsANumberTheDaemonJudges) {
  // The range is fusion::bandwidth_error()'s, at the daemon's rate: the codec
  // passes any finite number on.
  const Command c = parse_command(R"({"cmd":"set","gyro_bandwidth":-1,"accel_bandwidth":1e-300})");
  const auto* set = std::get_if<SetCommand>(&c);
  ASSERT_NE(set, nullptr);
  EXPECT_EQ(*set->gyro_bandwidth_hz, -1);
  EXPECT_EQ(*set->accel_bandwidth_hz, 1e-300);
}

TEST(ProtocolCommand, UnknownFields) {
  using K = CommandErrorKind;
  expect_error(R"({"cmd":"watch","rate":5})", K::UnknownField, "watch: unknown field \"rate\"");
  expect_error(R"({"cmd":"set","bandwidth":5})", K::UnknownField, "\"bandwidth\"");
  expect_error(R"({"cmd":"status","verbose":true})", K::UnknownField, "status: unknown field");
  expect_error(R"({"cmd":"get","x":null})", K::UnknownField, "get");
}

// ---------------------------------------------------------------- JSON messages

TEST(ProtocolJson, SampleTextIsOneLineInTheDocumentedShape) {
  FusedSample s;
  s.seq = 7;
  s.t_ns = -5;
  s.gyro = {1, 0.5, -2};
  s.accel = {0, 0, 9.75};
  s.temp = kNaN;
  s.used = 5;
  s.valid = 0x3f & ~0x04;
  s.variance = {1e-8, 2.5e-8, 1e-8, 0.25, 0.5, 0.125};
  std::string out = "prefix";
  encode_sample_json(s, nullptr, out);
  EXPECT_EQ(out, "prefix{\"class\":\"IMU\",\"seq\":7,\"t_ns\":-5,\"gyro\":[1,0.5,null],"
                 "\"accel\":[0,0,9.75],\"temp\":null,\"used\":5,"
                 "\"var\":{\"gyro\":[1e-08,2.5e-08,null],\"accel\":[0.25,0.5,0.125]}}\n");
}

TEST(ProtocolJson, SampleRoundTripsExactlyWithRawAndMissingValues) {
  FusedSample s = make_fused();
  s.valid = 0x3f & ~0x20;  // accel z had no sensor
  s.variance = {1.0 / 3e7, 2.2e-9, 7e-9, 1.0 / 7, 3e-3, kNaN};
  const ArraySample raw = make_raw();
  std::string line;
  encode_sample_json(s, &raw, line);
  ASSERT_EQ(line.back(), '\n');
  EXPECT_EQ(line.find('\n'), line.size() - 1);
  EXPECT_EQ(message_class(line), "IMU");

  DecodedSample d;
  std::string err;
  ASSERT_TRUE(parse_sample_json(line, d, err)) << err;
  EXPECT_EQ(d.fused.seq, s.seq);
  EXPECT_EQ(d.fused.t_ns, s.t_ns);
  EXPECT_EQ(d.fused.used, s.used);
  EXPECT_EQ(d.fused.valid, s.valid);
  for (int a = 0; a < 3; ++a) EXPECT_EQ(d.fused.gyro[a], s.gyro[a]);
  EXPECT_EQ(d.fused.accel[0], s.accel[0]);
  EXPECT_EQ(d.fused.accel[1], s.accel[1]);
  EXPECT_TRUE(std::isnan(d.fused.accel[2]));
  EXPECT_EQ(d.fused.temp, s.temp);
  for (int c = 0; c < 5; ++c) EXPECT_EQ(d.fused.variance[c], s.variance[c]) << c;  // to the bit
  EXPECT_TRUE(std::isnan(d.fused.variance[5]));

  ASSERT_TRUE(d.raw.has_value());
  ASSERT_EQ(d.raw->n_sensors, 3);
  for (int i = 0; i < 3; ++i) {
    const auto& want = raw.sensor[i];
    const auto& got = d.raw->sensor[i];
    EXPECT_EQ(got.valid, want.valid) << i;
    EXPECT_EQ(got.temp_valid, want.temp_valid) << i;
    expect_same(want.temp_valid ? want.temp : kNaN, got.temp);
    for (int c = 0; c < 6; ++c) expect_same(want.has(c) ? want.channel(c) : kNaN, got.channel(c));
  }
  const json j = json::parse(line);
  EXPECT_TRUE(j["raw"][2]["temp"].is_null());
  EXPECT_EQ(j["raw"][1]["valid"], 0x2d);
  EXPECT_TRUE(j["raw"][1]["gyro"][1].is_null());
}

TEST(ProtocolJson, AMagnetometersFieldRoundTripsAndIsAbsentWithoutOne) {
  ArraySample raw = make_raw();
  raw.sensor[1].mag_valid = true;
  raw.sensor[1].mag = {1.9e-5, -4.125e-6, -4.2e-5};
  std::string line;
  encode_sample_json(make_fused(), &raw, line);
  const json j = json::parse(line);
  EXPECT_FALSE(j["raw"][0].contains("mag"));
  EXPECT_FALSE(j.contains("mag")) << "never part of the fused sample";
  DecodedSample d;
  std::string err;
  ASSERT_TRUE(parse_sample_json(line, d, err)) << err;
  EXPECT_FALSE(d.raw->sensor[0].mag_valid);
  ASSERT_TRUE(d.raw->sensor[1].mag_valid);
  for (int a = 0; a < 3; ++a) EXPECT_EQ(d.raw->sensor[1].mag[a], raw.sensor[1].mag[a]);
  // A field with a gap is not a field.
  std::string bad = line;
  bad.replace(bad.find("[1.9e-05"), 8, "[null");
  EXPECT_FALSE(parse_sample_json(bad, d, err));
  EXPECT_EQ(err, "bad \"mag\" in \"raw\" entry 1");
}

TEST(ProtocolJson, SampleParserRejectsOtherMessages) {
  DecodedSample d;
  std::string err;
  EXPECT_FALSE(parse_sample_json(R"({"class":"DROPPED","count":3})", d, err));
  EXPECT_FALSE(parse_sample_json(R"({"class":"IMU","seq":1})", d, err));
  EXPECT_FALSE(parse_sample_json(R"({"class":"IMU","seq":1,"t_ns":2,"gyro":[1,2],"accel":[1,2,3],"temp":null,"used":1})", d, err));
  EXPECT_FALSE(parse_sample_json("not json", d, err));
  EXPECT_FALSE(err.empty());
  EXPECT_EQ(message_class("[1]"), "");
}

TEST(ProtocolJson, ControlMessages) {
  std::string out;
  encode_version({"0.1.0", 200.0, 4}, out);
  encode_error("bad \"x\"\nline \xff", out);
  encode_dropped(123, out);
  encode_watch_ack({StreamFormat::Binary, 5, true}, out);
  encode_unwatch_ack(out);
  encode_set_ack({10.0, 20.5, 2}, out);

  std::vector<json> msgs;
  LineSplitter s;
  s.feed(out);
  std::string_view line;
  while (s.next(line) == LineSplitter::Status::Line) msgs.push_back(json::parse(line));
  ASSERT_EQ(msgs.size(), 6u);
  EXPECT_EQ(msgs[0], json::parse(R"({"class":"VERSION","proto_major":1,"proto_minor":6,"release":"0.1.0","rate":200.0,"sensors":4,"magnetometers":0})"));
  EXPECT_EQ(msgs[1]["class"], "ERROR");
  EXPECT_EQ(msgs[1]["message"].get<std::string>().substr(0, 12), "bad \"x\"\nline");
  EXPECT_EQ(msgs[2], json::parse(R"({"class":"DROPPED","count":123})"));
  EXPECT_EQ(msgs[3], json::parse(R"({"class":"WATCH","enable":true,"format":"binary","decimate":5,"raw":true})"));
  EXPECT_EQ(msgs[4], json::parse(R"({"class":"WATCH","enable":false})"));
  EXPECT_EQ(msgs[5], json::parse(R"({"class":"SET","gyro_bandwidth":10.0,"accel_bandwidth":20.5,"decimate":2})"));
  EXPECT_EQ(out.rfind("{\"class\":\"VERSION\",\"proto_major\":1,", 0), 0u);  // key order kept
}

TEST(ProtocolJson, Status) {
  StatusReport r;
  r.rate_hz = 199.98;
  r.samples = 1u << 20;
  r.overruns = 3;
  r.jitter_p50_ns = 1200;
  r.jitter_p99_ns = 45000;
  r.jitter_max_ns = 250000;
  r.latency_p50_ns = 61000;
  r.latency_p99_ns = 240000;
  r.latency_max_ns = 2100000;
  r.recent_jitter = {2000, 1100, 9000, 31000, 9.5};
  r.recent_latency = {1990, 60000, 150000, 420000, 9.5};
  r.clients = 2;
  r.dropped = 17;
  r.uptime_s = 5242.88;
  r.settings = {15.0, 30.0, 1};
  r.backend = "sim";
  SensorStatus s0, s1;
  s0.model = "mpu9150";
  s0.in_use = true;
  s0.counters = {{"nack", 0}, {"samples", 1048576}};
  s0.health_counters = {{"missing", 0}};
  s1.index = 1;
  s1.model = "mpu9150";
  s1.counters = {{"nack", 12}};
  s1.health = "excluded";
  s1.reason = "missing";
  s1.health_counters = {{"missing", 40}};
  r.sensors = {s0, s1};
  std::string out;
  encode_status(r, out);
  ASSERT_EQ(out.find('\n'), out.size() - 1);
  const json j = json::parse(out);
  EXPECT_EQ(j["class"], "STATUS");
  EXPECT_EQ(j["rate"], 199.98);
  EXPECT_EQ(j["samples"], 1u << 20);
  EXPECT_EQ(j["overruns"], 3);
  EXPECT_EQ(j["jitter_ns"], json::parse(R"({"p50":1200,"p99":45000,"max":250000})"));
  EXPECT_EQ(j["latency_ns"], json::parse(R"({"p50":61000,"p99":240000,"max":2100000})"));
  EXPECT_EQ(j["recent"], json::parse(R"({"jitter_ns":{"p50":1100,"p99":9000,"max":31000,"count":2000,"seconds":9.5},)"
                                     R"("latency_ns":{"p50":60000,"p99":150000,"max":420000,"count":1990,"seconds":9.5}})"));
  EXPECT_EQ(j["clients"], 2);
  EXPECT_EQ(j["dropped"], 17);
  EXPECT_EQ(j["uptime_s"], 5242.88);
  EXPECT_EQ(j["gyro_bandwidth"], 15.0);
  EXPECT_EQ(j["accel_bandwidth"], 30.0);
  EXPECT_EQ(j["decimate"], 1);
  EXPECT_EQ(j["backend"], "sim");
  ASSERT_EQ(j["sensors"].size(), 2u);
  EXPECT_EQ(j["sensors"][0], json::parse(R"({"index":0,"model":"mpu9150","in_use":true,"counters":{"nack":0,"samples":1048576},)"
                                         R"("health":{"state":"ok","reason":"none","counters":{"missing":0}}})"));
  EXPECT_EQ(j["sensors"][1]["health"], json::parse(R"({"state":"excluded","reason":"missing","counters":{"missing":40}})"));
  EXPECT_EQ(j["sensors"][1]["in_use"], false);
  EXPECT_EQ(j["sensors"][1]["counters"]["nack"], 12);
}

// ---------------------------------------------------------------- binary frames
