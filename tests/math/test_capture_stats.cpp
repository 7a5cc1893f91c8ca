#include <gtest/gtest.h>

#include <random>

#include "rig/math/attitude.hpp"
#include "rig/math/capture_stats.hpp"

namespace rm = rig::math;

namespace {

struct Cloud {
  std::vector<Eigen::Quaterniond> samples;
  std::vector<Eigen::Vector3d> deviations;  // body-axis rotation vectors from the truth, rad
};

// Samples q = truth * exp(d) with d ~ N(bias, sigma^2) per body axis.
Cloud make_cloud(const rm::Euler& truth, const Eigen::Vector3d& sigma_deg, std::size_t n,
                 std::uint64_t seed, bool flip_signs = true) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> unit(0, 1);
  const Eigen::Quaterniond q0 = rm::quaternion_from_euler(truth);
  Cloud c;
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d d(rm::deg_to_rad(sigma_deg.x()) * unit(rng),
                            rm::deg_to_rad(sigma_deg.y()) * unit(rng),
                            rm::deg_to_rad(sigma_deg.z()) * unit(rng));
    Eigen::Quaterniond q = q0 * rm::quaternion_from_rotation_vector(d);
    if (flip_signs && (i % 2)) q.coeffs() = -q.coeffs();  // q and -q alternate, as from a device
    c.samples.push_back(q);
    c.deviations.push_back(d);
  }
  return c;
}

// The reference statistics from the known deviations: mean deviation, population std, max.
void reference(const Cloud& c, const Eigen::Quaterniond& q0, Eigen::Quaterniond& mean,
               Eigen::Vector3d& std_deg, double& max_deg) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const auto& d : c.deviations)
    sum += d;
  const Eigen::Vector3d dbar = sum / static_cast<double>(c.deviations.size());
  mean = q0 * rm::quaternion_from_rotation_vector(dbar);
  Eigen::Vector3d var = Eigen::Vector3d::Zero();
  max_deg = 0;
  for (const auto& d : c.deviations) {
    var += (d - dbar).cwiseAbs2();
    max_deg = std::max(max_deg, rm::rad_to_deg((d - dbar).norm()));
  }
  std_deg = (var / static_cast<double>(c.deviations.size())).cwiseSqrt() * rm::kDegPerRad;
}

void check_cloud(const rm::Euler& truth, const Eigen::Vector3d& sigma_deg, std::uint64_t seed) {
  const Cloud c = make_cloud(truth, sigma_deg, 10000, seed);
  Eigen::Quaterniond ref_mean;
  Eigen::Vector3d ref_std;
  double ref_max = 0;
  reference(c, rm::quaternion_from_euler(truth), ref_mean, ref_std, ref_max);

  auto exact = rm::summarize(c.samples);
  ASSERT_TRUE(exact);
  EXPECT_EQ(exact->count, 10000u);
  EXPECT_GE(exact->mean.w(), 0);
  // The eigenvector mean equals the rotation-vector mean to second order in the spread.
  EXPECT_LT(rm::rotation_angle_deg(exact->mean, ref_mean), 1e-6);
  for (int k = 0; k < 3; ++k)
    EXPECT_NEAR(exact->std_deg(k), ref_std(k), 1e-3 * ref_std(k) + 1e-9);
  EXPECT_NEAR(exact->max_deviation_deg, ref_max, 1e-3 * ref_max);

  rm::CaptureAccumulator acc;
  for (const auto& q : c.samples)
    ASSERT_TRUE(acc.add(q));
  auto streamed = acc.finish();
  ASSERT_TRUE(streamed);
  EXPECT_EQ(streamed->count, 10000u);
  EXPECT_LT(rm::rotation_angle_deg(streamed->mean, exact->mean), 1e-9);
  for (int k = 0; k < 3; ++k)
    EXPECT_NEAR(streamed->std_deg(k), exact->std_deg(k), 1e-4 * exact->std_deg(k) + 1e-9);
  EXPECT_LE(streamed->max_deviation_deg, exact->max_deviation_deg * (1 + 1e-6));
  EXPECT_GE(streamed->max_deviation_deg, 0.88 * exact->max_deviation_deg);
}

}  // namespace

TEST(CaptureStats, StraddlingRoll180) {
  check_cloud({180, 0.3, 45}, {0.01, 0.005, 0.02}, 1);
}
TEST(CaptureStats, StraddlingHeading0) {
  check_cloud({0.2, -0.1, 0}, {0.005, 0.005, 0.05}, 2);
}
TEST(CaptureStats, StandingPitch90) {
  check_cloud({0, 90, 0}, {0.01, 0.01, 0.01}, 3);
}
TEST(CaptureStats, RollAndHeadingBoundaryTogether) {
  check_cloud({-180, 5, 359.999}, {0.02, 0.001, 0.004}, 4);
}

TEST(CaptureStats, RollPlusMinus180AveragesTo180NotZero) {
  auto s = rm::summarize(
      {rm::quaternion_from_euler({179.99, 0, 0}), rm::quaternion_from_euler({-179.99, 0, 0})});
  ASSERT_TRUE(s);
  const rm::Euler mean = rm::euler_from_quaternion(s->mean);
  EXPECT_NEAR(std::abs(mean.roll_deg), 180, 1e-9);
  EXPECT_NEAR(s->max_deviation_deg, 0.01, 1e-9);
  EXPECT_NEAR(s->std_deg.x(), 0.01, 1e-9);
  EXPECT_NEAR(s->std_deg.y(), 0, 1e-9);
  // Heading 359.99 and 0.01 average to 0, not 180.
  auto h = rm::summarize(
      {rm::quaternion_from_euler({0, 0, 359.99}), rm::quaternion_from_euler({0, 0, 0.01})});
  ASSERT_TRUE(h);
  EXPECT_LT(rm::rotation_angle_deg(h->mean, Eigen::Quaterniond::Identity()), 1e-9);
}

TEST(CaptureStats, FirstSampleOutlierDoesNotSpoilTheStreamingSpread) {
  Cloud c = make_cloud({10, 20, 30}, {0.01, 0.01, 0.01}, 2000, 9);
  // An outlier 0.5 deg off as the first (reference) sample.
  const Eigen::Quaterniond outlier =
      rm::quaternion_from_euler({10, 20, 30}) * rm::quaternion_from_euler({0.5, 0, 0});
  c.samples.insert(c.samples.begin(), outlier);
  auto exact = rm::summarize(c.samples);
  rm::CaptureAccumulator acc;
  for (const auto& q : c.samples)
    ASSERT_TRUE(acc.add(q));
  auto streamed = acc.finish();
  ASSERT_TRUE(exact && streamed);
  for (int k = 0; k < 3; ++k)
    EXPECT_NEAR(streamed->std_deg(k), exact->std_deg(k), 1e-7);
  EXPECT_NEAR(streamed->max_deviation_deg, exact->max_deviation_deg, 1e-6);  // the outlier itself
}

TEST(CaptureStats, RejectsEmptyAndBadSamples) {
  EXPECT_FALSE(rm::summarize({}));
  rm::CaptureAccumulator acc;
  EXPECT_FALSE(acc.finish());
  EXPECT_FALSE(acc.add(Eigen::Quaterniond(0, 0, 0, 0)));
  EXPECT_FALSE(acc.add(Eigen::Quaterniond(std::nan(""), 0, 0, 0)));
  EXPECT_EQ(acc.count(), 0u);
  auto bad = rm::summarize({Eigen::Quaterniond::Identity(), Eigen::Quaterniond(0, 0, 0, 0)});
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message().find("sample 1"), std::string::npos);
  // Unnormalised samples are fine.
  auto scaled = rm::summarize({Eigen::Quaterniond(2, 0, 0, 0)});
  ASSERT_TRUE(scaled);
  EXPECT_NEAR(scaled->mean.w(), 1, 1e-15);
}

TEST(CaptureStats, FewerSamplesThanTheWarmupAreExact) {
  const Cloud c = make_cloud({180, 10, 359.99}, {0.01, 0.02, 0.03}, 10, 12);
  rm::CaptureAccumulator acc;
  for (const auto& q : c.samples)
    ASSERT_TRUE(acc.add(q));
  auto streamed = acc.finish();
  auto exact = rm::summarize(c.samples);
  ASSERT_TRUE(streamed && exact);
  EXPECT_EQ(streamed->count, 10u);
  EXPECT_NEAR(streamed->max_deviation_deg, exact->max_deviation_deg, 1e-12);
  EXPECT_LT(rm::rotation_angle_deg(streamed->mean, exact->mean), 1e-12);
  acc.reset();
  EXPECT_EQ(acc.count(), 0u);
}
