// Acceptance cases computed independently of this project: the literals below were computed
// with SciPy's scipy.spatial.transform.Rotation (Debian 12 python3-scipy) by
// tests/math/fixtures/independent_fixtures.py, run as
//   /usr/bin/python3 tests/math/fixtures/independent_fixtures.py
// and pasted here. The script does not use any of this project's code.
#include <gtest/gtest.h>

#include "rig/math/attitude.hpp"
#include "rig/math/capture_stats.hpp"
#include "rig/math/methods.hpp"
#include "rig/math/table_kinematics.hpp"

namespace rm = rig::math;

TEST(Independent, QuaternionsFromEulerMatchScipy) {
  struct Case {
    rm::Euler e;
    double w, x, y, z;
  };
  const Case cases[] = {
      {{10, 20, 30}, 0.951548524644, 0.038134576475, 0.189307857412, 0.239298337745},
      {{180, 0, 350}, 0.000000000000, 0.996194698092, -0.087155742748, -0.000000000000},
      {{-45.5, 89.0, 200.25}, 0.382459934182, 0.587824421482, 0.385157335165, -0.599867214826},
  };
  for (const auto& c : cases) {
    const Eigen::Quaterniond q = rm::quaternion_from_euler(c.e);
    // w = 0 leaves the sign open; compare the rotations, and the components where w > 0.
    EXPECT_LT(rm::rotation_angle_deg(q, Eigen::Quaterniond(c.w, c.x, c.y, c.z)), 1e-9);
    if (c.w > 1e-6) {
      EXPECT_NEAR(q.w(), c.w, 1e-11);
      EXPECT_NEAR(q.x(), c.x, 1e-11);
      EXPECT_NEAR(q.y(), c.y, 1e-11);
      EXPECT_NEAR(q.z(), c.z, 1e-11);
    }
  }
}

TEST(Independent, Method1MatchesScipy) {
  const auto a = rm::method1_rate_table(rm::dcm_from_euler({180, 0, 0}),
                                        rm::dcm_from_euler({179.9, 0.05, 359.98}));
  EXPECT_NEAR(*a.misalignment_deg.roll, 0.099982578741, 1e-10);
  EXPECT_NEAR(*a.misalignment_deg.pitch, 0.050034827379, 1e-10);
  EXPECT_NEAR(*a.misalignment_deg.yaw, -0.019912710724, 1e-10);
  const auto b = rm::method1_rate_table(rm::dcm_from_euler({30, -60, 135}),
                                        rm::dcm_from_euler({30.2, -59.7, 134.6}));
  EXPECT_NEAR(*b.misalignment_deg.roll, 0.145436698853, 1e-10);
  EXPECT_NEAR(*b.misalignment_deg.pitch, -0.159199240047, 1e-10);
  EXPECT_NEAR(*b.misalignment_deg.yaw, 0.324065030480, 1e-10);
}

TEST(Independent, TableKinematicsMatchesScipy) {
  rm::TableGeometry g;
  g.base_azimuth_deg = 12.5;
  g.base_tilt_roll_deg = 0.03;
  g.base_tilt_pitch_deg = -0.02;
  g.encoder_offset_deg = {0.01, -0.02, 0.015};
  g.fixture_error = {0.05, -0.04, 0.02};
  const rm::Euler e = rm::euler_from_dcm(rm::housing_attitude(g, {170.0, 35.0, 250.0}));
  EXPECT_NEAR(e.roll_deg, 170.051764285802, 1e-10);
  EXPECT_NEAR(e.pitch_deg, 35.050953006478, 1e-10);
  EXPECT_NEAR(e.heading_deg, 262.488458829163, 1e-10);
}

TEST(Independent, QuaternionMeanMatchesScipyAcrossRoll180AndHeading0) {
  const std::vector<Eigen::Quaterniond> samples = {
      rm::quaternion_from_euler({179.97, 0.01, 359.98}),
      rm::quaternion_from_euler({-179.99, -0.02, 0.03}),
      rm::quaternion_from_euler({179.995, 0.00, 0.01}),
      rm::quaternion_from_euler({-179.98, 0.015, 359.99}),
  };
  auto s = rm::summarize(samples);
  ASSERT_TRUE(s);
  const Eigen::Quaterniond scipy(0.000010890221, 0.999999999643, 0.000021820425, -0.000010920684);
  EXPECT_LT(rm::rotation_angle_deg(s->mean, scipy), 1e-8);
  rm::CaptureAccumulator acc;
  for (const auto& q : samples)
    ASSERT_TRUE(acc.add(q));
  EXPECT_LT(rm::rotation_angle_deg(acc.finish()->mean, scipy), 1e-8);
}
