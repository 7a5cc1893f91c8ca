#include <gtest/gtest.h>

#include <random>

#include "rig/math/table_kinematics.hpp"

namespace rm = rig::math;

namespace {

double angle_between(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return rm::rotation_angle_deg(a, b);
}

rm::TableGeometry random_errors(std::mt19937_64& rng, int axes) {
  std::uniform_real_distribution<double> small(-0.05, 0.05), az(0, 360);
  rm::TableGeometry g;
  g.axes = axes;
  g.base_azimuth_deg = az(rng);
  g.base_tilt_roll_deg = small(rng);
  g.base_tilt_pitch_deg = small(rng);
  g.encoder_offset_deg = {small(rng), small(rng), small(rng)};
  g.fixture_error = {small(rng), small(rng), small(rng)};
  return g;
}

// The table's axes for the housing attitude `housing`: each within 1e-9 deg of the expected.
void expect_axes(const rm::TableGeometry& g, const rm::Euler& housing, double inner, double middle,
                 double outer) {
  auto axes = rm::axes_for_housing_attitude(g, rm::dcm_from_euler(housing));
  ASSERT_TRUE(axes) << axes.error().message();
  EXPECT_NEAR(axes->inner_deg, inner, 1e-9);
  EXPECT_NEAR(axes->middle_deg, middle, 1e-9);
  EXPECT_NEAR(axes->outer_deg, outer, 1e-9);
}

}  // namespace

TEST(TableKinematics, ZeroErrorsMapPoseOntoAxes) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> roll(-179, 179), pitch(-89, 89), heading(0, 360);
  rm::TableGeometry g;
  for (int i = 0; i < 500; ++i) {
    const rm::Euler pose{roll(rng), pitch(rng), heading(rng)};
    const Eigen::Matrix3d c =
        rm::housing_attitude(g, {pose.roll_deg, pose.pitch_deg, pose.heading_deg});
    EXPECT_LT(angle_between(c, rm::dcm_from_euler(pose)), 1e-9);
    expect_axes(g, pose, pose.roll_deg, pose.pitch_deg, pose.heading_deg);
  }
}

TEST(TableKinematics, BaseAzimuthIsSubtractedFromOuter) {
  rm::TableGeometry g;
  g.base_azimuth_deg = 10;
  const rm::Euler e = rm::euler_from_dcm(rm::housing_attitude(g, {0, 0, 20}));
  EXPECT_NEAR(e.heading_deg, 30, 1e-12);
  expect_axes(g, {5, 10, 50}, 5, 10, 40);
  auto wrapped = rm::axes_for_housing_attitude(g, rm::dcm_from_euler({0, 0, 5}));
  ASSERT_TRUE(wrapped);
  EXPECT_NEAR(wrapped->outer_deg, 355, 1e-9);  // outer reported in [0, 360)
}

TEST(TableKinematics, NamedPoses) {
  rm::TableGeometry g;
  expect_axes(g, {180, 0, 0}, 180, 0, 0);
  Eigen::Matrix3d diag = Eigen::Vector3d(1, -1, -1).asDiagonal();
  EXPECT_LT(angle_between(rm::housing_attitude(g, {180, 0, 0}), diag), 1e-12);

  expect_axes(g, {0, 90, 0}, 0, 90, 0);
  // Standing and turned 180 about the vertical.
  auto turned = rm::axes_for_housing_attitude(g, rm::dcm_from_euler({0, 90, 180}));
  ASSERT_TRUE(turned);
  EXPECT_NEAR(turned->inner_deg, 0, 1e-9);
  EXPECT_NEAR(turned->outer_deg, 180, 1e-9);
  auto down = rm::axes_for_housing_attitude(g, rm::dcm_from_euler({0, -90, 0}));
  ASSERT_TRUE(down);
  EXPECT_NEAR(down->middle_deg, -90, 1e-9);
}

TEST(TableKinematics, InverseRoundTripWithSurveyOffsetsAndFixture) {
  std::mt19937_64 rng(99);
  std::uniform_real_distribution<double> inner(-179, 179), middle(-89, 89), outer(0, 360);
  for (int i = 0; i < 500; ++i) {
    const rm::TableGeometry g = random_errors(rng, 3);
    const rm::AxisAngles a{inner(rng), middle(rng), outer(rng)};
    const Eigen::Matrix3d c = rm::housing_attitude(g, a);
    auto back = rm::axes_for_housing_attitude(g, c);
    ASSERT_TRUE(back);
    EXPECT_NEAR(rm::angle_difference(back->inner_deg, a.inner_deg), 0, 1e-8);
    EXPECT_NEAR(back->middle_deg, a.middle_deg, 1e-8);
    EXPECT_NEAR(rm::angle_difference(back->outer_deg, a.outer_deg), 0, 1e-8);
    EXPECT_LT(angle_between(rm::housing_attitude(g, *back), c), 1e-9);
  }
}

TEST(TableKinematics, InverseRoundTripWithNonOrthogonality) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> inner(-179, 179), middle(-80, 80), outer(0, 360),
      skew(-0.05, 0.05);
  for (int i = 0; i < 200; ++i) {
    rm::TableGeometry g = random_errors(rng, 3);
    g.inner_middle_nonorthogonality_deg = skew(rng);
    g.middle_outer_nonorthogonality_deg = skew(rng);
    const rm::AxisAngles a{inner(rng), middle(rng), outer(rng)};
    const Eigen::Matrix3d c = rm::housing_attitude(g, a);
    auto back = rm::axes_for_housing_attitude(g, c);
    ASSERT_TRUE(back);
    EXPECT_LT(angle_between(rm::housing_attitude(g, *back), c), 1e-9);
    EXPECT_NEAR(back->middle_deg, a.middle_deg, 1e-7);
  }
}

TEST(TableKinematics, NonOrthogonalityIsTheAngleBetweenAxes) {
  // With e_im, the inner axis (seen in the outer gimbal's frame at middle = 0) is
  // (cos e, sin e, 0): a rotation about it leaves that vector fixed.
  rm::TableGeometry g;
  g.inner_middle_nonorthogonality_deg = 0.5;
  const Eigen::Matrix3d c = rm::housing_attitude(g, {40, 0, 0});
  const double e = rm::deg_to_rad(0.5);
  const Eigen::Vector3d axis(std::cos(e), std::sin(e), 0);
  EXPECT_TRUE((c * axis).isApprox(axis, 1e-14));
  // And nothing changes at zero angles.
  EXPECT_TRUE(rm::housing_attitude(g, {0, 0, 0}).isApprox(Eigen::Matrix3d::Identity(), 1e-15));
  rm::TableGeometry m;
  m.middle_outer_nonorthogonality_deg = 0.5;
  const Eigen::Vector3d middle_axis(0, std::cos(e), std::sin(e));
  EXPECT_TRUE((rm::housing_attitude(m, {0, 30, 0}) * middle_axis).isApprox(middle_axis, 1e-14));
}

TEST(TableKinematics, EncoderOffsetAddsToReported) {
  rm::TableGeometry g;
  g.encoder_offset_deg = {0.1, 0.2, 0.3};
  const rm::Euler e = rm::euler_from_dcm(rm::housing_attitude(g, {10, 20, 30}));
  EXPECT_NEAR(e.roll_deg, 10.1, 1e-9);
  EXPECT_NEAR(e.pitch_deg, 20.2, 1e-9);
  EXPECT_NEAR(e.heading_deg, 30.3, 1e-9);
}

TEST(TableKinematics, StandingPoseWithOffsetsKeepsReportedInnerAtZero) {
  rm::TableGeometry g;
  g.encoder_offset_deg = {0.2, 0.0, 0.1};
  auto axes = rm::axes_for_housing_attitude(g, rm::dcm_from_euler({0, 90, 45}));
  ASSERT_TRUE(axes);
  EXPECT_NEAR(axes->inner_deg, 0, 1e-9);
  EXPECT_NEAR(axes->middle_deg, 90, 1e-9);
  EXPECT_LT(angle_between(rm::housing_attitude(g, *axes), rm::dcm_from_euler({0, 90, 45})), 1e-9);
}

TEST(TableKinematics, TwoAxisTable) {
  std::mt19937_64 rng(3);
  rm::TableGeometry g = random_errors(rng, 2);
  // Reachable: any inner/outer combination; the middle angle is ignored.
  const Eigen::Matrix3d c = rm::housing_attitude(g, {120, 0, 200});
  EXPECT_LT(angle_between(rm::housing_attitude(g, {120, 45, 200}), c), 1e-12);
  auto back = rm::axes_for_housing_attitude(g, c);
  ASSERT_TRUE(back) << back.error().message();
  EXPECT_NEAR(back->inner_deg, 120, 1e-9);
  EXPECT_NEAR(back->middle_deg, 0, 0);
  EXPECT_NEAR(back->outer_deg, 200, 1e-9);
  // A level pose is reachable within the survey tilt (tolerance 0.1 deg).
  auto level = rm::axes_for_housing_attitude(g, rm::dcm_from_euler({180, 0, 0}));
  ASSERT_TRUE(level) << level.error().message();
  // Standing is not.
  auto standing = rm::axes_for_housing_attitude(g, rm::dcm_from_euler({0, 90, 0}));
  ASSERT_FALSE(standing);
  EXPECT_TRUE(standing.error() == rig::Errc::out_of_range);
  EXPECT_NE(standing.error().message().find("2-axis"), std::string::npos);
  // A tighter tolerance refuses the tilted level pose too.
  rm::TableGeometry tilted;
  tilted.axes = 2;
  tilted.base_tilt_pitch_deg = 0.05;
  EXPECT_FALSE(rm::axes_for_housing_attitude(tilted, rm::dcm_from_euler({0, 0, 0}), 0.01));
  EXPECT_TRUE(rm::axes_for_housing_attitude(tilted, rm::dcm_from_euler({0, 0, 0}), 0.1));
  rm::TableGeometry bad;
  bad.axes = 4;
  EXPECT_FALSE(rm::axes_for_housing_attitude(bad, Eigen::Matrix3d::Identity()));
}
