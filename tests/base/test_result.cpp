#include <gtest/gtest.h>

#include <string>

#include "rig/base/result.hpp"

namespace {

using rig::Errc;
using rig::Error;
using rig::Result;

Result<int> parsed(bool good, int value) {
  if (!good) return Error(Errc::invalid_argument, "not a number: give digits");
  return value;
}

Result<void> checked(bool good) {
  if (!good) return Error(Errc::out_of_range, "beyond the limit: give less");
  return rig::ok();
}

Result<int> sum(bool first, bool second, bool check) {
  RIG_TRY(checked(check));
  RIG_ASSIGN(auto a, parsed(first, 2));
  int b = 0;
  RIG_ASSIGN(b, parsed(second, 3));
  return a + b;
}

TEST(Result, AssignAndTryPassValuesOn) {
  auto r = sum(true, true, true);
  ASSERT_TRUE(r);
  EXPECT_EQ(*r, 5);
}

TEST(Result, AssignAndTryReturnTheFirstError) {
  auto no_check = sum(true, true, false);
  ASSERT_FALSE(no_check);
  EXPECT_EQ(no_check.error(), Errc::out_of_range);
  auto no_first = sum(false, false, true);
  ASSERT_FALSE(no_first);
  EXPECT_EQ(no_first.error().message(), "not a number: give digits");
  EXPECT_FALSE(sum(true, false, true));
}

TEST(Result, AssignMovesTheValueOut) {
  auto text = []() -> Result<std::string> {
    RIG_ASSIGN(auto s, Result<std::string>(std::string(100, 'x')));
    return s + "!";
  }();
  ASSERT_TRUE(text);
  EXPECT_EQ(text->size(), 101u);
}

}  // namespace
