#include <gtest/gtest.h>

#include <random>

#include "rig/math/attitude.hpp"

namespace rm = rig::math;

namespace {

void expect_dcm_near(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b, double tol) {
  EXPECT_LT((a - b).cwiseAbs().maxCoeff(), tol) << "a=\n" << a << "\nb=\n" << b;
}

}  // namespace

TEST(Attitude, ElementaryRotationsAreRightHanded) {
  // Rz(90) takes north onto east; Ry(90) takes x (nose) to up (-z); Rx(90) takes y to z.
  EXPECT_TRUE(
      (rm::rot_z(rm::kPi / 2) * Eigen::Vector3d::UnitX()).isApprox(Eigen::Vector3d::UnitY()));
  EXPECT_TRUE(
      (rm::rot_y(rm::kPi / 2) * Eigen::Vector3d::UnitX()).isApprox(-Eigen::Vector3d::UnitZ()));
  EXPECT_TRUE(
      (rm::rot_x(rm::kPi / 2) * Eigen::Vector3d::UnitY()).isApprox(Eigen::Vector3d::UnitZ()));
}

TEST(Attitude, RollHalfTurnIsDiag1MinusOneMinusOne) {
  expect_dcm_near(rm::dcm_from_euler({180, 0, 0}),
                  Eigen::Vector3d(1, -1, -1).asDiagonal().toDenseMatrix(), 1e-15);
}

TEST(Attitude, Wraps) {
  EXPECT_DOUBLE_EQ(rm::wrap_180(190), -170);
  EXPECT_DOUBLE_EQ(rm::wrap_180(-180), 180);
  EXPECT_DOUBLE_EQ(rm::wrap_180(180), 180);
  EXPECT_DOUBLE_EQ(rm::wrap_180(540), 180);
  EXPECT_DOUBLE_EQ(rm::wrap_360(-10), 350);
  EXPECT_DOUBLE_EQ(rm::wrap_360(360), 0);
  EXPECT_DOUBLE_EQ(rm::wrap_360(-720), 0);
  EXPECT_LT(rm::wrap_360(-1e-17), 360.0);
  EXPECT_DOUBLE_EQ(rm::angle_difference(1, 359), 2);
  EXPECT_DOUBLE_EQ(rm::angle_difference(359, 1), -2);
  EXPECT_DOUBLE_EQ(rm::angle_difference(0, 180), 180);
}

TEST(Attitude, EulerRoundTripOverRandomAttitudes) {
  std::mt19937_64 rng(1234);
  std::uniform_real_distribution<double> roll(-180, 180), pitch(-89.9, 89.9), heading(0, 360);
  for (int i = 0; i < 2000; ++i) {
    const rm::Euler e{roll(rng), pitch(rng), heading(rng)};
    const rm::Euler back = rm::euler_from_dcm(rm::dcm_from_euler(e));
    EXPECT_NEAR(rm::angle_difference(back.roll_deg, e.roll_deg), 0, 1e-9);
    EXPECT_NEAR(back.pitch_deg, e.pitch_deg, 1e-9);
    EXPECT_NEAR(rm::angle_difference(back.heading_deg, e.heading_deg), 0, 1e-9);
    EXPECT_GT(back.roll_deg, -180);
    EXPECT_LE(back.roll_deg, 180);
    EXPECT_GE(back.heading_deg, 0);
    EXPECT_LT(back.heading_deg, 360);
    const rm::Euler via_q = rm::euler_from_quaternion(rm::quaternion_from_euler(e));
    EXPECT_NEAR(rm::angle_difference(via_q.roll_deg, e.roll_deg), 0, 1e-9);
    EXPECT_NEAR(via_q.pitch_deg, e.pitch_deg, 1e-9);
    EXPECT_NEAR(rm::angle_difference(via_q.heading_deg, e.heading_deg), 0, 1e-9);
  }
}

TEST(Attitude, RangesAtTheBoundaries) {
  const rm::Euler r = rm::euler_from_dcm(rm::dcm_from_euler({-180, 0, -90}));
  EXPECT_DOUBLE_EQ(r.roll_deg, 180);
  EXPECT_NEAR(r.heading_deg, 270, 1e-12);
  const rm::Euler h = rm::euler_from_dcm(rm::dcm_from_euler({0, 0, 720.5}));
  EXPECT_NEAR(h.heading_deg, 0.5, 1e-12);
}

TEST(Attitude, GimbalLockPutsEverythingIntoHeading) {
  const rm::Euler up = rm::euler_from_dcm(rm::dcm_from_euler({30, 90, 100}));
  EXPECT_DOUBLE_EQ(up.pitch_deg, 90);
  EXPECT_DOUBLE_EQ(up.roll_deg, 0);
  EXPECT_NEAR(up.heading_deg, 70, 1e-9);  // heading - roll
  const rm::Euler down = rm::euler_from_dcm(rm::dcm_from_euler({30, -90, 100}));
  EXPECT_DOUBLE_EQ(down.pitch_deg, -90);
  EXPECT_DOUBLE_EQ(down.roll_deg, 0);
  EXPECT_NEAR(down.heading_deg, 130, 1e-9);  // heading + roll
  // And the chosen angles describe the same rotation.
  expect_dcm_near(rm::dcm_from_euler(up), rm::dcm_from_euler({30, 90, 100}), 1e-12);
  expect_dcm_near(rm::dcm_from_euler(down), rm::dcm_from_euler({30, -90, 100}), 1e-12);
}

TEST(Attitude, QuaternionIsCanonicalHamiltonScalarFirst) {
  const Eigen::Quaterniond q = rm::quaternion_from_euler({0, 0, 90});
  EXPECT_NEAR(q.w(), std::sqrt(0.5), 1e-15);
  EXPECT_NEAR(q.z(), std::sqrt(0.5), 1e-15);
  // The quaternion rotates like the DCM.
  const Eigen::Matrix3d c = rm::dcm_from_euler({10, 20, 30});
  const Eigen::Quaterniond qc = rm::quaternion_from_dcm(c);
  const Eigen::Vector3d v(0.3, -1.2, 2.0);
  EXPECT_TRUE((qc * v).isApprox(c * v, 1e-14));
  // Heading 350 and roll 180 make w negative before canonicalisation.
  const Eigen::Quaterniond n = rm::quaternion_from_euler({180, 0, 350});
  EXPECT_GE(n.w(), 0);
  EXPECT_NEAR(n.norm(), 1, 1e-15);
  const Eigen::Quaterniond flipped = rm::canonical(Eigen::Quaterniond(-2, 0, 0, 0));
  EXPECT_DOUBLE_EQ(flipped.w(), 1);
}

TEST(Attitude, RotationAngleIsPreciseAndWrapSafe) {
  EXPECT_NEAR(rm::rotation_angle_deg(rm::quaternion_from_euler({179.99, 0, 0}),
                                     rm::quaternion_from_euler({-179.99, 0, 0})),
              0.02, 1e-9);
  EXPECT_NEAR(rm::rotation_angle_deg(rm::quaternion_from_euler({0, 0, 359.999}),
                                     rm::quaternion_from_euler({0, 0, 0.001})),
              0.002, 1e-9);
  EXPECT_NEAR(rm::rotation_angle_deg(Eigen::Quaterniond::Identity(),
                                     rm::quaternion_from_euler({1e-7, 0, 0})),
              1e-7, 1e-15);
  EXPECT_NEAR(
      rm::rotation_angle_deg(rm::dcm_from_euler({0, 0, 0}), rm::dcm_from_euler({180, 0, 0})), 180,
      1e-9);
}

TEST(Attitude, RotationVectorRoundTrip) {
  const Eigen::Vector3d rv(0.1, -0.2, 0.3);
  EXPECT_TRUE(rm::rotation_vector(rm::quaternion_from_rotation_vector(rv)).isApprox(rv, 1e-14));
  EXPECT_TRUE(rm::rotation_vector(rm::quaternion_from_euler({0, 0, 90}))
                  .isApprox(Eigen::Vector3d(0, 0, rm::kPi / 2), 1e-14));
  EXPECT_EQ(rm::rotation_vector(Eigen::Quaterniond::Identity()), Eigen::Vector3d::Zero());
}
