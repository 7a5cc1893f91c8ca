#include <gtest/gtest.h>

#include "rig/math/comparison.hpp"

namespace rm = rig::math;

TEST(Comparison, PerAxisDifferenceAndRssBound) {
  rm::MethodResult a{
      "rate-table", {0.10, 0.05, -0.02}, {0.10, 0.05, -0.02}, {0.006, 0.006, 0.05}, {}};
  rm::MethodResult b{
      "level-reversal", {0.096, 0.08, std::nullopt}, {}, {0.006, 0.006, std::nullopt}, {}};
  const auto c = rm::compare(a, b);
  EXPECT_EQ(c.method_a, "rate-table");
  EXPECT_EQ(c.method_b, "level-reversal");
  ASSERT_TRUE(c.roll);
  EXPECT_NEAR(c.roll->difference_deg, 0.004, 1e-12);
  EXPECT_NEAR(c.roll->combined_uncertainty_deg, 2 * std::hypot(0.006, 0.006), 1e-12);
  EXPECT_TRUE(c.roll->agree);
  ASSERT_TRUE(c.pitch);
  EXPECT_NEAR(c.pitch->difference_deg, -0.03, 1e-12);
  EXPECT_FALSE(c.pitch->agree);  // 0.03 > 0.017
  EXPECT_FALSE(c.yaw);           // unobservable in b
  const auto k3 = rm::compare(a, b, 4.0);
  EXPECT_TRUE(k3.pitch->agree);  // 0.03 <= 0.034
  const auto all = rm::compare_all({a, b, a});
  ASSERT_EQ(all.size(), 3u);
  EXPECT_EQ(all[1].method_b, "rate-table");
  EXPECT_NEAR(all[1].yaw->difference_deg, 0, 0);
}
