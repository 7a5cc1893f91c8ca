#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "rig/math/compensation.hpp"
#include "rig/math/multipose.hpp"
#include "rig/math/table_kinematics.hpp"

namespace rm = rig::math;

namespace {

struct Truth {
  Eigen::Vector3d m_rv;    // rotation vector of C_box^b, rad
  Eigen::Vector3d bias_g;  // accelerometer bias / g, sensor axes
  Eigen::Vector2d tilt;    // base tilt about north, east, rad
  Eigen::Matrix3d c_box_b() const {
    return rm::quaternion_from_rotation_vector(m_rv).toRotationMatrix();
  }
  rm::Euler m() const { return rm::euler_from_dcm(c_box_b()); }
  Eigen::Matrix3d tilt_dcm() const {
    return rm::quaternion_from_rotation_vector(Eigen::Vector3d(tilt.x(), tilt.y(), 0))
        .toRotationMatrix();
  }
};

Truth random_truth(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> mis(-1, 1), bias(-300e-6, 300e-6), tilt(-0.1, 0.1);
  Truth t;
  // Misalignment up to 1 deg per Euler axis.
  const Eigen::Matrix3d c = rm::dcm_from_euler({mis(rng), mis(rng), mis(rng)});
  t.m_rv = rm::rotation_vector(rm::quaternion_from_dcm(c));
  t.bias_g = {bias(rng), bias(rng), bias(rng)};
  t.tilt = {rm::deg_to_rad(tilt(rng)), rm::deg_to_rad(tilt(rng))};
  return t;
}

// What the INS reports at a nominal pose: true pose = tilt * nominal; its level follows the
// specific force including bias (plus level noise), its heading the truth (plus noise).
Eigen::Matrix3d ins_reading(const Truth& t, const Eigen::Matrix3d& nominal, std::mt19937_64& rng,
                            double level_sigma_deg, double heading_sigma_deg) {
  std::normal_distribution<double> unit(0, 1);
  const Eigen::Matrix3d c_b_n_true = t.tilt_dcm() * nominal * t.c_box_b().transpose();
  const Eigen::Vector3d down_true = c_b_n_true.transpose() * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d down_sensed = (down_true - t.bias_g).normalized();
  // Rotate the true attitude so that its down matches the sensed one (smallest rotation).
  const Eigen::Quaterniond level_fix = Eigen::Quaterniond::FromTwoVectors(down_sensed, down_true);
  Eigen::Matrix3d measured = c_b_n_true * level_fix.toRotationMatrix();
  // Noise: level about N and E, heading about D (nav frame).
  const Eigen::Vector3d phi(rm::deg_to_rad(level_sigma_deg) * unit(rng),
                            rm::deg_to_rad(level_sigma_deg) * unit(rng),
                            rm::deg_to_rad(heading_sigma_deg) * unit(rng));
  return rm::quaternion_from_rotation_vector(phi).toRotationMatrix() * measured;
}

std::vector<Eigen::Matrix3d> six_gravity_poses(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> heading(0, 360);
  const rm::Euler poses[] = {{0, 0, 0},   {180, 0, 0}, {0, 90, 0},
                             {0, -90, 0}, {90, 0, 0},  {-90, 0, 0}};
  std::vector<Eigen::Matrix3d> out;
  for (auto p : poses) {
    p.heading_deg = heading(rng);
    out.push_back(rm::dcm_from_euler(p));
  }
  return out;
}

bool contains(const std::vector<std::string>& v, const std::string& s) {
  return std::find(v.begin(), v.end(), s) != v.end();
}

}  // namespace

TEST(MultiPose, RecoversEverythingNoiseFree) {
  std::mt19937_64 rng(101);
  for (int trial = 0; trial < 200; ++trial) {
    const Truth t = random_truth(rng);
    std::vector<rm::PoseObservation> obs;
    for (const auto& pose : six_gravity_poses(rng))
      obs.push_back({pose, ins_reading(t, pose, rng, 0, 0), std::nullopt, std::nullopt});
    auto r = rm::estimate_multipose(obs);
    ASSERT_TRUE(r) << r.error().message();
    EXPECT_TRUE(r->unobservable.empty());
    EXPECT_EQ(r->method.method, "multi-pose");
    const rm::Euler m = t.m();
    EXPECT_NEAR(*r->method.misalignment_deg.roll, m.roll_deg, 1e-6);
    EXPECT_NEAR(*r->method.misalignment_deg.pitch, m.pitch_deg, 1e-6);
    EXPECT_NEAR(*r->method.misalignment_deg.yaw, rm::wrap_180(m.heading_deg), 1e-6);
    for (int a = 0; a < 3; ++a)
      EXPECT_NEAR(*r->accel_bias_ug[a], t.bias_g(a) * 1e6, 1e-3);
    EXPECT_NEAR(*r->base_tilt_deg[0], rm::rad_to_deg(t.tilt.x()), 1e-6);
    EXPECT_NEAR(*r->base_tilt_deg[1], rm::rad_to_deg(t.tilt.y()), 1e-6);
    EXPECT_LT(r->rms_residual_deg, 1e-8);
    EXPECT_LT(r->iterations, 8);
    // Sign pinned: compensating with the estimate removes the misalignment.
    const rm::Euler est{*r->method.misalignment_deg.roll, *r->method.misalignment_deg.pitch,
                        *r->method.misalignment_deg.yaw};
    const Eigen::Matrix3d sensor = rm::dcm_from_euler({10, 20, 30}) * t.c_box_b().transpose();
    EXPECT_LT(rm::rotation_angle_deg(rm::compensate(sensor, est), rm::dcm_from_euler({10, 20, 30})),
              1e-6);
  }
}

TEST(MultiPose, ErrorsInsideTheirOwnTwoSigmaBoundIn95Percent) {
  std::mt19937_64 rng(202);
  const double level_sigma = 0.002;
  int inside = 0, total = 0, inside_tilt = 0;
  for (int trial = 0; trial < 1000; ++trial) {
    const Truth t = random_truth(rng);
    std::vector<rm::PoseObservation> obs;
    for (const auto& pose : six_gravity_poses(rng))
      obs.push_back({pose, ins_reading(t, pose, rng, level_sigma, 0), std::nullopt, std::nullopt});
    rm::MultiPoseOptions options;
    options.level_sigma_deg = level_sigma;
    auto r = rm::estimate_multipose(obs, options);
    ASSERT_TRUE(r);
    ASSERT_TRUE(r->unobservable.empty());
    const rm::Euler m = t.m();
    const double err[3] = {*r->method.misalignment_deg.roll - m.roll_deg,
                           *r->method.misalignment_deg.pitch - m.pitch_deg,
                           *r->method.misalignment_deg.yaw - rm::wrap_180(m.heading_deg)};
    const double sig[3] = {*r->method.uncertainty_deg.roll, *r->method.uncertainty_deg.pitch,
                           *r->method.uncertainty_deg.yaw};
    for (int a = 0; a < 3; ++a) {
      inside += std::abs(err[a]) <= 2 * sig[a];
      ++total;
    }
    inside_tilt += std::abs(*r->base_tilt_deg[0] - rm::rad_to_deg(t.tilt.x())) <=
                   2 * *r->base_tilt_sigma_deg[0];
  }
  const double fraction = static_cast<double>(inside) / total;
  EXPECT_GE(fraction, 0.95);
  EXPECT_LE(fraction, 0.99);  // and the bound is not inflated
  EXPECT_GE(inside_tilt / 1000.0, 0.94);
}

TEST(MultiPose, OnlyLevelPosesLeaveYawAndVerticalBiasUnobservable) {
  std::mt19937_64 rng(303);
  const Truth t = random_truth(rng);
  std::vector<rm::PoseObservation> obs;
  for (const rm::Euler p :
       {rm::Euler{0, 0, 0}, rm::Euler{180, 0, 0}, rm::Euler{0, 0, 90}, rm::Euler{180, 0, 200}})
    obs.push_back({rm::dcm_from_euler(p), ins_reading(t, rm::dcm_from_euler(p), rng, 0, 0),
                   std::nullopt, std::nullopt});
  auto r = rm::estimate_multipose(obs);
  ASSERT_TRUE(r);
  EXPECT_TRUE(contains(r->unobservable, "yaw"));
  EXPECT_TRUE(contains(r->unobservable, "accel_bias_z"));
  EXPECT_EQ(r->unobservable.size(), 2u);
  EXPECT_FALSE(r->method.misalignment_deg.yaw);
  EXPECT_FALSE(r->method.uncertainty_deg.yaw);
  EXPECT_FALSE(r->accel_bias_ug[2]);
  EXPECT_NEAR(*r->method.misalignment_deg.roll, t.m().roll_deg, 2e-3);
  EXPECT_NEAR(*r->method.misalignment_deg.pitch, t.m().pitch_deg, 2e-3);

  // Heading observations make yaw observable again (gyro-limited).
  for (auto& o : obs) {
    o.heading_sigma_deg = 0.05;
    o.c_b_n_measured = ins_reading(t, o.c_box_n, rng, 0, 0);
  }
  auto h = rm::estimate_multipose(obs);
  ASSERT_TRUE(h);
  EXPECT_FALSE(contains(h->unobservable, "yaw"));
  EXPECT_NEAR(*h->method.misalignment_deg.yaw, rm::wrap_180(t.m().heading_deg), 2e-3);
  EXPECT_NEAR(*h->method.uncertainty_deg.yaw, 0.05 / 2, 0.01);  // 4 headings of 0.05
}

TEST(MultiPose, NoOppositePosesCannotSeparateBiasFromMisalignment) {
  std::mt19937_64 rng(404);
  const Truth t = random_truth(rng);
  std::vector<rm::PoseObservation> obs;
  for (double h : {0.0, 90.0, 180.0, 270.0}) {
    const Eigen::Matrix3d pose = rm::dcm_from_euler({0, 0, h});
    obs.push_back({pose, ins_reading(t, pose, rng, 0, 0), std::nullopt, std::nullopt});
  }
  auto r = rm::estimate_multipose(obs);
  ASSERT_TRUE(r);
  for (const char* name : {"roll", "pitch", "yaw", "accel_bias_x", "accel_bias_y", "accel_bias_z"})
    EXPECT_TRUE(contains(r->unobservable, name)) << name;
  EXPECT_FALSE(r->method.misalignment_deg.roll);
  // The base tilt is still seen (the housing turns under it), up to second-order terms of the
  // misalignment and bias left out of the solve.
  ASSERT_TRUE(r->base_tilt_deg[0]);
  EXPECT_NEAR(*r->base_tilt_deg[0], rm::rad_to_deg(t.tilt.x()), 5e-4);
  // Without bias estimation, the same poses give roll and pitch (bias absorbed in them).
  rm::MultiPoseOptions no_bias;
  no_bias.estimate_accel_bias = false;
  auto nb = rm::estimate_multipose(obs, no_bias);
  ASSERT_TRUE(nb);
  EXPECT_TRUE(nb->method.misalignment_deg.roll && nb->method.misalignment_deg.pitch);
  EXPECT_FALSE(nb->accel_bias_ug[0]);
}

TEST(MultiPose, RejectsBadInput) {
  EXPECT_FALSE(rm::estimate_multipose({}));
  rm::PoseObservation p;
  EXPECT_FALSE(rm::estimate_multipose({p}));
  rm::PoseObservation nan = p;
  nan.c_b_n_measured(0, 0) = std::nan("");
  EXPECT_FALSE(rm::estimate_multipose({p, nan}));
  rm::MultiPoseOptions bad;
  bad.level_sigma_deg = 0;
  EXPECT_FALSE(rm::estimate_multipose({p, p}, bad));
}
