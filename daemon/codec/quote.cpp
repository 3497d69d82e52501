#include "quote.hpp"

namespace imufuse::codec {
namespace {

// Appends the escaped form of the first `max_bytes` bytes; true when cut.
bool append_escaped(std::string_view bytes, std::size_t max_bytes, std::string& out) {
  static constexpr char kHex[] = "0123456789abcdef";
  const bool cut = bytes.size() > max_bytes;
  if (cut) bytes = bytes.substr(0, max_bytes);
  for (const char ch : bytes) {
    const auto c = static_cast<unsigned char>(ch);
    if (c == '\\') {
      out += "\\\\";
    } else if (c >= 0x20 && c < 0x7f) {
      out.push_back(ch);
    } else {
      // Every byte outside printable ASCII, UTF-8 included: telling the C1
      // controls apart from text would need a UTF-8 decoder, and an error
      // message loses nothing by showing an accented letter as two bytes.
      out += "\\x";
      out.push_back(kHex[c >> 4]);
      out.push_back(kHex[c & 0xf]);
    }
  }
  if (cut) out += "...";
  return cut;
}

}  // namespace

std::string escaped(std::string_view bytes, std::size_t max_bytes) {
  std::string out;
  append_escaped(bytes, max_bytes, out);
  return out;
}

std::string quote(std::string_view bytes, std::size_t max_bytes) {
  std::string out = "'";
  const bool cut = append_escaped(bytes, max_bytes, out);
  out += "'";
  if (cut) out += " (" + std::to_string(bytes.size()) + " bytes)";
  return out;
}

}  // namespace imufuse::codec
