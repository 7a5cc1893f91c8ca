#include <gtest/gtest.h>

#include "rig/base/time_text.hpp"

namespace {

constexpr std::time_t kMoment = 1765586845;  // 2025-12-13 00:47:25 UTC

TEST(TimeText, UtcFormats) {
  EXPECT_EQ(rig::time_text(kMoment, "%Y%m%dT%H%M%SZ"), "20251213T004725Z");
  EXPECT_EQ(rig::time_text(kMoment, "%Y-%m-%dT%H:%M:%S"), "2025-12-13T00:47:25");
  EXPECT_EQ(rig::time_text(kMoment, "%Y-%m-%d"), "2025-12-13");
  EXPECT_EQ(rig::time_text(0, "%Y-%m-%d", rig::Clock::utc), "1970-01-01");
}

TEST(TimeText, LocalClockIsTheCLibrarysLocalTime) {
  std::time_t t = kMoment;
  std::tm tm{};
  ASSERT_NE(localtime_r(&t, &tm), nullptr);
  char expected[16];
  std::strftime(expected, sizeof expected, "%H:%M:%S", &tm);
  EXPECT_EQ(rig::time_text(kMoment, "%H:%M:%S", rig::Clock::local), expected);
}

TEST(TimeText, TooLongGivesEmpty) {
  const std::string format(40, 'Y');  // 40 literal characters fit
  EXPECT_EQ(rig::time_text(kMoment, format.c_str()), format);
  const std::string longer = std::string(20, '%') + std::string(20, 'c');  // "%%" x10 then c's
  EXPECT_EQ(rig::time_text(kMoment, longer.c_str()), std::string(10, '%') + std::string(20, 'c'));
  EXPECT_EQ(rig::time_text(kMoment, std::string(80, 'x').c_str()), "");
}

}  // namespace
