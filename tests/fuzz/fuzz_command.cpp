// What a client sends on the socket, as the session reads it: bytes split
// into lines (LineSplitter, with its 4096-byte limit), each line parsed as a
// command. parse_command must never throw and every line gets an answer; the
// input is fed in two pieces so that a line split across reads is covered.
#include <cstddef>
#include <cstdint>
#include <string_view>
#include <variant>

#include "protocol_codec.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  const std::size_t cut = size ? data[0] % (size + 1) : 0;
  imufuse::codec::LineSplitter lines;
  for (const std::string_view piece : {bytes.substr(0, cut), bytes.substr(cut)}) {
    lines.feed(piece);
    std::string_view line;
    for (;;) {
      const auto st = lines.next(line);
      if (st != imufuse::codec::LineSplitter::Status::Line) break;
      const auto cmd = imufuse::codec::parse_command(line);
      if (const auto* err = std::get_if<imufuse::codec::CommandError>(&cmd)) {
        if (err->message.empty()) __builtin_trap();  // an ERROR reply must say why
      }
    }
    if (lines.failed()) break;
  }
  return 0;
}
