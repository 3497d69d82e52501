#include "sample_encodings.hpp"

namespace imufuse::daemon {

const std::string& SampleEncodings::get(codec::StreamFormat format, bool raw) {
  const bool binary = format != codec::StreamFormat::Json;
  std::string& out = bytes_[(binary ? 2 : 0) + (raw ? 1 : 0)];
  if (!out.empty()) return out;  // no encoding is ever empty
  if (!binary) {
    codec::encode_sample_json(sample_.fused, raw ? &sample_.calibrated : nullptr, out);
  } else {
    codec::encode_frame_imu(sample_.fused, out);
    if (raw) {
      codec::encode_frame_mag(sample_.fused.seq, sample_.calibrated, out);
      codec::encode_frame_raw(sample_.fused.seq, sample_.calibrated, out);
    }
  }
  return out;
}

}  // namespace imufuse::daemon
