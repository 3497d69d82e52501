// The binary frames of the protocol (docs/protocol.md, "Binary mode"): the
// layout, the CRC, round trips, corruption, and the splitter that takes
// lines and frames mixed.
#include <gtest/gtest.h>

#include <boost/crc.hpp>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "protocol_codec.hpp"
#include "protocol_samples.hpp"

using namespace imufuse::codec;
using imufuse::codec::test::expect_same;
using imufuse::codec::test::make_fused;
using imufuse::codec::test::make_raw;
using imufuse::fusion::ArraySample;
using imufuse::fusion::FusedSample;
using imufuse::fusion::kNaN;
using nlohmann::json;

namespace {

void set_crc(std::string& frame) {
  const std::uint32_t crc = imufuse_crc32(frame.data(), frame.size() - 4);
  std::memcpy(frame.data() + frame.size() - 4, &crc, 4);
}

}  // namespace

TEST(ProtocolFrame, Crc32CheckValueFromCAndBoost) {
  EXPECT_EQ(imufuse_crc32("123456789", 9), 0xCBF43926u);
  boost::crc_32_type crc;
  crc.process_bytes("123456789", 9);
  EXPECT_EQ(crc.checksum(), 0xCBF43926u);
  EXPECT_EQ(imufuse_crc32("", 0), 0u);
}

TEST(ProtocolFrame, LayoutMatchesTheDocumentedOffsets) {
  EXPECT_EQ(offsetof(imufuse_header, version), 4u);
  EXPECT_EQ(offsetof(imufuse_header, type), 5u);
  EXPECT_EQ(offsetof(imufuse_header, length), 6u);
  EXPECT_EQ(offsetof(imufuse_imu_frame, seq), 8u);
  EXPECT_EQ(offsetof(imufuse_imu_frame, t_ns), 16u);
  EXPECT_EQ(offsetof(imufuse_imu_frame, gyro), 24u);
  EXPECT_EQ(offsetof(imufuse_imu_frame, accel), 48u);
  EXPECT_EQ(offsetof(imufuse_imu_frame, temp), 72u);
  EXPECT_EQ(offsetof(imufuse_imu_frame, used), 80u);
  EXPECT_EQ(offsetof(imufuse_imu_frame, crc32), 84u);
  EXPECT_EQ(offsetof(imufuse_raw_head, n_sensors), 24u);
  EXPECT_EQ(offsetof(imufuse_raw_sensor, valid), 1u);
  EXPECT_EQ(offsetof(imufuse_raw_sensor, gyro), 2u);
  EXPECT_EQ(offsetof(imufuse_raw_sensor, accel), 26u);
  EXPECT_EQ(offsetof(imufuse_raw_sensor, temp), 50u);
  EXPECT_EQ(IMUFUSE_RAW_FRAME_SIZE(4), 261u);
  const unsigned char magic[4] = {'I', 'M', 'U', 'F'};
  EXPECT_EQ(imufuse_le32(magic), IMUFUSE_MAGIC);
}

TEST(ProtocolFrame, ImuRoundTripAndEveryCorruptByteIsCaught) {
  FusedSample s = make_fused();
  s.valid = 0x3f & ~0x02;  // gyro y missing: NaN on the wire
  std::string frame;
  encode_frame_imu(s, frame);
  ASSERT_EQ(frame.size(), IMUFUSE_IMU_FRAME_SIZE);
  EXPECT_EQ(frame.substr(0, 4), "IMUF");
  ASSERT_EQ(imufuse_frame_check(frame.data(), frame.size()), IMUFUSE_FRAME_OK);

  const Frame f = decode_frame(frame);
  ASSERT_TRUE(std::holds_alternative<ImuFrame>(f));
  const auto& d = std::get<ImuFrame>(f).sample;
  EXPECT_EQ(d.seq, s.seq);
  EXPECT_EQ(d.t_ns, s.t_ns);
  EXPECT_EQ(d.used, s.used);
  EXPECT_EQ(d.valid, s.valid);
  for (int c = 0; c < 6; ++c) expect_same(((s.valid >> c) & 1) ? s.channel(c) : kNaN, d.channel(c));
  EXPECT_EQ(d.temp, s.temp);

  for (std::size_t i = 0; i < frame.size(); ++i) {
    std::string bad = frame;
    bad[i] = static_cast<char>(bad[i] ^ 0x10);
    const int want = i < 4    ? IMUFUSE_ERR_MAGIC
                     : i == 4 ? IMUFUSE_ERR_VERSION
                     : i == 7 ? IMUFUSE_ERR_SHORT  // length 88 -> 4184
                              : IMUFUSE_ERR_CRC;
    EXPECT_EQ(imufuse_frame_check(bad.data(), bad.size()), want) << i;
    EXPECT_TRUE(std::holds_alternative<FrameError>(decode_frame(bad))) << i;
  }
  EXPECT_EQ(imufuse_frame_check(frame.data(), 7), IMUFUSE_ERR_SHORT);
  EXPECT_EQ(imufuse_frame_check(frame.data(), 87), IMUFUSE_ERR_SHORT);
  EXPECT_EQ(std::get<FrameError>(decode_frame(frame.substr(0, 87))).message, "frame too short");
}

TEST(ProtocolFrame, LengthMustFitTheType) {
  std::string frame;
  encode_frame_imu(make_fused(), frame);
  frame += "pad!";
  frame[6] = 92;  // claims 92 bytes: well formed, CRC right, but not an IMU frame's size
  set_crc(frame);
  EXPECT_EQ(imufuse_frame_check(frame.data(), frame.size()), IMUFUSE_ERR_LENGTH);
  frame[6] = 11;  // shorter than header + CRC
  EXPECT_EQ(imufuse_frame_check(frame.data(), frame.size()), IMUFUSE_ERR_LENGTH);

  std::string raw;
  encode_frame_raw(1, make_raw(), raw);
  raw[24] = 9;  // more sensors than the protocol allows
  set_crc(raw);
  EXPECT_EQ(imufuse_frame_check(raw.data(), raw.size()), IMUFUSE_ERR_LENGTH);
}

TEST(ProtocolFrame, OtherMajorVersionAndUnknownType) {
  std::string frame;
  encode_frame_imu(make_fused(), frame);
  frame[4] = 2;
  set_crc(frame);
  EXPECT_EQ(imufuse_frame_check(frame.data(), frame.size()), IMUFUSE_ERR_VERSION);
  frame[4] = 1;
  frame[5] = 42;
  set_crc(frame);
  EXPECT_EQ(imufuse_frame_check(frame.data(), frame.size()), IMUFUSE_FRAME_OK);
  const Frame f = decode_frame(frame);
  ASSERT_TRUE(std::holds_alternative<UnknownFrame>(f));
  EXPECT_EQ(std::get<UnknownFrame>(f).type, 42);
}

TEST(ProtocolFrame, RawRoundTrip) {
  const ArraySample raw = make_raw();
  std::string frame;
  encode_frame_raw(99, raw, frame);
  ASSERT_EQ(frame.size(), IMUFUSE_RAW_FRAME_SIZE(3));
  ASSERT_EQ(imufuse_frame_check(frame.data(), frame.size()), IMUFUSE_FRAME_OK);
  const Frame f = decode_frame(frame);
  ASSERT_TRUE(std::holds_alternative<RawFrame>(f));
  const auto& d = std::get<RawFrame>(f);
  EXPECT_EQ(d.seq, 99u);
  EXPECT_EQ(d.sample.t_ns, raw.t_ns);
  ASSERT_EQ(d.sample.n_sensors, 3);
  for (int i = 0; i < 3; ++i) {
    const auto& want = raw.sensor[i];
    const auto& got = d.sample.sensor[i];
    EXPECT_EQ(got.valid, want.valid);
    EXPECT_EQ(got.temp_valid, want.temp_valid);
    expect_same(want.temp_valid ? want.temp : kNaN, got.temp);
    for (int c = 0; c < 6; ++c) expect_same(want.has(c) ? want.channel(c) : kNaN, got.channel(c));
  }
  for (std::size_t i = 8; i < frame.size(); ++i) {
    std::string bad = frame;
    bad[i] = static_cast<char>(bad[i] ^ 1);
    EXPECT_EQ(imufuse_frame_check(bad.data(), bad.size()), IMUFUSE_ERR_CRC) << i;
  }
  ArraySample none;
  frame.clear();
  encode_frame_raw(0, none, frame);
  EXPECT_EQ(frame.size(), IMUFUSE_RAW_FRAME_SIZE(0));
  EXPECT_TRUE(std::holds_alternative<RawFrame>(decode_frame(frame)));
}

TEST(ProtocolFrame, MagnetometerFrameHasOnlyTheSensorsThatMeasured) {
  ArraySample raw = make_raw();
  std::string frame;
  EXPECT_FALSE(encode_frame_mag(7, raw, frame)) << "no sensor measured: no frame";
  EXPECT_TRUE(frame.empty());
  raw.sensor[0].mag_valid = true;
  raw.sensor[0].mag = {2.5e-5, -1e-6, 4.2e-5};
  raw.sensor[2].mag_valid = true;
  raw.sensor[2].mag = {-3e-5, 0, 1e-7};
  ASSERT_TRUE(encode_frame_mag(7, raw, frame));
  ASSERT_EQ(frame.size(), IMUFUSE_MAG_FRAME_SIZE(2));
  ASSERT_EQ(imufuse_frame_check(frame.data(), frame.size()), IMUFUSE_FRAME_OK);
  EXPECT_EQ(static_cast<std::uint8_t>(frame[5]), IMUFUSE_FRAME_MAG);
  const Frame f = decode_frame(frame);
  ASSERT_TRUE(std::holds_alternative<MagFrame>(f));
  const auto& m = std::get<MagFrame>(f);
  EXPECT_EQ(m.seq, 7u);
  EXPECT_EQ(m.sample.t_ns, raw.t_ns);
  EXPECT_EQ(m.sample.n_sensors, 3);
  for (int i : {0, 2}) {
    EXPECT_TRUE(m.sample.sensor[i].mag_valid);
    for (int a = 0; a < 3; ++a) EXPECT_EQ(m.sample.sensor[i].mag[a], raw.sensor[i].mag[a]) << i;
  }
  EXPECT_FALSE(m.sample.sensor[1].mag_valid);
  // A count that does not match the length is refused, CRC or not.
  frame[24] = 3;
  set_crc(frame);
  EXPECT_EQ(imufuse_frame_check(frame.data(), frame.size()), IMUFUSE_ERR_LENGTH);
  frame[24] = 9;
  set_crc(frame);
  EXPECT_EQ(imufuse_frame_check(frame.data(), frame.size()), IMUFUSE_ERR_LENGTH);
}

TEST(ProtocolFrame, JsonFrameCarriesOneMessage) {
  std::string msg, frame;
  encode_dropped(4, msg);
  ASSERT_TRUE(encode_frame_json(msg, frame));
  EXPECT_EQ(frame.size(), IMUFUSE_JSON_FRAME_SIZE(msg.size() - 1));
  const Frame f = decode_frame(frame);
  ASSERT_TRUE(std::holds_alternative<JsonFrame>(f));
  EXPECT_EQ(std::get<JsonFrame>(f).message + "\n", msg);

  std::string huge(IMUFUSE_MAX_FRAME, 'x');
  frame.clear();
  EXPECT_FALSE(encode_frame_json(huge, frame));
  EXPECT_TRUE(frame.empty());
  huge.resize(IMUFUSE_MAX_FRAME - 12);
  EXPECT_TRUE(encode_frame_json(huge, frame));
  EXPECT_EQ(imufuse_frame_check(frame.data(), frame.size()), IMUFUSE_FRAME_OK);
}

// ---------------------------------------------------------------- FrameSplitter

TEST(ProtocolFrameSplitter, MixedLinesAndFramesAcrossEveryChunkSize) {
  std::string stream, version;
  encode_version({"0.1.0", 200, 4}, version);
  stream += version;
  encode_frame_json("{\"class\":\"WATCH\",\"enable\":true}\n", stream);
  FusedSample s = make_fused();
  for (int k = 0; k < 3; ++k) {
    s.seq = 1000 + k;
    encode_frame_imu(s, stream);
    encode_frame_raw(s.seq, make_raw(), stream);
  }
  encode_unwatch_ack(stream);

  for (std::size_t chunk = 1; chunk <= 97; chunk += 3) {
    FrameSplitter fs;
    std::vector<std::string> kinds;
    std::uint64_t next_seq = 1000;
    for (std::size_t i = 0; i < stream.size(); i += chunk) {
      fs.feed(std::string_view(stream).substr(i, chunk));
      std::string_view m;
      for (FrameSplitter::Status st; (st = fs.next(m)) != FrameSplitter::Status::Incomplete;) {
        ASSERT_NE(st, FrameSplitter::Status::Error) << fs.error();
        if (st == FrameSplitter::Status::Line) {
          kinds.push_back(message_class(m));
          continue;
        }
        const Frame f = decode_frame(m);
        if (const auto* imu = std::get_if<ImuFrame>(&f)) {
          EXPECT_EQ(imu->sample.seq, next_seq);
          kinds.push_back("imu");
        } else if (const auto* raw = std::get_if<RawFrame>(&f)) {
          EXPECT_EQ(raw->seq, next_seq++);
          kinds.push_back("raw");
        } else if (const auto* j = std::get_if<JsonFrame>(&f)) {
          kinds.push_back("frame:" + message_class(j->message));
        } else {
          ADD_FAILURE() << "chunk " << chunk << ": " << std::get<FrameError>(f).message;
        }
      }
    }
    const std::vector<std::string> want = {"VERSION", "frame:WATCH", "imu", "raw", "imu",
                                           "raw",     "imu",         "raw", "WATCH"};
    EXPECT_EQ(kinds, want) << "chunk " << chunk;
  }
}

TEST(ProtocolFrameSplitter, LostSyncIsFinal) {
  FrameSplitter fs;
  std::string_view m;
  fs.feed("IMUX1234");
  EXPECT_EQ(fs.next(m), FrameSplitter::Status::Error);
  EXPECT_NE(fs.error().find("magic"), std::string::npos);
  fs.feed("{\"class\":\"ERROR\"}\n");
  EXPECT_EQ(fs.next(m), FrameSplitter::Status::Error);

  FrameSplitter tiny;
  std::string frame;
  encode_frame_imu(make_fused(), frame);
  frame[6] = 4;
  frame[7] = 0;
  tiny.feed(frame);
  EXPECT_EQ(tiny.next(m), FrameSplitter::Status::Error);

  FrameSplitter long_line;
  long_line.feed(std::string(kMaxServerLine + 1, '{'));
  EXPECT_EQ(long_line.next(m), FrameSplitter::Status::Error);
}
