// The binary half of protocol v1: the frames of imufuse/protocol.h, written
// by the daemon, read back by clients, and the splitter that separates them
// from the JSON lines a binary stream still carries. Pure functions over
// bytes, like the JSON codec beside it (protocol_codec.cpp).
#include <boost/crc.hpp>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>

#include "protocol_codec.hpp"

namespace imufuse::codec {

// Frames are written by copying the packed structs, which is only the wire
// format on a little-endian host.
static_assert(std::endian::native == std::endian::little, "frames are encoded by memcpy");
static_assert(IMUFUSE_MAX_SENSORS == fusion::kMaxSensors);
static_assert(IMUFUSE_CHANNELS_ALL == fusion::kAllChannels);

using fusion::kAxes;

// ---------------------------------------------------------------- frames out

namespace {

std::uint32_t boost_crc32(const void* data, std::size_t n) {
  boost::crc_32_type crc;
  crc.process_bytes(data, n);
  return crc.checksum();
}

imufuse_header make_header(std::uint8_t type, std::size_t length) {
  return imufuse_header{IMUFUSE_MAGIC, IMUFUSE_PROTO_MAJOR, type, static_cast<std::uint16_t>(length)};
}

// Appends the CRC of everything from `start` on, closing the frame there.
void seal_frame(std::size_t start, std::string& out) {
  const std::uint32_t crc = boost_crc32(out.data() + start, out.size() - start);
  out.append(reinterpret_cast<const char*>(&crc), sizeof crc);
}

template <class T>
void append_pod(const T& v, std::string& out) {
  out.append(reinterpret_cast<const char*>(&v), sizeof v);
}

template <class T>
T read_pod(const char* p) {
  T v;
  std::memcpy(&v, p, sizeof v);
  return v;
}

double masked(double v, unsigned mask, int bit) { return (mask >> bit) & 1u ? v : fusion::kNaN; }

unsigned finite_mask(const fusion::Vec3& v) {
  unsigned m = 0;
  for (int a = 0; a < kAxes; ++a)
    if (!std::isnan(v[a])) m |= 1u << a;
  return m;
}

}  // namespace

void encode_frame_imu(const fusion::FusedSample& s, std::string& out) {
  imufuse_imu_frame f{};
  f.header = make_header(IMUFUSE_FRAME_IMU, IMUFUSE_IMU_FRAME_SIZE);
  f.seq = s.seq;
  f.t_ns = s.t_ns;
  for (int a = 0; a < kAxes; ++a) {
    f.gyro[a] = masked(s.gyro[a], s.valid, a);
    f.accel[a] = masked(s.accel[a], s.valid, kAxes + a);
  }
  f.temp = s.temp;
  f.used = s.used;
  const std::size_t start = out.size();
  out.append(reinterpret_cast<const char*>(&f), offsetof(imufuse_imu_frame, crc32));
  seal_frame(start, out);
}

namespace {

// The head types 3 and 4 share; returns where the frame starts in `out`.
std::size_t append_records_head(std::uint8_t type, std::size_t length, std::uint64_t seq,
                                const fusion::ArraySample& raw, int records, std::string& out) {
  imufuse_raw_head head{};
  head.header = make_header(type, length);
  head.seq = seq;
  head.t_ns = raw.t_ns;
  head.n_sensors = static_cast<std::uint8_t>(records);
  const std::size_t start = out.size();
  append_pod(head, out);
  return start;
}

}  // namespace

void encode_frame_raw(std::uint64_t seq, const fusion::ArraySample& raw, std::string& out) {
  const int n = std::clamp(raw.n_sensors, 0, fusion::kMaxSensors);
  const std::size_t start =
      append_records_head(IMUFUSE_FRAME_RAW, IMUFUSE_RAW_FRAME_SIZE(static_cast<std::size_t>(n)), seq, raw, n, out);
  for (int i = 0; i < n; ++i) {
    const auto& s = raw.sensor[i];
    imufuse_raw_sensor r{};
    r.index = static_cast<std::uint8_t>(i);
    r.valid = s.valid & fusion::kAllChannels;
    for (int a = 0; a < kAxes; ++a) {
      r.gyro[a] = masked(s.gyro[a], s.valid, a);
      r.accel[a] = masked(s.accel[a], s.valid, kAxes + a);
    }
    r.temp = s.temp_valid ? s.temp : fusion::kNaN;
    append_pod(r, out);
  }
  seal_frame(start, out);
}

bool encode_frame_mag(std::uint64_t seq, const fusion::ArraySample& raw, std::string& out) {
  const int n = std::clamp(raw.n_sensors, 0, fusion::kMaxSensors);
  int measured = 0;
  for (int i = 0; i < n; ++i) measured += raw.sensor[i].mag_valid ? 1 : 0;
  if (measured == 0) return false;
  const std::size_t start = append_records_head(
      IMUFUSE_FRAME_MAG, IMUFUSE_MAG_FRAME_SIZE(static_cast<std::size_t>(measured)), seq, raw, measured, out);
  for (int i = 0; i < n; ++i) {
    if (!raw.sensor[i].mag_valid) continue;
    imufuse_mag_sensor r{};
    r.index = static_cast<std::uint8_t>(i);
    for (int a = 0; a < kAxes; ++a) r.field[a] = raw.sensor[i].mag[a];
    append_pod(r, out);
  }
  seal_frame(start, out);
  return true;
}

bool encode_frame_json(std::string_view message, std::string& out) {
  if (!message.empty() && message.back() == '\n') message.remove_suffix(1);
  const std::size_t length = IMUFUSE_JSON_FRAME_SIZE(message.size());
  if (length > IMUFUSE_MAX_FRAME) return false;
  const std::size_t start = out.size();
  append_pod(make_header(IMUFUSE_FRAME_JSON, length), out);
  out += message;
  seal_frame(start, out);
  return true;
}

// ------------------------------------------------------------------ decoding

namespace {

// Types 3 and 4: the shared head, then n records of R, each given to `take`
// with the sensor it names. False when one names a sensor out of range.
template <class R, class Take>
bool read_records(const char* p, std::size_t record_size, std::uint64_t& seq, fusion::ArraySample& sample,
                  Take take) {
  const auto head = read_pod<imufuse_raw_head>(p);
  seq = head.seq;
  sample.t_ns = head.t_ns;
  for (int i = 0; i < head.n_sensors; ++i) {
    const auto r = read_pod<R>(p + IMUFUSE_RAW_HEAD_SIZE + static_cast<std::size_t>(i) * record_size);
    if (r.index >= fusion::kMaxSensors) return false;
    take(r, sample.sensor[r.index]);
    sample.n_sensors = std::max(sample.n_sensors, r.index + 1);
  }
  return true;
}

}  // namespace

Frame decode_frame(std::string_view bytes) {
  const int rc = imufuse_frame_check(bytes.data(), bytes.size());
  if (rc != IMUFUSE_FRAME_OK) return FrameError{rc, imufuse_frame_strerror(rc)};
  const char* p = bytes.data();
  const auto header = read_pod<imufuse_header>(p);
  switch (header.type) {
    case IMUFUSE_FRAME_IMU: {
      const auto f = read_pod<imufuse_imu_frame>(p);
      ImuFrame out;
      auto& s = out.sample;
      s.seq = f.seq;
      s.t_ns = f.t_ns;
      std::memcpy(s.gyro.data(), f.gyro, sizeof f.gyro);
      std::memcpy(s.accel.data(), f.accel, sizeof f.accel);
      s.temp = f.temp;
      s.used = f.used;
      s.valid = static_cast<std::uint8_t>(finite_mask(s.gyro) | finite_mask(s.accel) << kAxes);
      return out;
    }
    case IMUFUSE_FRAME_RAW: {
      RawFrame out;
      const bool ok = read_records<imufuse_raw_sensor>(p, IMUFUSE_RAW_SENSOR_SIZE, out.seq, out.sample,
                                                       [](const imufuse_raw_sensor& r, fusion::SensorSample& s) {
        std::memcpy(s.gyro.data(), r.gyro, sizeof r.gyro);
        std::memcpy(s.accel.data(), r.accel, sizeof r.accel);
        s.valid = r.valid & fusion::kAllChannels;
        s.temp = r.temp;
        s.temp_valid = !std::isnan(r.temp);
      });
      if (!ok) return FrameError{IMUFUSE_ERR_LENGTH, "raw frame sensor index out of range"};
      return out;
    }
    case IMUFUSE_FRAME_MAG: {
      MagFrame out;
      const bool ok = read_records<imufuse_mag_sensor>(p, IMUFUSE_MAG_SENSOR_SIZE, out.seq, out.sample,
                                                       [](const imufuse_mag_sensor& r, fusion::SensorSample& s) {
        std::memcpy(s.mag.data(), r.field, sizeof r.field);
        s.mag_valid = true;
      });
      if (!ok) return FrameError{IMUFUSE_ERR_LENGTH, "magnetometer frame sensor index out of range"};
      return out;
    }
    case IMUFUSE_FRAME_JSON:
      return JsonFrame{std::string(bytes.substr(IMUFUSE_HEADER_SIZE,
                                                header.length - IMUFUSE_HEADER_SIZE - IMUFUSE_CRC_SIZE))};
    default:
      return UnknownFrame{header.type};
  }
}

// ------------------------------------------------------------- FrameSplitter

void FrameSplitter::feed(std::string_view bytes) {
  if (!error_.empty()) return;
  buf_.erase(0, head_);
  head_ = 0;
  buf_.append(bytes);
}

FrameSplitter::Status FrameSplitter::fail(std::string why) {
  error_ = std::move(why);
  buf_ = std::string();
  head_ = 0;
  return Status::Error;
}

FrameSplitter::Status FrameSplitter::next(std::string_view& msg) {
  while (error_.empty()) {
    const std::string_view rest = std::string_view(buf_).substr(head_);
    if (rest.empty()) return Status::Incomplete;
    if (static_cast<unsigned char>(rest[0]) == (IMUFUSE_MAGIC & 0xFFu)) {
      if (rest.size() < IMUFUSE_HEADER_SIZE) return Status::Incomplete;
      if (imufuse_le32(rest.data()) != IMUFUSE_MAGIC) return fail("bad frame magic: stream out of sync");
      const std::size_t length = imufuse_frame_length(rest.data());
      if (length < IMUFUSE_HEADER_SIZE + IMUFUSE_CRC_SIZE) return fail("bad frame length");
      if (rest.size() < length) return Status::Incomplete;
      head_ += length;
      msg = rest.substr(0, length);
      return Status::Frame;
    }
    const std::size_t nl = rest.find('\n');
    if (nl == std::string_view::npos)
      return rest.size() > kMaxServerLine ? fail("server line too long") : Status::Incomplete;
    std::size_t len = nl;
    if (len > 0 && rest[len - 1] == '\r') --len;
    head_ += nl + 1;
    if (len == 0) continue;
    msg = rest.substr(0, len);
    return Status::Line;
  }
  return Status::Error;
}
}  // namespace imufuse::codec
