/*
 * imufused socket protocol v1: the binary frames, for C (C99 and later) and C++.
 *
 * This header is installed with the package so that a client needs nothing but
 * it to read the binary stream. docs/protocol.md is the full description of the
 * protocol (commands, JSON messages, flow control); this file is the contract for
 * the bytes of a frame.
 *
 * Every multi-byte field is little-endian. The structs below are packed so that
 * they can be laid over a received buffer on a little-endian host; on a
 * big-endian host read the fields with imufuse_le16/32/64 instead.
 * imufuse_crc32 and imufuse_frame_check read bytes one by one, so they work on
 * any host and on any alignment of the buffer.
 */
#ifndef IMUFUSE_PROTOCOL_H
#define IMUFUSE_PROTOCOL_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* A major bump is an incompatible change; a minor bump only adds (new JSON keys,
 * new commands, new frame types). The layout of an existing frame type never
 * changes within a major version. */
#define IMUFUSE_PROTO_MAJOR 1
#define IMUFUSE_PROTO_MINOR 6

#define IMUFUSE_DEFAULT_SOCKET "/run/imufuse/imufused.sock"

/* Client -> server lines longer than this (without the newline) end the connection. */
#define IMUFUSE_MAX_LINE 4096

/* "IMUF" when the four bytes are read in memory order: 0x49 0x4D 0x55 0x46.
 * The first byte, 'I', also tells a frame apart from a JSON line ('{'). */
#define IMUFUSE_MAGIC 0x46554D49u

#define IMUFUSE_FRAME_IMU 1  /* one fused sample */
#define IMUFUSE_FRAME_JSON 2 /* a JSON message (status, error, ...) while in binary mode */
#define IMUFUSE_FRAME_RAW 3  /* every sensor's calibrated sample, same seq as its IMU frame */
#define IMUFUSE_FRAME_MAG 4  /* the magnetometers that measured at this sample (protocol 1.6) */

#define IMUFUSE_MAX_SENSORS 8

/* Bit c of a channel mask: 0..2 = gyro x, y, z; 3..5 = accel x, y, z. */
#define IMUFUSE_CHANNELS_ALL 0x3Fu

#if defined(__cplusplus)
#define IMUFUSE_STATIC_ASSERT(cond, name) static_assert(cond, #name)
#elif defined(__STDC_VERSION__) && __STDC_VERSION__ >= 201112L
#define IMUFUSE_STATIC_ASSERT(cond, name) _Static_assert(cond, #name)
#else
/* C99 has no static assertion; a negative array size is the portable stand-in. */
#define IMUFUSE_STATIC_ASSERT(cond, name) typedef char imufuse_assert_##name[(cond) ? 1 : -1]
#endif

#pragma pack(push, 1)

/* Starts every frame. */
struct imufuse_header {
  uint32_t magic;   /* IMUFUSE_MAGIC */
  uint8_t version;  /* IMUFUSE_PROTO_MAJOR */
  uint8_t type;     /* IMUFUSE_FRAME_* */
  uint16_t length;  /* bytes in the whole frame, header and CRC included */
};

/* Type 1, 88 bytes. A fused channel with no output this sample is NaN. */
struct imufuse_imu_frame {
  struct imufuse_header header; /* offset 0 */
  uint64_t seq;                 /* offset 8: sample number, +1 per fused sample */
  int64_t t_ns;                 /* offset 16: CLOCK_MONOTONIC time of the sample, ns */
  double gyro[3];               /* offset 24: angular rate x, y, z, rad/s */
  double accel[3];              /* offset 48: specific force x, y, z, m/s^2 */
  double temp;                  /* offset 72: degC, NaN when no sensor reports it */
  uint32_t used;                /* offset 80: bit i set when sensor i contributed */
  uint32_t crc32;               /* offset 84: imufuse_crc32 of bytes 0..83 */
};

/* Type 3 starts with this 25-byte head, then n_sensors imufuse_raw_sensor
 * records, then a uint32 CRC of every byte before it:
 * length = IMUFUSE_RAW_FRAME_SIZE(n_sensors). */
struct imufuse_raw_head {
  struct imufuse_header header; /* offset 0 */
  uint64_t seq;                 /* offset 8: the seq of the fused sample it belongs to */
  int64_t t_ns;                 /* offset 16: CLOCK_MONOTONIC time of the sample, ns */
  uint8_t n_sensors;            /* offset 24: records that follow, <= IMUFUSE_MAX_SENSORS */
};

/* 58 bytes, calibrated (body frame, SI units). A channel whose valid bit is
 * clear carries no measurement and is NaN. */
struct imufuse_raw_sensor {
  uint8_t index;   /* +0: sensor number, bit position in `used` */
  uint8_t valid;   /* +1: channel mask, bit c = channel c (see above) */
  double gyro[3];  /* +2: rad/s */
  double accel[3]; /* +26: m/s^2 */
  double temp;     /* +50: degC, NaN when not read */
};

/* Type 4 has type 3's head (its n_sensors counting the records here), then
 * n_sensors imufuse_mag_sensor records, then the CRC:
 * length = IMUFUSE_MAG_FRAME_SIZE(n_sensors). It is sent with raw on, after
 * a sample's type 1 frame and before its type 3, only when at least one
 * sensor's magnetometer gave a new measurement (an AK8975 measures at up to
 * 100 Hz: at 200 Hz, every other sample). */
struct imufuse_mag_sensor {
  uint8_t index;   /* +0: sensor number, bit position in `used` */
  double field[3]; /* +1: the magnetic field, tesla, array frame */
};

#pragma pack(pop)

#define IMUFUSE_HEADER_SIZE 8u
#define IMUFUSE_CRC_SIZE 4u
#define IMUFUSE_IMU_FRAME_SIZE 88u
#define IMUFUSE_RAW_HEAD_SIZE 25u
#define IMUFUSE_RAW_SENSOR_SIZE 58u
#define IMUFUSE_RAW_FRAME_SIZE(n) (IMUFUSE_RAW_HEAD_SIZE + (n) * IMUFUSE_RAW_SENSOR_SIZE + IMUFUSE_CRC_SIZE)
#define IMUFUSE_MAG_SENSOR_SIZE 25u
#define IMUFUSE_MAG_FRAME_SIZE(n) (IMUFUSE_RAW_HEAD_SIZE + (n) * IMUFUSE_MAG_SENSOR_SIZE + IMUFUSE_CRC_SIZE)
/* A JSON frame is the header, the message bytes without a newline, the CRC. */
#define IMUFUSE_JSON_FRAME_SIZE(n) (IMUFUSE_HEADER_SIZE + (n) + IMUFUSE_CRC_SIZE)
#define IMUFUSE_MAX_FRAME 65535u

IMUFUSE_STATIC_ASSERT(sizeof(double) == 8, double_is_binary64);
IMUFUSE_STATIC_ASSERT(sizeof(struct imufuse_header) == IMUFUSE_HEADER_SIZE, header_size);
IMUFUSE_STATIC_ASSERT(sizeof(struct imufuse_imu_frame) == IMUFUSE_IMU_FRAME_SIZE, imu_frame_size);
IMUFUSE_STATIC_ASSERT(sizeof(struct imufuse_raw_head) == IMUFUSE_RAW_HEAD_SIZE, raw_head_size);
IMUFUSE_STATIC_ASSERT(sizeof(struct imufuse_raw_sensor) == IMUFUSE_RAW_SENSOR_SIZE, raw_sensor_size);
IMUFUSE_STATIC_ASSERT(sizeof(struct imufuse_mag_sensor) == IMUFUSE_MAG_SENSOR_SIZE, mag_sensor_size);
IMUFUSE_STATIC_ASSERT(offsetof(struct imufuse_imu_frame, crc32) == IMUFUSE_IMU_FRAME_SIZE - 4, imu_crc_last);
IMUFUSE_STATIC_ASSERT(IMUFUSE_RAW_FRAME_SIZE(IMUFUSE_MAX_SENSORS) <= IMUFUSE_MAX_FRAME, raw_fits);

/* Return values of imufuse_frame_check. */
#define IMUFUSE_FRAME_OK 0
#define IMUFUSE_ERR_SHORT (-1)   /* fewer bytes than the header or its length say */
#define IMUFUSE_ERR_MAGIC (-2)   /* not a frame, or the stream lost sync */
#define IMUFUSE_ERR_VERSION (-3) /* another major version */
#define IMUFUSE_ERR_LENGTH (-4)  /* length impossible for the frame's type */
#define IMUFUSE_ERR_CRC (-5)     /* corrupted */

static inline uint16_t imufuse_le16(const void *p) {
  const unsigned char *b = (const unsigned char *)p;
  return (uint16_t)(b[0] | (b[1] << 8));
}

static inline uint32_t imufuse_le32(const void *p) {
  const unsigned char *b = (const unsigned char *)p;
  return (uint32_t)b[0] | ((uint32_t)b[1] << 8) | ((uint32_t)b[2] << 16) | ((uint32_t)b[3] << 24);
}

static inline uint64_t imufuse_le64(const void *p) {
  const unsigned char *b = (const unsigned char *)p;
  return (uint64_t)imufuse_le32(b) | ((uint64_t)imufuse_le32(b + 4) << 32);
}

/* CRC-32/ISO-HDLC (the zlib / Ethernet CRC): reflected polynomial 0xEDB88320,
 * initial value and final XOR 0xFFFFFFFF; "123456789" gives 0xCBF43926.
 * Bitwise rather than table-driven so the header stays small; a frame is at
 * most a few hundred bytes. */
static inline uint32_t imufuse_crc32(const void *data, size_t len) {
  const unsigned char *p = (const unsigned char *)data;
  uint32_t crc = 0xFFFFFFFFu;
  size_t i;
  int bit;
  for (i = 0; i < len; ++i) {
    crc ^= p[i];
    for (bit = 0; bit < 8; ++bit) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
  }
  return crc ^ 0xFFFFFFFFu;
}

/* The frame length from a header; call once IMUFUSE_HEADER_SIZE bytes are in. */
static inline size_t imufuse_frame_length(const void *header) {
  return imufuse_le16((const unsigned char *)header + 6);
}

/* Checks that buf starts with one whole, intact frame of this protocol version
 * (bytes after it are ignored). Returns IMUFUSE_FRAME_OK or an IMUFUSE_ERR_*.
 * The CRC is checked before the type-specific length, so a flipped bit past
 * the header reads as IMUFUSE_ERR_CRC. Unknown types pass: a client skips them
 * by their length, which is how minor versions add frame types. */
static inline int imufuse_frame_check(const void *buf, size_t len) {
  const unsigned char *p = (const unsigned char *)buf;
  size_t flen;
  if (len < IMUFUSE_HEADER_SIZE) return IMUFUSE_ERR_SHORT;
  if (imufuse_le32(p) != IMUFUSE_MAGIC) return IMUFUSE_ERR_MAGIC;
  if (p[4] != IMUFUSE_PROTO_MAJOR) return IMUFUSE_ERR_VERSION;
  flen = imufuse_frame_length(p);
  if (flen < IMUFUSE_HEADER_SIZE + IMUFUSE_CRC_SIZE) return IMUFUSE_ERR_LENGTH;
  if (len < flen) return IMUFUSE_ERR_SHORT;
  if (imufuse_crc32(p, flen - IMUFUSE_CRC_SIZE) != imufuse_le32(p + flen - IMUFUSE_CRC_SIZE))
    return IMUFUSE_ERR_CRC;
  if (p[5] == IMUFUSE_FRAME_IMU && flen != IMUFUSE_IMU_FRAME_SIZE) return IMUFUSE_ERR_LENGTH;
  if (p[5] == IMUFUSE_FRAME_RAW &&
      (flen < IMUFUSE_RAW_FRAME_SIZE(0) || p[24] > IMUFUSE_MAX_SENSORS ||
       flen != IMUFUSE_RAW_FRAME_SIZE((size_t)p[24])))
    return IMUFUSE_ERR_LENGTH;
  if (p[5] == IMUFUSE_FRAME_MAG &&
      (flen < IMUFUSE_MAG_FRAME_SIZE(0) || p[24] > IMUFUSE_MAX_SENSORS ||
       flen != IMUFUSE_MAG_FRAME_SIZE((size_t)p[24])))
    return IMUFUSE_ERR_LENGTH;
  return IMUFUSE_FRAME_OK;
}

static inline const char *imufuse_frame_strerror(int code) {
  switch (code) {
    case IMUFUSE_FRAME_OK: return "ok";
    case IMUFUSE_ERR_SHORT: return "frame too short";
    case IMUFUSE_ERR_MAGIC: return "bad frame magic";
    case IMUFUSE_ERR_VERSION: return "unsupported protocol major version";
    case IMUFUSE_ERR_LENGTH: return "bad frame length";
    case IMUFUSE_ERR_CRC: return "frame CRC mismatch";
    default: return "unknown frame error";
  }
}

#ifdef __cplusplus
}
#endif

#endif /* IMUFUSE_PROTOCOL_H */
