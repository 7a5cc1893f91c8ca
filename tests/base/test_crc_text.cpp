// The one CRC text codec: what format_crc writes parse_crc reads back, and nothing else passes.
#include <gtest/gtest.h>

#include "rig/base/crc_text.hpp"

namespace {

TEST(CrcText, FormatsEightLowerCaseDigitsAndReadsThemBack) {
  EXPECT_EQ(rig::format_crc(0x0f744682), "0x0f744682");
  EXPECT_EQ(rig::format_crc(0), "0x00000000");
  EXPECT_EQ(rig::format_crc(0xffffffffu), "0xffffffff");
  for (std::uint32_t v : {0u, 1u, 0xdeadbeefu, 0x80000000u, 0xffffffffu})
    EXPECT_EQ(rig::parse_crc(rig::format_crc(v)), v);
  EXPECT_EQ(rig::parse_crc("0XDEADBEEF"), 0xdeadbeefu);
  EXPECT_EQ(rig::parse_crc("0x1"), 1u);
}

TEST(CrcText, RefusesSignsSpacesAndMoreThanEightDigitsWithoutThrowing) {
  for (const char* bad :
       {"",     "0x",   "0",    "12",     "deadbeef", "-0x1",        "+0x1",
        "0x-1", "0x+1", " 0x1", "0x1 ",   "0x 1",     "0x123456789", "0x000000001",
        "0xg",  "0x1g", "x12",  "0x12\n", "0x1.0",    "0b101"}) {
    EXPECT_NO_THROW(EXPECT_FALSE(rig::parse_crc(bad).has_value()) << '"' << bad << '"');
  }
  EXPECT_FALSE(rig::parse_crc(std::string_view("0x1\0", 4)).has_value());
}

}  // namespace
