// Input bytes quoted inside an error message. A file or an option can hold
// anything, terminal control sequences included, and an error is printed
// straight to a terminal: so every message that repeats input goes through
// here, which keeps printable ASCII, writes every other byte as \xNN (and a
// backslash as \\), and cuts a long quote to its first bytes and its length.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

namespace imufuse::codec {

// Quotes longer than this many input bytes are cut.
inline constexpr std::size_t kQuoteMaxBytes = 40;

// The bytes escaped, without quotes: "a\x1b[2J" for a, ESC, [, 2, J.
std::string escaped(std::string_view bytes, std::size_t max_bytes = kQuoteMaxBytes);

// The same in single quotes: 'abc', or 'abc...' (12345 bytes) when cut.
std::string quote(std::string_view bytes, std::size_t max_bytes = kQuoteMaxBytes);

}  // namespace imufuse::codec
