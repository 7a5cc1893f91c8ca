// Reachability (rig/daemon/reachability.hpp): the first failure's warning, the quiet retries,
// the way back with since when, and the status answer's `unreachable`.
#include <gtest/gtest.h>

#include "rig/daemon/reachability.hpp"

namespace {

using rig::daemon::Reachability;

TEST(Reachability, WarnsOnceThenSaysHowLongItWasGone) {
  Reachability r;
  EXPECT_FALSE(r.down());
  EXPECT_TRUE(r.to_json().is_null());
  EXPECT_EQ(r.reached("relay connected"), "relay connected");

  auto warn = r.failed("INS power relay", "timeout", "its cable");
  ASSERT_TRUE(warn);
  EXPECT_EQ(*warn, "INS power relay unreachable: timeout; check its cable (rigd keeps retrying)");
  EXPECT_FALSE(r.failed("INS power relay", "connection refused", "its cable"));
  EXPECT_EQ(r.error(), "connection refused");
  const auto j = r.to_json();
  EXPECT_EQ(j["error"], "connection refused");
  EXPECT_GE(j["for_s"].get<double>(), 0.0);
  const std::string since = j["since"];

  EXPECT_EQ(r.reached("relay connected"), "relay connected (unreachable since " + since + ")");
  EXPECT_FALSE(r.down());
  EXPECT_EQ(r.error(), "");
}

TEST(Reachability, ALostLinkKeepsItsFirstTime) {
  Reachability r;
  r.lost("no answer");
  const std::string since = r.to_json()["since"];
  r.lost("still no answer");
  EXPECT_EQ(r.to_json()["since"], since);
  EXPECT_EQ(r.error(), "still no answer");
  r.clear();
  EXPECT_TRUE(r.to_json().is_null());
}

}  // namespace
