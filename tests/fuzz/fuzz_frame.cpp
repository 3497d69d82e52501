// What a client library reads from a binary stream: the frame splitter and
// decoder of imufuse/protocol.h's format on arbitrary bytes, fed in two
// pieces. Frames either decode or report an error; nothing reads outside the
// buffer.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "protocol_codec.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  (void)imufuse::codec::decode_frame(bytes);
  const std::size_t cut = size ? data[0] % (size + 1) : 0;
  imufuse::codec::FrameSplitter frames;
  for (const std::string_view piece : {bytes.substr(0, cut), bytes.substr(cut)}) {
    frames.feed(piece);
    std::string_view msg;
    for (;;) {
      const auto st = frames.next(msg);
      if (st == imufuse::codec::FrameSplitter::Status::Frame) {
        (void)imufuse::codec::decode_frame(msg);
      } else if (st == imufuse::codec::FrameSplitter::Status::Line) {
        (void)imufuse::codec::message_class(msg);
      } else {
        break;
      }
    }
  }
  return 0;
}
