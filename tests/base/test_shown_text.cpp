// Outside text in messages: printable ASCII only, cut at a limit, always quoted.
#include <gtest/gtest.h>

#include <string>

#include "rig/base/shown_text.hpp"

namespace {

using rig::shown_text;

TEST(ShownText, QuotesPrintableAsciiAsItIs) {
  EXPECT_EQ(shown_text("full-calibration.yaml", 200), "'full-calibration.yaml'");
  EXPECT_EQ(shown_text("", 200), "''");
  EXPECT_EQ(shown_text(" ~'\"\\", 200), "' ~'\"\\'");
}

TEST(ShownText, ReplacesControlCharactersNulAndDel) {
  EXPECT_EQ(shown_text("a\nb\tc\rd", 200), "'a?b?c?d'");
  EXPECT_EQ(shown_text(std::string_view("x\0y", 3), 200), "'x?y'");
  EXPECT_EQ(shown_text("\x1b[2Jhidden\x7f", 200), "'?[2Jhidden?'");
}

TEST(ShownText, ReplacesEachNonAsciiByte) {
  // (the expected strings are built so that no "??x" trigraph stands in the source)
  const std::string q2(2, '?'), q3(3, '?');
  EXPECT_EQ(shown_text("h\xc3\xa9!", 200), "'h" + q2 + "!'");  // é: two bytes of UTF-8
  EXPECT_EQ(shown_text("\xff\xfe\x80", 200), "'" + q3 + "'");  // not UTF-8 at all
}

TEST(ShownText, CutsAtTheLimitAndSaysSo) {
  EXPECT_EQ(shown_text("abcdefgh", 4), "'abcd...'");
  EXPECT_EQ(shown_text("abcd", 4), "'abcd'");  // exactly the limit: nothing cut
  EXPECT_EQ(shown_text("abc", 0), "'...'");
  const std::string shown = shown_text(std::string(100000, '\n'), 60);
  EXPECT_EQ(shown, "'" + std::string(60, '?') + "...'");
}

}  // namespace
