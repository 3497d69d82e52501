// One fused sample as the wire formats carry it, each encoding made at most
// once however many clients want it: at 1 kHz and 64 JSON clients, encoding
// per client was 64 identical number-to-text conversions per sample.
#pragma once

#include <array>
#include <string>

#include "acquisition_loop.hpp"
#include "protocol_codec.hpp"

namespace imufuse::daemon {

class SampleEncodings {
 public:
  explicit SampleEncodings(const OutputSample& sample) : sample_(sample) {}

  // The bytes a client watching in `format` (with `raw` samples or not) gets.
  const std::string& get(codec::StreamFormat format, bool raw);

 private:
  const OutputSample& sample_;
  std::array<std::string, 4> bytes_;  // [binary?][raw?]; empty = not made yet
};

}  // namespace imufuse::daemon
