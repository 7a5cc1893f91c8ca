#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "rig/math/compensation.hpp"
#include "rig/math/methods.hpp"
#include "rig/math/table_kinematics.hpp"

namespace rm = rig::math;

namespace {

struct Truth {
  rm::Euler m;  // canonical misalignment, Euler321(C_box^b)
  Eigen::Matrix3d c_box_b() const { return rm::dcm_from_euler(m); }
  // What a perfect INS reports for a housing at c_box_n: C_b^N = C_box^N C_b^box.
  Eigen::Matrix3d measured(const Eigen::Matrix3d& c_box_n) const {
    return c_box_n * c_box_b().transpose();
  }
};

Truth random_truth(std::mt19937_64& rng, double max_deg = 1.0) {
  std::uniform_real_distribution<double> u(-max_deg, max_deg);
  return {{u(rng), u(rng), u(rng)}};
}

Eigen::Matrix3d plate(double tilt_roll, double tilt_pitch) {
  return rm::dcm_from_euler({tilt_roll, tilt_pitch, 0});
}

// The reversal methods are exact to first order; the rest is bounded by the products of the
// small angles involved (misalignment and tilt, radians).
double second_order_bound_deg(double a_deg) {
  const double a = rm::deg_to_rad(a_deg);
  return rm::rad_to_deg(1.5 * a * a) + 1e-9;
}

double max_abs(const rm::Euler& e) {
  return std::max({std::abs(e.roll_deg), std::abs(e.pitch_deg), std::abs(e.heading_deg)});
}

}  // namespace

TEST(Method1RateTable, RecoversTruthNoiseFreeOverRandomPosesAndSurveys) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> inner(-180, 180), middle(-90, 90), outer(0, 360),
      survey(-0.1, 0.1);
  for (int i = 0; i < 1000; ++i) {
    const Truth t = random_truth(rng);
    rm::TableGeometry g;
    g.base_azimuth_deg = outer(rng);
    g.base_tilt_roll_deg = survey(rng);
    g.base_tilt_pitch_deg = survey(rng);
    g.encoder_offset_deg = {survey(rng), survey(rng), survey(rng)};
    const Eigen::Matrix3d pose = rm::housing_attitude(g, {inner(rng), middle(rng), outer(rng)});
    const rm::MethodResult r = rm::method1_rate_table(pose, t.measured(pose));
    EXPECT_EQ(r.method, "rate-table");
    ASSERT_TRUE(r.misalignment_deg.roll && r.misalignment_deg.pitch && r.misalignment_deg.yaw);
    EXPECT_NEAR(*r.misalignment_deg.roll, t.m.roll_deg, 1e-6);
    EXPECT_NEAR(*r.misalignment_deg.pitch, t.m.pitch_deg, 1e-6);
    EXPECT_NEAR(*r.misalignment_deg.yaw, t.m.heading_deg, 1e-6);
    EXPECT_EQ(*r.raw_deg.roll, *r.misalignment_deg.roll);
  }
}

TEST(Method1RateTable, UncertaintyFollowsThePose) {
  rm::SensorSpec spec;
  const rm::ReadingUncertainty u = rm::reading_uncertainty(spec);
  EXPECT_NEAR(u.level_bias_deg, 0.00573, 1e-5);   // 100 ug
  EXPECT_NEAR(u.heading_bias_deg, 0.0467, 5e-4);  // 0.01 deg/h at 35 deg + east accel term
  // Level poses: roll and pitch level-limited, yaw heading-limited.
  const auto level = rm::method1_rate_table(rm::dcm_from_euler({180, 0, 0}),
                                            rm::dcm_from_euler({180, 0, 0}), spec);
  EXPECT_NEAR(*level.uncertainty_deg.roll, u.level_deg(), 1e-12);
  EXPECT_NEAR(*level.uncertainty_deg.yaw, u.heading_deg(), 1e-12);
  // Standing pose: the housing yaw axis is horizontal, so yaw is level-limited.
  const auto standing =
      rm::method1_rate_table(rm::dcm_from_euler({0, 90, 0}), rm::dcm_from_euler({0, 90, 0}), spec);
  EXPECT_NEAR(*standing.uncertainty_deg.yaw, u.level_deg(), 1e-12);
  EXPECT_NEAR(*standing.uncertainty_deg.roll, u.heading_deg(), 1e-12);
}

TEST(Method1RateTable, TablePoseKnowledgeAddsOnEveryAxis) {
  rm::SensorSpec spec;
  const auto pose = rm::dcm_from_euler({180, 0, 0});
  const auto sensor_only = rm::method1_rate_table(pose, pose, spec);
  spec.table_pose_sigma_deg = 0.003;
  const auto with_table = rm::method1_rate_table(pose, pose, spec);
  EXPECT_NEAR(*with_table.uncertainty_deg.roll,
              std::hypot(*sensor_only.uncertainty_deg.roll, 0.003), 1e-12);
  EXPECT_NEAR(*with_table.uncertainty_deg.yaw, std::hypot(*sensor_only.uncertainty_deg.yaw, 0.003),
              1e-12);
}

// Rolling about the inner axis leaves only the mount riding with the housing; a turn about the
// vertical (method 2) carries the middle and inner axes along: the whole pose error.
TEST(Reversals, TablePoseTermIsWhatTurnsWithTheHousing) {
  rm::SensorSpec spec;
  const auto m4 = [&] { return rm::method4_roll_reversal({0, 0.02, 10}, {180, 0.0, 10.04}, spec); };
  const auto m2 = [&] {
    return rm::method2_level_reversal({0.1, -0.05, 10}, {0.08, -0.01, 190}, spec);
  };
  const auto sensor_only_4 = m4(), sensor_only_2 = m2();
  spec.table_pose_sigma_deg = 0.003;
  spec.table_mount_sigma_deg = 0.002;
  const auto split_4 = m4(), split_2 = m2();
  EXPECT_NEAR(*split_4.uncertainty_deg.pitch,
              std::hypot(*sensor_only_4.uncertainty_deg.pitch, 0.002), 1e-12);
  EXPECT_NEAR(*split_4.uncertainty_deg.yaw, std::hypot(*sensor_only_4.uncertainty_deg.yaw, 0.002),
              1e-12);
  EXPECT_NEAR(*split_2.uncertainty_deg.roll, std::hypot(*sensor_only_2.uncertainty_deg.roll, 0.003),
              1e-9);
  spec.table_mount_sigma_deg.reset();  // unset: all of the pose error
  EXPECT_NEAR(*m4().uncertainty_deg.pitch, std::hypot(*sensor_only_4.uncertainty_deg.pitch, 0.003),
              1e-12);
  spec.table_mount_sigma_deg = 0.01;  // more than the whole: clamped to it
  EXPECT_NEAR(*m4().uncertainty_deg.pitch, std::hypot(*sensor_only_4.uncertainty_deg.pitch, 0.003),
              1e-12);
}

TEST(Method2LevelReversal, RecoversRollPitchWithinSecondOrderBound) {
  std::mt19937_64 rng(21);
  std::uniform_real_distribution<double> tilt(-0.2, 0.2), heading(0, 360);
  for (int i = 0; i < 1000; ++i) {
    const Truth t = random_truth(rng);
    const double tr = tilt(rng), tp = tilt(rng), h = heading(rng);
    const Eigen::Matrix3d a = plate(tr, tp) * rm::rot_z(rm::deg_to_rad(h));
    const Eigen::Matrix3d b = plate(tr, tp) * rm::rot_z(rm::deg_to_rad(h + 180));
    const auto r = rm::method2_level_reversal(rm::euler_from_dcm(t.measured(a)),
                                              rm::euler_from_dcm(t.measured(b)));
    EXPECT_EQ(r.method, "level-reversal");
    EXPECT_FALSE(r.misalignment_deg.yaw);
    EXPECT_FALSE(r.uncertainty_deg.yaw);
    const double bound = second_order_bound_deg(max_abs(t.m) + 0.3);
    EXPECT_NEAR(*r.misalignment_deg.roll, t.m.roll_deg, bound);
    EXPECT_NEAR(*r.misalignment_deg.pitch, t.m.pitch_deg, bound);
    EXPECT_NEAR(*r.raw_deg.roll, -*r.misalignment_deg.roll, 0);
    // The plate tilt, in the housing axes of the first reading.
    const rm::Euler housing_a = rm::euler_from_dcm(a);
    EXPECT_NEAR(r.extra.at(0).value_deg, housing_a.roll_deg, bound);
    EXPECT_NEAR(r.extra.at(1).value_deg, housing_a.pitch_deg, bound);
  }
}

TEST(Method2LevelReversal, WorkedExampleAndUncertainty) {
  const auto r = rm::method2_level_reversal({0.12, -0.05, 10}, {0.08, -0.01, 190});
  EXPECT_NEAR(*r.raw_deg.roll, 0.10, 1e-12);
  EXPECT_NEAR(*r.raw_deg.pitch, -0.03, 1e-12);
  EXPECT_NEAR(*r.misalignment_deg.roll, -0.10, 1e-12);
  EXPECT_NEAR(r.extra[0].value_deg, 0.02, 1e-12);
  EXPECT_NEAR(r.extra[1].value_deg, -0.02, 1e-12);
  // The accelerometer bias does not cancel: the uncertainty is at least bias/g.
  EXPECT_GE(*r.uncertainty_deg.roll, 0.00573);
  EXPECT_LT(r.extra[0].uncertainty_deg, 0.001);
  // Upside down on the plate (roll near 180): averaged on the circle.
  const auto u = rm::method2_level_reversal({179.9, 0, 0}, {-179.9, 0, 180});
  EXPECT_NEAR(std::abs(*u.raw_deg.roll), 180, 1e-9);
}

TEST(Method3StandingReversal, RecoversYawWithinSecondOrderBound) {
  std::mt19937_64 rng(31);
  std::uniform_real_distribution<double> tilt(-0.2, 0.2), heading(0, 360);
  for (bool x_up : {true, false}) {
    for (int i = 0; i < 500; ++i) {
      const Truth t = random_truth(rng);
      const double tr = tilt(rng), tp = tilt(rng), h = heading(rng);
      const Eigen::Matrix3d stand = rm::rot_y(rm::deg_to_rad(x_up ? 90 : -90));
      const Eigen::Matrix3d a = plate(tr, tp) * rm::rot_z(rm::deg_to_rad(h)) * stand;
      const Eigen::Matrix3d b = plate(tr, tp) * rm::rot_z(rm::deg_to_rad(h + 180)) * stand;
      const auto r = rm::method3_standing_reversal(rm::quaternion_from_dcm(t.measured(a)),
                                                   rm::quaternion_from_dcm(t.measured(b)), x_up);
      EXPECT_EQ(r.method, "standing-reversal");
      EXPECT_FALSE(r.misalignment_deg.roll);
      EXPECT_FALSE(r.misalignment_deg.pitch);
      EXPECT_NEAR(*r.misalignment_deg.yaw, t.m.heading_deg,
                  second_order_bound_deg(max_abs(t.m) + 0.3));
      EXPECT_NEAR(*r.raw_deg.yaw, -*r.misalignment_deg.yaw, 0);
      EXPECT_LT(rm::x_off_vertical_deg(t.measured(a)), 2.0);
    }
  }
}

TEST(Method4RollReversal, RecoversPitchYawWithinSecondOrderBound) {
  std::mt19937_64 rng(41);
  std::uniform_real_distribution<double> small(-0.3, 0.3), heading(0, 360);
  for (double start_roll : {0.0, 180.0, 30.0}) {
    for (int i = 0; i < 500; ++i) {
      const Truth t = random_truth(rng);
      const double h = heading(rng), p = small(rng), r0 = start_roll + small(rng);
      const Eigen::Matrix3d a = rm::dcm_from_euler({r0, p, h});
      const Eigen::Matrix3d b = rm::dcm_from_euler({r0 + 180, p, h});
      const auto r = rm::method4_roll_reversal(rm::euler_from_dcm(t.measured(a)),
                                               rm::euler_from_dcm(t.measured(b)));
      EXPECT_EQ(r.method, "roll-reversal");
      EXPECT_FALSE(r.misalignment_deg.roll);
      const double bound = second_order_bound_deg(max_abs(t.m) + 0.3);
      EXPECT_NEAR(*r.misalignment_deg.pitch, t.m.pitch_deg, bound) << "start roll " << r0;
      EXPECT_NEAR(*r.misalignment_deg.yaw, t.m.heading_deg, bound) << "start roll " << r0;
      EXPECT_NEAR(r.extra[0].value_deg, p, bound);
    }
  }
}

// The level reversal reads C_b^box; the canonical angles are those of C_box^b. Their roll and
// pitch differ by products with the unseen yaw: the reported sigma carries it with the yaw
// uniform inside the limit, so |error| <= sqrt(3) * that term (+ third order), and at the limit
// the term is needed. Method 4 needs none: its roll rotation removes the product.
TEST(ReversalSecondOrder, UncertaintyCoversTheUnseenAxis) {
  rm::SensorSpec quiet;
  quiet.accel_bias_ug = quiet.gyro_bias_dph = quiet.attitude_noise_deg = 0;
  quiet.accel_noise_ug_rthz = quiet.gyro_arw_deg_rthr = 0;
  const double third = 2e-4;
  std::mt19937_64 rng(51);
  for (int i = 0; i < 500; ++i) {
    const Truth t = random_truth(rng, 0.95);
    const auto r2 = rm::method2_level_reversal(
        rm::euler_from_dcm(t.measured(rm::dcm_from_euler({0, 0, 0}))),
        rm::euler_from_dcm(t.measured(rm::dcm_from_euler({0, 0, 180}))), quiet, 1.0);
    EXPECT_LE(std::abs(*r2.misalignment_deg.roll - t.m.roll_deg),
              std::sqrt(3.0) * *r2.uncertainty_deg.roll + third);
    EXPECT_LE(std::abs(*r2.misalignment_deg.pitch - t.m.pitch_deg),
              std::sqrt(3.0) * *r2.uncertainty_deg.pitch + third);
    const auto r4 = rm::method4_roll_reversal(
        rm::euler_from_dcm(t.measured(rm::dcm_from_euler({0, 0, 0}))),
        rm::euler_from_dcm(t.measured(rm::dcm_from_euler({180, 0, 0}))), quiet);
    EXPECT_NEAR(*r4.misalignment_deg.pitch, t.m.pitch_deg, third);
    EXPECT_NEAR(*r4.misalignment_deg.yaw, t.m.heading_deg, third);
  }
  const Truth corner{{0.9, 0.9, 0.9}};
  auto level = [&](double limit) {
    return rm::method2_level_reversal(
        rm::euler_from_dcm(corner.measured(rm::dcm_from_euler({0, 0, 0}))),
        rm::euler_from_dcm(corner.measured(rm::dcm_from_euler({0, 0, 180}))), quiet, limit);
  };
  EXPECT_GT(std::abs(*level(1.0).misalignment_deg.roll - 0.9), 0.01);  // 0.9 deg * 0.9 deg in rad
  EXPECT_GT(*level(1.0).uncertainty_deg.roll, 0.008);
  EXPECT_EQ(*level(0.0).uncertainty_deg.roll, 0.0);
}

TEST(Method4RollReversal, HeadingBiasCancelsOnlyAlongTheRollAxis) {
  rm::SensorSpec spec;
  const auto north = rm::method4_roll_reversal({0, 0, 0}, {180, 0, 0}, spec);
  const auto east = rm::method4_roll_reversal({0, 0, 90}, {180, 0, 90}, spec);
  const rm::ReadingUncertainty u = rm::reading_uncertainty(spec);
  EXPECT_GT(*north.uncertainty_deg.yaw, u.heading_bias_deg);
  EXPECT_LT(*east.uncertainty_deg.yaw, u.heading_bias_deg / 2);
  EXPECT_NEAR(*north.uncertainty_deg.pitch, u.level_noise_deg / std::sqrt(2.0), 1e-12);
}

// One alignment for both readings (a navigating INS): the alignment's errors cancel, what is
// left is each capture's averaging noise and the drift between the readings. Two alignments (or
// not known, the default) keep the model of an INS that aligns again in between.
TEST(Method4RollReversal, OneAlignmentLeavesTheAveragingNoiseAndTheDrift) {
  rm::SensorSpec spec;
  spec.capture_s = 3;
  spec.table_pose_sigma_deg = 0;
  const rm::Euler a{0, 0.05, 30}, b{180, -0.05, 30.1};
  const auto unknown = rm::method4_roll_reversal(a, b, spec);
  const auto two = rm::method4_roll_reversal(a, b, spec, {.same_alignment = false});
  const auto one =
      rm::method4_roll_reversal(a, b, spec, {.same_alignment = true, .seconds_apart = 50});
  // The values do not depend on the model.
  EXPECT_EQ(*one.misalignment_deg.pitch, *unknown.misalignment_deg.pitch);
  EXPECT_EQ(*one.misalignment_deg.yaw, *unknown.misalignment_deg.yaw);
  EXPECT_EQ(*two.uncertainty_deg.yaw, *unknown.uncertainty_deg.yaw);
  EXPECT_EQ(*two.uncertainty_deg.pitch, *unknown.uncertainty_deg.pitch);
  // By hand: n = 0.002 / sqrt(100 * 3); d^2 = (0.01 * 50/3600)^2 + 0.002^2 * 50/3600.
  const double n = 0.002 / std::sqrt(300.0);
  const double h = 50.0 / 3600;
  const double d2 = std::pow(0.01 * h, 2) + std::pow(0.002, 2) * h;
  const double expected = std::sqrt(n * n / 2 + d2 / 4);
  EXPECT_NEAR(expected, 1.593e-4, 1e-7);
  EXPECT_NEAR(*one.uncertainty_deg.pitch, expected, 1e-12);
  EXPECT_NEAR(*one.uncertainty_deg.yaw, expected, 1e-12);
  // The conservative model, by hand: heading bias (gyro and east accel) over 1 - (x.E)^2 plus
  // the heading noise (averaging and ARW over the 300 s alignment) halved.
  const double rate = 15.041067 * std::cos(35 * rm::kPi / 180);
  const double bias2 = std::pow(0.01 / rate * 180 / rm::kPi, 2) +
                       std::pow(100e-6 * std::tan(35 * rm::kPi / 180) * 180 / rm::kPi, 2);
  const double noise2 = n * n + std::pow(0.002 / std::sqrt(300.0 / 3600) / rate * 180 / rm::kPi, 2);
  const double x_east = std::sin(30 * rm::kPi / 180) * std::cos(0.05 * rm::kPi / 180);
  EXPECT_NEAR(*unknown.uncertainty_deg.yaw, std::sqrt(bias2 * (1 - x_east * x_east) + noise2 / 2),
              1e-9);
  EXPECT_GT(*unknown.uncertainty_deg.yaw, 0.03);
  EXPECT_LT(*one.uncertainty_deg.yaw, *unknown.uncertainty_deg.yaw / 100);
  // Readings taken together drift nothing; the table term adds as before.
  const auto together = rm::method4_roll_reversal(a, b, spec, {.same_alignment = true});
  EXPECT_NEAR(*together.uncertainty_deg.yaw, n / std::sqrt(2.0), 1e-12);
  spec.table_pose_sigma_deg = 0.003;
  const auto table =
      rm::method4_roll_reversal(a, b, spec, {.same_alignment = true, .seconds_apart = 50});
  EXPECT_NEAR(*table.uncertainty_deg.yaw, std::hypot(expected, 0.003), 1e-12);
  // A time that is not a number cannot narrow anything: the conservative model.
  const auto nan = rm::method4_roll_reversal(
      a, b, spec, {.same_alignment = true, .seconds_apart = std::nan("")});
  EXPECT_GT(*nan.uncertainty_deg.yaw, 0.03);
}

// Applying each method's result as compensation drives the residual to ~0; applying it with the
// wrong sign doubles it.
TEST(SignConvention, CompensationWithEachMethodRemovesTheMisalignment) {
  const Truth t{{0.3, -0.2, 0.25}};
  const double total = rm::rotation_angle_deg(t.c_box_b(), Eigen::Matrix3d::Identity());
  auto residual = [&](const Eigen::Matrix3d& pose, const rm::Euler& m) {
    return rm::rotation_angle_deg(rm::compensate(t.measured(pose), m), pose);
  };
  auto flip = [](const rm::Euler& e) {
    return rm::Euler{-e.roll_deg, -e.pitch_deg, -e.heading_deg};
  };
  // Method 1: all three axes.
  const Eigen::Matrix3d pose = rm::dcm_from_euler({180, 0, 0});
  const auto r1 = rm::method1_rate_table(pose, t.measured(pose));
  const rm::Euler m1{*r1.misalignment_deg.roll, *r1.misalignment_deg.pitch,
                     *r1.misalignment_deg.yaw};
  EXPECT_LT(residual(pose, m1), 1e-9);
  EXPECT_NEAR(residual(pose, flip(m1)), 2 * total, 1e-3);
  const rm::Euler raw1{*r1.raw_deg.roll, *r1.raw_deg.pitch, *r1.raw_deg.yaw};
  EXPECT_LT(residual(pose, raw1), 1e-9);  // method 1's raw value is canonical

  // Methods 2, 3, 4 combined (each contributes its observable axes).
  const Eigen::Matrix3d level_a = rm::dcm_from_euler({0, 0, 30});
  const Eigen::Matrix3d level_b = rm::dcm_from_euler({0, 0, 210});
  const auto r2 = rm::method2_level_reversal(rm::euler_from_dcm(t.measured(level_a)),
                                             rm::euler_from_dcm(t.measured(level_b)));
  const Eigen::Matrix3d stand_a = rm::dcm_from_euler({0, 90, 0});
  const Eigen::Matrix3d stand_b = rm::rot_z(rm::kPi) * stand_a;
  const auto r3 = rm::method3_standing_reversal(rm::quaternion_from_dcm(t.measured(stand_a)),
                                                rm::quaternion_from_dcm(t.measured(stand_b)));
  const auto r4 =
      rm::method4_roll_reversal(rm::euler_from_dcm(t.measured(rm::dcm_from_euler({0, 0, 0}))),
                                rm::euler_from_dcm(t.measured(rm::dcm_from_euler({180, 0, 0}))));
  const rm::Euler m_rev{*r2.misalignment_deg.roll, *r4.misalignment_deg.pitch,
                        *r3.misalignment_deg.yaw};
  EXPECT_LT(residual(level_a, m_rev), 2e-3);  // second order only
  EXPECT_NEAR(residual(level_a, flip(m_rev)), 2 * total, 5e-3);
  // Using the raw (sensor-relative) values directly is the wrong sign: it doubles the error.
  const rm::Euler raw_rev{*r2.raw_deg.roll, *r4.raw_deg.pitch, *r3.raw_deg.yaw};
  EXPECT_NEAR(residual(level_a, raw_rev), 2 * total, 5e-3);
  EXPECT_NEAR(*r4.misalignment_deg.yaw, *r3.misalignment_deg.yaw, 2e-3);  // methods agree
  EXPECT_NEAR(*r4.misalignment_deg.pitch, *r2.misalignment_deg.pitch, 2e-3);
}

TEST(Compensation, InverseRoundTripAndWorkedExample) {
  const rm::Euler m{0.1, -0.05, 0.2};
  const rm::Euler sensor{179.9, 0.05, 0.2};
  const rm::Euler housing = rm::compensate(sensor, m);
  const rm::Euler back = rm::uncompensate(housing, m);
  EXPECT_NEAR(rm::angle_difference(back.roll_deg, sensor.roll_deg), 0, 1e-9);
  EXPECT_NEAR(back.pitch_deg, sensor.pitch_deg, 1e-9);
  EXPECT_NEAR(rm::angle_difference(back.heading_deg, sensor.heading_deg), 0, 1e-9);
  const Eigen::Quaterniond q = rm::compensate(rm::quaternion_from_euler(sensor), m);
  EXPECT_LT(rm::rotation_angle_deg(q, rm::quaternion_from_euler(housing)), 1e-9);
}

TEST(ReversalCheck, MeasuresDistanceFromTheHalfTurn) {
  const auto v = rm::check_reversal(rm::ReversalAxis::vertical, rm::dcm_from_euler({0, 0, 10}),
                                    rm::dcm_from_euler({0, 0, 187}));
  EXPECT_NEAR(v.deviation_deg, 3.0, 1e-9);
  EXPECT_EQ(rm::classify_reversal(v), rm::ReversalVerdict::warn);
  EXPECT_EQ(rm::classify_reversal(v, 5, 10), rm::ReversalVerdict::ok);
  EXPECT_EQ(rm::classify_reversal(v, 1, 2), rm::ReversalVerdict::refuse);
  EXPECT_NE(v.description.find("177.000"), std::string::npos) << v.description;
  // Rolled instead of turned: far from a vertical reversal, a perfect housing-x reversal.
  const Eigen::Matrix3d a = rm::dcm_from_euler({0, 0, 40});
  const Eigen::Matrix3d b = rm::dcm_from_euler({180, 0, 40});
  EXPECT_GT(rm::check_reversal(rm::ReversalAxis::vertical, a, b).deviation_deg, 170);
  EXPECT_LT(rm::check_reversal(rm::ReversalAxis::housing_x, a, b).deviation_deg, 1e-9);
  // Standing pair turned about the vertical.
  const Eigen::Matrix3d s = rm::dcm_from_euler({0, 90, 0});
  EXPECT_LT(rm::check_reversal(rm::ReversalAxis::vertical, s, rm::rot_z(rm::kPi) * s).deviation_deg,
            1e-9);
  EXPECT_NEAR(rm::x_off_vertical_deg(rm::dcm_from_euler({0, 88, 0})), 2.0, 1e-9);
  rm::ReversalCheck nan_check;
  nan_check.deviation_deg = std::nan("");
  EXPECT_EQ(rm::classify_reversal(nan_check), rm::ReversalVerdict::refuse);
}

TEST(MisalignmentLimit, RefusesAMountingFault) {
  EXPECT_TRUE(rm::check_misalignment_limit({0.5, -0.9, std::nullopt}));
  auto r = rm::check_misalignment_limit({0.5, -1.3, std::nullopt});
  ASSERT_FALSE(r);
  EXPECT_TRUE(r.error() == rig::Errc::out_of_range);
  EXPECT_NE(r.error().message().find("pitch misalignment -1.300"), std::string::npos);
  EXPECT_FALSE(rm::check_misalignment_limit({std::nullopt, std::nullopt, 0.3}, 0.2));
}

// The turn of a reversal by hand: e and the tilt of the axis it turned about, from the pair alone
// (the misalignment and the INS's heading error ride along with both readings).
TEST(VerticalTurn, GivesTheTurnsErrorAndTheFixturesTiltButNotTheMisalignment) {
  const Eigen::Matrix3d plate = rm::dcm_from_euler({0.1, 0, 30});  // its normal 0.1 deg off
  const Eigen::Matrix3d c_box_b = rm::dcm_from_euler({0.5, -0.7, 0.9});
  const Eigen::Matrix3d ins_error = rm::dcm_from_euler({0.004, -0.003, 0.05});
  for (double turn : {184.0, 176.0}) {
    const auto t = rm::vertical_turn(
        ins_error * plate * rm::dcm_from_euler({0, 0, 0}) * c_box_b.transpose(),
        ins_error * plate * rm::dcm_from_euler({0, 0, turn}) * c_box_b.transpose());
    EXPECT_NEAR(t.turn_error_deg, 4, 1e-9) << turn;
    EXPECT_NEAR(t.axis_tilt_deg, 0.1, 0.006) << turn;  // the level error (0.005 deg) tilts it
    EXPECT_NEAR(t.leak_deg(), t.axis_tilt_deg * std::sin(2 * rm::kPi / 180), 1e-12);
  }
  // Standing on its rear face: the same turn about the plate's normal.
  const auto s = rm::vertical_turn(plate * rm::dcm_from_euler({0, 90, 0}),
                                   plate * rm::dcm_from_euler({0, 90, 183}));
  EXPECT_NEAR(s.turn_error_deg, 3, 1e-9);
  EXPECT_NEAR(s.axis_tilt_deg, 0.1, 1e-9);
  // A perfect half turn on a level plate: no leak.
  EXPECT_NEAR(
      rm::vertical_turn(rm::dcm_from_euler({0, 0, 10}), rm::dcm_from_euler({0, 0, 190})).leak_deg(),
      0, 1e-12);
}
