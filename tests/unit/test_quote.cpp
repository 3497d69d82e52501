// codec::quote / escaped: how every error message repeats input.
#include <gtest/gtest.h>

#include <string>

#include "quote.hpp"

using imufuse::codec::escaped;
using imufuse::codec::quote;

TEST(Quote, KeepsPrintableAsciiAndQuotesIt) {
  EXPECT_EQ(quote("gyro0_x"), "'gyro0_x'");
  EXPECT_EQ(quote(""), "''");
  EXPECT_EQ(escaped("a b,c;~"), "a b,c;~");
}

TEST(Quote, WritesEveryOtherByteAsHex) {
  EXPECT_EQ(escaped("\x1b[2J"), "\\x1b[2J");
  EXPECT_EQ(escaped(std::string("a\0b", 3)), "a\\x00b");
  EXPECT_EQ(escaped("\t\r\n\x7f"), "\\x09\\x0d\\x0a\\x7f");
  EXPECT_EQ(escaped("\xc2\x9b"), "\\xc2\\x9b");  // UTF-8 CSI, a C1 control
  EXPECT_EQ(escaped("t\xc2\xb0"), "t\\xc2\\xb0");
  // A backslash is doubled, so that \x1b in the input reads differently from ESC.
  EXPECT_EQ(escaped("\\x1b"), "\\\\x1b");
}

TEST(Quote, CutsLongInputAndSaysHowLong) {
  const std::string big(5000, 'a');
  EXPECT_EQ(quote(big), "'" + std::string(40, 'a') + "...' (5000 bytes)");
  EXPECT_EQ(escaped(big), std::string(40, 'a') + "...");
  EXPECT_EQ(quote(std::string(40, 'b')), "'" + std::string(40, 'b') + "'");
  EXPECT_EQ(quote("abcdef", 3), "'abc...' (6 bytes)");
  // The cut counts input bytes, so an escape is never split.
  EXPECT_EQ(quote(std::string(50, '\x01'), 2), "'\\x01\\x01...' (50 bytes)");
}
