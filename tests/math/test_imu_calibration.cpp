// The inertial-sensor calibration (rig/math/imu_model.hpp, imu_calibration.hpp, imu_window.hpp,
// docs/methods.md §8): against closed forms computed independently (fixtures/imu_fixtures.py,
// standard-library Python), random truths with noise (coverage of 2 sigma, counted over seeded
// trials), and designs that cannot observe everything.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <random>

#include "rig/math/imu_calibration.hpp"
#include "rig/math/imu_window.hpp"

namespace {

using namespace rig::math;

constexpr double kUg = 9.80665e-6;
constexpr double kDph = kPi / 180 / 3600;

Eigen::Vector3d v3(std::initializer_list<double> v) {
  auto it = v.begin();
  return {it[0], it[1], it[2]};
}

double value(const ImuFit& fit, const char* name) {
  auto p = fit.parameter(name);
  EXPECT_TRUE(p) << name;
  return p ? p->value : NAN;
}

// ---- the model -------------------------------------------------------------------------------

TEST(ImuModel, OutputAndCompensationAreInverse) {
  TriadErrors t;
  t.bias = {1e-4, -2e-4, 3e-4};
  t.scale_factor = {100e-6, -50e-6, 20e-6};
  t.scale_asymmetry = {10e-6, 0, -5e-6};
  t.misalignment(0, 1) = 50e-6;
  t.misalignment(2, 0) = -30e-6;
  for (const Eigen::Vector3d& in : {v3({1, 2, -3}), v3({-0.5, 0.1, 0.2})}) {
    const Eigen::Vector3d out = t.output(in);
    EXPECT_LT((t.compensate(out) - in).norm(), 1e-15);
    EXPECT_LT(
        (t.compensate_increment(t.output_increment(in * 0.005, 0.005), 0.005) - in * 0.005).norm(),
        1e-16);
  }
  // The sign convention of the header: N(x,y) = +50 urad, a rate about +y reads on x.
  TriadErrors n;
  n.misalignment(0, 1) = 50e-6;
  EXPECT_DOUBLE_EQ(n.output({0, 1, 0}).x(), 50e-6);
  // +100 ppm: 1.0001 times the input; the asymmetry adds for positive, subtracts for negative.
  TriadErrors s;
  s.scale_factor.x() = 100e-6;
  s.scale_asymmetry.x() = 10e-6;
  EXPECT_NEAR(s.output({1, 0, 0}).x(), 1.00011, 1e-15);
  EXPECT_NEAR(s.output({-1, 0, 0}).x(), -1.00009, 1e-15);
}

TEST(ImuModel, ComposeIsTheErrorsOfTheRawOutput) {
  TriadErrors c1, c2;
  c1.bias = {1e-3, 0, -1e-3};
  c1.scale_factor = {200e-6, 0, 0};
  c1.misalignment(1, 2) = 100e-6;
  c2.bias = {-1e-5, 2e-5, 0};
  c2.scale_factor = {-10e-6, 5e-6, 0};
  c2.misalignment(0, 2) = 7e-6;
  const TriadErrors total = compose(c1, c2);
  const Eigen::Vector3d x(0.3, -0.2, 1.1);
  // Raw output of an INS whose compensated output (with c1 applied) shows the errors c2:
  const Eigen::Vector3d raw = c1.output(c2.output(x));
  EXPECT_LT((total.output(x) - raw).norm(), 1e-15);
}

TEST(ImuModel, EarthModel) {
  EXPECT_NEAR(normal_gravity(0), 9.7803253359, 1e-9);
  EXPECT_NEAR(normal_gravity(90), 9.8321849379, 1e-9);
  EXPECT_NEAR(normal_gravity(35), 9.797336012949, 1e-9);  // fixtures/imu_fixtures.py
  EXPECT_NEAR(normal_gravity(35, 100) - normal_gravity(35), -3.086e-4, 1e-12);
  const Eigen::Vector3d w = earth_rate_ned(35);
  EXPECT_NEAR(w.norm(), 7.292115e-5, 1e-18);
  EXPECT_NEAR(w.x(), 5.97335e-5, 1e-9);
  EXPECT_NEAR(w.z(), -4.18258e-5, 1e-9);
}

// ---- closed forms (fixtures/imu_fixtures.py) ---------------------------------------------------

StaticPosition fixture_position(const char* name, Euler pose, Eigen::Vector3d f) {
  StaticPosition p;
  p.name = name;
  p.c_box_n = dcm_from_euler(pose);
  p.specific_force = f;
  p.specific_force_sigma.setConstant(1e-6);
  // Error-free gyros in the sensor axes: they see the housing misalignment of the readings below.
  p.angular_rate = dcm_from_euler({0.01, -0.02, 0.03}) * p.c_box_n.transpose() * earth_rate_ned(35);
  p.angular_rate_sigma.setConstant(1e-9);
  return p;
}

TEST(MultiPosition, SixPositionsGiveTheClosedFormForNoiseFreeData) {
  // Readings for bias (120, -80, 50) ug, sf (300, -200, 150) ppm, non-orthogonality yx 40,
  // zx -25, zy 60 urad, housing misalignment (0.01, -0.02, 0.03) deg, at g(35 deg).
  const std::vector<StaticPosition> six = {
      fixture_position("z_down", {0, 0, 0},
                       {0.0045968432108012131, 0.00092701054496118287, -9.7983145173993815}),
      fixture_position("z_up", {180, 0, 0},
                       {-0.0022432472108012127, -0.0024960745449623825, 9.7992951823993817}),
      fixture_position("x_down", {0, -90, 0},
                       {-9.7990964752850918, -0.0063052719819817558, -0.0026854702853855335}),
      fixture_position("x_up", {0, 90, 0},
                       {9.8014500712850907, 0.0047362079819817555, 0.0036661352853843334}),
      fixture_position("y_down", {90, 0, 0},
                       {0.006308806856636393, -9.7961593802935862, -0.0018078499272522752}),
      fixture_position("y_up", {-90, 0, 0},
                       {-0.0039552108566363936, 9.7945903162935846, 0.0027885149272510752})};
  MultiPositionOptions options;
  options.estimate_base_tilt = false;  // one heading: the tilt looks like a cross term
  auto r = estimate_multiposition(six, options);
  ASSERT_TRUE(r) << r.error().message();
  const ImuFit& f = r->fit;
  // The closed form: bias = mean of the six readings per axis; K(i, j) = (up_j - down_j)_i / 2g;
  // L, C by Gram-Schmidt of K's rows.
  EXPECT_NEAR(value(f, "accel_bias_x"), 120, 1e-6);
  EXPECT_NEAR(value(f, "accel_bias_y"), -80, 1e-6);
  EXPECT_NEAR(value(f, "accel_bias_z"), 50, 1e-6);
  EXPECT_NEAR(value(f, "accel_sf_x"), 300, 1e-6);
  EXPECT_NEAR(value(f, "accel_sf_y"), -200, 1e-6);
  EXPECT_NEAR(value(f, "accel_sf_z"), 150, 1e-6);
  EXPECT_NEAR(value(f, "accel_nonorth_yx"), 40, 1e-6);
  EXPECT_NEAR(value(f, "accel_nonorth_zx"), -25, 1e-6);
  EXPECT_NEAR(value(f, "accel_nonorth_zy"), 60, 1e-6);
  EXPECT_NEAR(value(f, "misalignment_roll"), 0.01, 1e-10);
  EXPECT_NEAR(value(f, "misalignment_pitch"), -0.02, 1e-10);
  EXPECT_NEAR(value(f, "misalignment_yaw"), 0.03, 1e-10);
  EXPECT_NEAR(r->accel.bias.x(), 120 * kUg, 1e-12);
  EXPECT_NEAR(r->accel.misalignment(1, 0), 40e-6, 1e-12);
  EXPECT_EQ(r->accel.misalignment(0, 1), 0);  // b is the accelerometers' own frame
  EXPECT_LT(f.chi2, 1e-12);
  EXPECT_EQ(f.residuals.size(), 12u);
  EXPECT_NEAR(f.residuals[0].value.norm(), 0, 1e-6);
  // Opposite positions: the normalised information matrix is the identity.
  EXPECT_NEAR(f.condition_number, 1, 1e-6);
}

RateRun fixture_run(const char* name, int orientation, Eigen::Vector3d axis, double rate,
                    int revolutions, Eigen::Vector3d out) {
  RateRun r;
  r.name = name;
  r.axis_box = axis;
  r.axis_n = Eigen::Vector3d::UnitZ();
  r.rate_dps = rate;
  r.duration_s = revolutions * 360 / std::abs(rate);
  r.angular_rate = out;
  r.angular_rate_sigma.setConstant(1e-10);
  r.orientation = orientation;
  return r;
}

TEST(RateTransfer, ClassicClosedFormForNoiseFreeData) {
  // About z (fixtures): sf 80 ppm, asymmetry 15 ppm, K xz 120, K yz -70 urad, bias
  // (0.003, -0.004, 0.002) deg/h.
  std::vector<RateRun> runs = {
      fixture_run("z+15", 0, Eigen::Vector3d::UnitZ(), 15, 1,
                  {3.1425451843929024e-05, -1.8342421883450227e-05, 0.2617824386104563}),
      fixture_run("z-15", 0, Eigen::Vector3d::UnitZ(), -15, 1,
                  {-3.1406401227866832e-05, 1.8309492408430688e-05, -0.2618582236351148}),
      fixture_run("z+60", 0, Eigen::Vector3d::UnitZ(), 60, 4,
                  {0.00012567323145162282, -7.3320293321271592e-05, 1.0472552148334273}),
      fixture_run("z-60", 0, Eigen::Vector3d::UnitZ(), -60, 4,
                  {-0.00012565418083556061, 7.3287363846252055e-05, -1.0473074379131839})};
  // x and y: an error-free gyro, to make the design complete.
  const double e = earth_rate_ned(35).z();
  for (int axis : {0, 1})
    for (double rate : {15.0, -15.0, 60.0, -60.0}) {
      const Eigen::Vector3d u = Eigen::Vector3d::Unit(axis);
      runs.push_back(fixture_run(axis ? "y" : "x", axis + 1, u, rate,
                                 rate == 15 || rate == -15 ? 1 : 4, (deg_to_rad(rate) + e) * u));
    }
  auto r = estimate_rate_transfer(runs, {});
  ASSERT_TRUE(r) << r.error().message();
  const ImuFit& f = r->fit;
  // Closed form: sf = (w+ - w-)/2w - 1 (less 2 a e), a and b from the sums at two rates.
  EXPECT_NEAR(value(f, "gyro_sf_z"), 79.999999999857963, 1e-5);
  EXPECT_NEAR(value(f, "gyro_asym_z"), 14.999999999975037, 1e-5);
  EXPECT_NEAR(value(f, "gyro_bias_o0_z"), 0.0020000000080718098, 1e-7);
  EXPECT_NEAR(value(f, "gyro_box_xz"), 120, 1e-5);
  EXPECT_NEAR(value(f, "gyro_box_yz"), -70, 1e-5);
  EXPECT_NEAR(value(f, "gyro_bias_o0_x"), 0.003, 1e-7);
  EXPECT_NEAR(value(f, "gyro_sf_x"), 0, 1e-5);
  EXPECT_NEAR(value(f, "gyro_box_xy"), 0, 1e-5);
  EXPECT_NEAR(r->scale_asymmetry.z(), 15e-6, 1e-11);
  // The sensors' scale factors, the rows' norms: x's row (1, 0, 120e-6) is 0.0072 ppm long.
  EXPECT_NEAR(value(f, "gyro_sensor_sf_z"), 79.999999999857963, 1e-5);
  EXPECT_NEAR(value(f, "gyro_sensor_sf_x"), 0.0072, 1e-5);
}

// ---- whole revolutions ------------------------------------------------------------------------

TEST(RateTransfer, WholeRevolutionsCancelEarthRateAndTilt) {
  // The housing turns about the outer axis, which is tilted by 0.01 deg from the vertical; its
  // z points along the axis, x and y turn through north and east. The true mean input over the
  // window against the model's (w + e) u with e the Earth rate along the nominal vertical.
  const Eigen::Vector3d w_n = earth_rate_ned(35);
  const Eigen::Matrix3d tilt = rot_x(deg_to_rad(0.01));
  const double w = deg_to_rad(30);
  auto mean_input = [&](double revolutions, double start_deg) {
    const int steps = 200000;
    const double t_end = revolutions * 2 * kPi / w;
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (int i = 0; i < steps; ++i) {
      const double t = (i + 0.5) * t_end / steps;
      const Eigen::Matrix3d c_box_n = tilt * rot_z(deg_to_rad(start_deg) + w * t);
      sum += Eigen::Vector3d(0, 0, w) + c_box_n.transpose() * w_n;  // body rate + Earth rate
    }
    return Eigen::Vector3d(sum / steps);
  };
  const Eigen::Vector3d model = (w + w_n.z()) * Eigen::Vector3d::UnitZ();
  for (double start : {0.0, 37.0, 200.0}) {
    // Whole revolutions: across the axis the Earth rate averages out; along it the tilt changes
    // e by 1 - cos(tilt) (1.5e-8 relative): far below anything measured.
    EXPECT_LT((mean_input(2, start) - model).norm(), 1e-12 * w + 1e-13);
    // A quarter revolution more leaves the horizontal Earth rate (5.97e-5 rad/s) times
    // sqrt(2) / (2 pi 2.25) = 6.0e-6 rad/s across the axis (1.2 deg/h): what an off-axis gyro
    // would take for 10 urad of misalignment at 30 deg/s.
    EXPECT_NEAR((mean_input(2.25, start) - model).head<2>().norm(), 5.975e-6, 0.01e-6);
  }
}

// ---- random truths with noise: coverage --------------------------------------------------------

struct Trial {
  std::mt19937_64 rng;
  std::normal_distribution<double> unit{0, 1};
  explicit Trial(std::uint64_t seed) : rng(seed) {}
  double n(double sigma) { return sigma * unit(rng); }
  Eigen::Vector3d n3(double sigma) { return {n(sigma), n(sigma), n(sigma)}; }
};

using Truth = std::vector<std::pair<std::string, double>>;

// Parameters inside 2 sigma of their truth, and the RMS of error / sigma, over many trials.
struct Coverage {
  int inside = 0, total = 0;
  double sum_z2 = 0;
  void count(const ImuFit& fit, const Truth& truth) {
    for (const auto& [name, t] : truth) {
      auto p = fit.parameter(name);
      ASSERT_TRUE(p) << name;
      const double z = (p->value - t) / p->sigma;
      sum_z2 += z * z;
      inside += std::abs(z) <= 2;
      ++total;
    }
  }
  // With thousands of counts a true 95.4 % lands in [94.5, 96.3] with 99.9 % probability.
  void expect_95(const char* what) const {
    const double rms = std::sqrt(sum_z2 / total);
    std::cout << what << ": " << inside << " of " << total << " inside 2 sigma, RMS z " << rms
              << "\n";
    EXPECT_GT(double(inside) / total, 0.94) << inside << " of " << total;
    EXPECT_LT(double(inside) / total, 0.97) << inside << " of " << total;
    EXPECT_NEAR(rms, 1.0, 0.05);
  }
};

// An uncalibrated unit of the study's class, drawn.
TriadErrors random_accel(Trial& t) {
  TriadErrors a;
  a.bias = t.n3(100 * kUg);
  a.scale_factor = t.n3(300e-6);
  a.misalignment(1, 0) = t.n(100e-6);
  a.misalignment(2, 0) = t.n(100e-6);
  a.misalignment(2, 1) = t.n(100e-6);
  return a;
}
TriadErrors random_gyro(Trial& t) {
  TriadErrors g;
  g.bias = t.n3(0.01 * kDph);
  g.scale_factor = t.n3(100e-6);
  g.scale_asymmetry = t.n3(20e-6);
  for (auto [i, j] : kMisalignmentTerms)
    g.misalignment(i, j) = t.n(100e-6);
  return g;
}

// The multi-position test's parameters for a truth.
Truth multiposition_truth(const TriadErrors& accel, const Eigen::Matrix3d& c_box_b,
                          const TriadErrors& gyro) {
  const Euler m = euler_from_dcm(c_box_b);
  Truth truth;
  const char* axes[] = {"x", "y", "z"};
  for (int i = 0; i < 3; ++i)
    truth.push_back({std::string("accel_bias_") + axes[i], accel.bias(i) / kUg});
  for (int i = 0; i < 3; ++i)
    truth.push_back({std::string("accel_sf_") + axes[i], accel.scale_factor(i) * 1e6});
  truth.push_back({"accel_nonorth_yx", accel.misalignment(1, 0) * 1e6});
  truth.push_back({"accel_nonorth_zx", accel.misalignment(2, 0) * 1e6});
  truth.push_back({"accel_nonorth_zy", accel.misalignment(2, 1) * 1e6});
  truth.push_back({"misalignment_roll", m.roll_deg});
  truth.push_back({"misalignment_pitch", m.pitch_deg});
  truth.push_back({"misalignment_yaw", wrap_180(m.heading_deg)});
  for (int i = 0; i < 3; ++i)
    truth.push_back({std::string("gyro_bias_") + axes[i], gyro.bias(i) / kDph});
  return truth;
}

// A gyro matrix's parameters: scale factors, asymmetries and the six terms called `prefix`.
Truth gyro_matrix_truth(const Eigen::Matrix3d& k, const Eigen::Vector3d& asymmetry,
                        const std::string& prefix) {
  Truth truth;
  const char* axes[] = {"x", "y", "z"};
  for (int i = 0; i < 3; ++i) {
    truth.push_back({std::string("gyro_sf_") + axes[i], (k(i, i) - 1) * 1e6});
    truth.push_back({std::string("gyro_asym_") + axes[i], asymmetry(i) * 1e6});
  }
  for (int term = 0; term < 6; ++term) {
    auto [i, j] = kMisalignmentTerms[std::size_t(term)];
    truth.push_back({prefix + misalignment_term_name(term), k(i, j) * 1e6});
  }
  return truth;
}

// Positions known by their pose only: the table's error as independent per position.
TEST(MultiPosition, RandomTruthsAreInsideTwoSigmaAt95PercentPosesOnly) {
  ImuTestSpec spec;
  spec.table_position_sigma_deg = 0.002;
  spec.table_mount_sigma_deg = 0.002;
  MultiPositionOptions options;
  options.spec = spec;
  options.gyro_matrix_sigma = 1e-4;
  const auto design = standard_multiposition_design(40);
  Coverage coverage;
  for (int trial = 0; trial < 400; ++trial) {
    Trial t(1000 + trial);
    const TriadErrors accel = random_accel(t);
    const TriadErrors gyro = random_gyro(t);
    const Eigen::Matrix3d c_box_b = quaternion_from_rotation_vector(t.n3(0.01)).toRotationMatrix();
    const Eigen::Matrix3d tilt =
        quaternion_from_rotation_vector(Eigen::Vector3d(t.n(5e-5), t.n(5e-5), 0))
            .toRotationMatrix();
    const Eigen::Matrix3d mount =
        quaternion_from_rotation_vector(t.n3(deg_to_rad(spec.table_mount_sigma_deg)))
            .toRotationMatrix();
    std::vector<StaticPosition> measured = ideal_positions(design, spec);
    for (auto& p : measured) {
      p.axes.reset();
      // True pose: tilt, the nominal pose, this position's table error, the mount.
      const Eigen::Matrix3d err =
          quaternion_from_rotation_vector(t.n3(deg_to_rad(spec.table_position_sigma_deg)))
              .toRotationMatrix();
      const Eigen::Matrix3d c_b_n = tilt * p.c_box_n * err * mount * c_box_b.transpose();
      p.specific_force = accel.output(c_b_n.transpose() * Eigen::Vector3d(0, 0, -spec.gravity())) +
                         p.specific_force_sigma.cwiseProduct(t.n3(1));
      p.angular_rate = gyro.output(c_b_n.transpose() * earth_rate_ned(spec.latitude_deg)) +
                       p.angular_rate_sigma.cwiseProduct(t.n3(1));
    }
    auto r = estimate_multiposition(measured, options);
    ASSERT_TRUE(r) << r.error().message();
    // The estimate sees c_box_b * mount^T: the mount rides along; its sigma is in the budget.
    coverage.count(r->fit, multiposition_truth(accel, c_box_b, gyro));
    if (trial == 0) {
      // The prediction is the estimate's sigma for the same design (the weights only depend on
      // the design and the standard errors).
      auto ideal = ideal_positions(design, spec);
      for (auto& p : ideal)
        p.axes.reset();
      auto predicted = estimate_multiposition(ideal, options);
      ASSERT_TRUE(predicted) << predicted.error().message();
      for (const auto& p : r->fit.parameters)
        EXPECT_NEAR(predicted->fit.parameter(p.name)->sigma, p.sigma, 0.01 * p.sigma) << p.name;
    }
  }
  coverage.expect_95("multi-position, poses only");
}

// Runs on their nominal axes: the table's error on each orientation's axis direction.
TEST(RateTransfer, RandomTruthsAreInsideTwoSigmaAt95Percent) {
  ImuTestSpec spec;
  spec.table_position_sigma_deg = 0.002;
  spec.table_rate_accuracy_ppm = 1;
  spec.time_base_ppm = 2;
  RateTransferOptions options;
  options.spec = spec;
  const auto design = standard_rate_design();
  Coverage coverage;
  for (int trial = 0; trial < 400; ++trial) {
    Trial t(5000 + trial);
    Eigen::Matrix3d k = Eigen::Matrix3d::Identity();
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j)
        k(i, j) += t.n(i == j ? 100e-6 : 200e-6);
    const Eigen::Vector3d asym = t.n3(20e-6);
    std::vector<Eigen::Vector3d> bias, axis_error;
    for (int o = 0; o < 3; ++o) {
      bias.push_back(t.n3(0.01 * kDph));
      axis_error.push_back(t.n3(deg_to_rad(spec.table_position_sigma_deg)));
    }
    const double rate_error = t.n(1e-6), time_error = t.n(2e-6);
    std::vector<RateRun> runs = ideal_runs(design, spec);
    for (auto& r : runs) {
      r.axes.reset();  // the nominal axis, P on its direction
      // The true axis in the housing: the nominal one tipped by this orientation's error.
      const Eigen::Vector3d u =
          (r.axis_box + axis_error[std::size_t(r.orientation)].cross(r.axis_box)).normalized();
      const double e = earth_rate_ned(spec.latitude_deg).dot(r.axis_n);
      const Eigen::Vector3d x = (deg_to_rad(r.rate_dps) * (1 + rate_error) + e) * u;
      const Eigen::Vector3d out =
          bias[std::size_t(r.orientation)] + k * x + asym.cwiseProduct(x.cwiseAbs());
      r.angular_rate = out * (1 - time_error) + r.angular_rate_sigma.cwiseProduct(t.n3(1));
    }
    auto r = estimate_rate_transfer(runs, options);
    ASSERT_TRUE(r) << r.error().message();
    Truth truth = gyro_matrix_truth(k, asym, "gyro_box_");
    const char* axes[] = {"x", "y", "z"};
    for (int i = 0; i < 3; ++i)
      truth.push_back({std::string("gyro_sensor_sf_") + axes[i], (k.row(i).norm() - 1) * 1e6});
    for (int o = 0; o < 3; ++o)
      for (int i = 0; i < 3; ++i)
        truth.push_back(
            {"gyro_bias_o" + std::to_string(o) + "_" + axes[i], bias[std::size_t(o)](i) / kDph});
    coverage.count(r->fit, truth);
  }
  coverage.expect_95("rate transfer");
}

// The table's errors as its geometry (the middle axis' zero, the two non-orthogonalities), the
// base tilt and the mount, on both tests, through the table's kinematics: the fit estimates the
// geometry and the combination takes the rotation axes from it.
TEST(Calibration, RandomTruthsOnATableWithGeometryErrorsAreInsideTwoSigmaAt95Percent) {
  SensorSpec s;
  s.table_pose_sigma_deg = 0.003;
  s.table_mount_sigma_deg = 0.002;
  s.table_rate_accuracy_ppm = 1;
  s.time_base_ppm = 1;
  MultiPositionOptions mp;
  mp.spec = imu_test_spec(s);
  mp.gyro_matrix_sigma = 3e-4;
  RateTransferOptions rt;
  rt.spec = mp.spec;
  const ImuTestSpec& spec = mp.spec;
  const double p_rad = deg_to_rad(spec.table_position_sigma_deg);
  const auto positions = standard_multiposition_design(40);
  const auto runs_plan = standard_rate_design();
  Coverage coverage;
  for (int trial = 0; trial < 250; ++trial) {
    Trial t(9000 + trial);
    const TriadErrors accel = random_accel(t);
    const TriadErrors gyro = random_gyro(t);
    const Eigen::Matrix3d c_box_b = quaternion_from_rotation_vector(t.n3(0.01)).toRotationMatrix();
    TableGeometry table;
    table.encoder_offset_deg.middle_deg = rad_to_deg(t.n(p_rad));
    table.inner_middle_nonorthogonality_deg = rad_to_deg(t.n(p_rad));
    table.middle_outer_nonorthogonality_deg = rad_to_deg(t.n(p_rad));
    const Eigen::Matrix3d tilt =
        quaternion_from_rotation_vector(Eigen::Vector3d(t.n(5e-5), t.n(5e-5), 0))
            .toRotationMatrix();
    const Eigen::Matrix3d mount =
        quaternion_from_rotation_vector(t.n3(deg_to_rad(spec.table_mount_sigma_deg)))
            .toRotationMatrix();
    std::vector<StaticPosition> measured = ideal_positions(positions, spec);
    for (auto& p : measured) {
      const Eigen::Matrix3d c_b_n =
          tilt * housing_attitude(table, *p.axes) * mount * c_box_b.transpose();
      p.specific_force = accel.output(c_b_n.transpose() * Eigen::Vector3d(0, 0, -spec.gravity())) +
                         p.specific_force_sigma.cwiseProduct(t.n3(1));
      p.angular_rate = gyro.output(c_b_n.transpose() * earth_rate_ned(spec.latitude_deg)) +
                       p.angular_rate_sigma.cwiseProduct(t.n3(1));
    }
    const double rate_error = t.n(1e-6), time_error = t.n(1e-6);
    std::vector<Eigen::Vector3d> bias(3);
    for (auto& b : bias)
      b = t.n3(0.01 * kDph);
    std::vector<RateRun> runs = ideal_runs(runs_plan, spec);
    for (auto& r : runs) {
      // The outer axis (z of the base) in the true housing's axes, then in the sensor's.
      const Eigen::Vector3d u =
          (housing_attitude(table, *r.axes) * mount).transpose() * Eigen::Vector3d::UnitZ();
      const double e = earth_rate_ned(spec.latitude_deg).dot(tilt * Eigen::Vector3d::UnitZ());
      const Eigen::Vector3d x = c_box_b * ((deg_to_rad(r.rate_dps) * (1 + rate_error) + e) * u);
      TriadErrors g = gyro;
      g.bias = bias[std::size_t(r.orientation)];
      r.angular_rate = g.output(x) * (1 - time_error) + r.angular_rate_sigma.cwiseProduct(t.n3(1));
    }
    auto a = estimate_multiposition(measured, mp);
    ASSERT_TRUE(a) << a.error().message();
    auto b = estimate_rate_transfer(runs, rt);
    ASSERT_TRUE(b) << b.error().message();
    const ImuCalibration c = combine_calibration(*a, *b);
    Truth truth = multiposition_truth(accel, c_box_b, gyro);
    for (const auto& g :
         gyro_matrix_truth(gyro.matrix(), gyro.scale_asymmetry, "gyro_misalignment_"))
      truth.push_back(g);
    coverage.count(c.fit, truth);
    coverage.count(a->fit,
                   {{"table_middle_zero", table.encoder_offset_deg.middle_deg},
                    {"table_inner_middle_nonorth", table.inner_middle_nonorthogonality_deg},
                    {"table_middle_outer_nonorth", table.middle_outer_nonorthogonality_deg}});
  }
  coverage.expect_95("calibration on a table with geometry errors");
}

TEST(Calibration, CombinationGivesTheGyroMatrixInSensorAxes) {
  ImuTestSpec spec;
  MultiPositionOptions mp;
  mp.spec = spec;
  RateTransferOptions rt;
  rt.spec = spec;
  TriadErrors gyro;
  gyro.bias = {0.004 * kDph, -0.003 * kDph, 0.001 * kDph};
  gyro.scale_factor = {50e-6, -30e-6, 10e-6};
  gyro.scale_asymmetry = {5e-6, 0, -3e-6};
  gyro.misalignment(0, 1) = 80e-6;
  gyro.misalignment(1, 0) = -40e-6;
  gyro.misalignment(2, 1) = 25e-6;
  const Eigen::Matrix3d c_box_b = dcm_from_euler({0.05, -0.1, 0.2});
  auto positions = ideal_positions(standard_multiposition_design(40), spec);
  for (auto& p : positions) {
    const Eigen::Matrix3d c_b_n = p.c_box_n * c_box_b.transpose();
    p.specific_force = c_b_n.transpose() * Eigen::Vector3d(0, 0, -spec.gravity());
    p.angular_rate = gyro.output(c_b_n.transpose() * earth_rate_ned(spec.latitude_deg));
  }
  auto runs = ideal_runs(standard_rate_design(), spec);
  for (auto& r : runs) {
    const double e = earth_rate_ned(spec.latitude_deg).dot(r.axis_n);
    r.angular_rate = gyro.output(c_box_b * ((deg_to_rad(r.rate_dps) + e) * r.axis_box));
  }
  auto a = estimate_multiposition(positions, mp);
  auto b = estimate_rate_transfer(runs, rt);
  ASSERT_TRUE(a) << a.error().message();
  ASSERT_TRUE(b) << b.error().message();
  const ImuCalibration c = combine_calibration(*a, *b);
  EXPECT_LT((c.errors.gyro.matrix() - gyro.matrix()).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((c.errors.gyro.bias - gyro.bias).norm(), 1e-4 * kDph);
  EXPECT_LT((c.errors.gyro.scale_asymmetry - gyro.scale_asymmetry).norm(), 1e-9);
  EXPECT_NEAR(value(c.fit, "gyro_misalignment_xy"), 80, 1e-3);
  EXPECT_NEAR(value(c.fit, "gyro_misalignment_zy"), 25, 1e-3);
  EXPECT_NEAR(value(c.fit, "gyro_sf_x"), 50, 1e-3);
  EXPECT_NEAR(value(c.fit, "misalignment_yaw"), 0.2, 1e-9);
  // The budget adds up to the covariance.
  Eigen::MatrixXd sum = Eigen::MatrixXd::Zero(c.fit.covariance.rows(), c.fit.covariance.cols());
  for (const auto& s : c.fit.sources)
    sum += s.covariance;
  EXPECT_LT((sum - c.fit.covariance).cwiseAbs().maxCoeff(), 1e-9 * c.fit.covariance.norm());
}

// ---- designs that cannot observe everything ----------------------------------------------------

TEST(MultiPosition, DesignsThatCannotObserveEverythingAreRefused) {
  MultiPositionOptions options;
  options.spec.table_position_sigma_deg = 0.002;
  // A 2-axis table (inner horizontal, outer vertical): gravity never along x.
  std::vector<PositionPlan> two_axis;
  for (double roll : {0.0, 90.0, 180.0, -90.0})
    for (double h : {0.0, 120.0, 240.0})
      two_axis.push_back({"r" + std::to_string(int(roll)), {roll, 0, h}, 30});
  auto r = predict_multiposition(two_axis, options);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code(), rig::Errc::unobservable);
  EXPECT_NE(r.error().message().find("no information on accel_sf_x, accel_cross_yx, "
                                     "accel_cross_zx"),
            std::string::npos)
      << r.error().message();
  EXPECT_NE(r.error().message().find("gravity along +x, -x"), std::string::npos);
  // Every axis down, none up: each accelerometer's bias and its row of K are one thing.
  std::vector<PositionPlan> down;
  for (const auto& p : standard_multiposition_design(30))
    if (p.name.find("_down_") != std::string::npos) down.push_back(p);
  ASSERT_EQ(down.size(), 9u);
  r = predict_multiposition(down, options);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message().find("cannot tell these apart"), std::string::npos)
      << r.error().message();
  EXPECT_NE(r.error().message().find("accel_bias_"), std::string::npos) << r.error().message();
  // A mean without its standard error.
  auto positions = ideal_positions(standard_multiposition_design(30), options.spec);
  positions[3].specific_force_sigma.y() = 0;
  auto e = estimate_multiposition(positions, options);
  ASSERT_FALSE(e);
  EXPECT_EQ(e.error().code(), rig::Errc::invalid_argument);
  EXPECT_NE(e.error().message().find(positions[3].name), std::string::npos);
  positions = ideal_positions(standard_multiposition_design(30), options.spec);
  positions[0].specific_force.x() = NAN;
  EXPECT_FALSE(estimate_multiposition(positions, options));
}

TEST(RateTransfer, DesignsThatCannotObserveEverythingAreRefused) {
  RateTransferOptions options;
  // Nothing turns about y.
  std::vector<RatePlan> no_y;
  for (const auto& r : standard_rate_design())
    if (r.axis_box.y() == 0) no_y.push_back(r);
  auto r = predict_rate_transfer(no_y, options);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code(), rig::Errc::unobservable);
  EXPECT_NE(r.error().message().find("no information on gyro_box_xy, gyro_sf_y, gyro_box_zy"),
            std::string::npos)
      << r.error().message();
  EXPECT_NE(r.error().message().find("turn about each housing axis"), std::string::npos);
  // One rate: the asymmetry cannot be told from the bias.
  r = predict_rate_transfer(standard_rate_design({30}, {2}), options);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message().find("cannot tell these apart: gyro_asym_x"), std::string::npos)
      << r.error().message();
  options.estimate_asymmetry = false;
  EXPECT_TRUE(predict_rate_transfer(standard_rate_design({30}, {2}), options));
  // Not whole revolutions.
  auto runs = ideal_runs(standard_rate_design(), options.spec);
  runs[2].duration_s *= 1.1;
  auto e = estimate_rate_transfer(runs, options);
  ASSERT_FALSE(e);
  EXPECT_EQ(e.error().code(), rig::Errc::invalid_argument);
  EXPECT_NE(e.error().message().find("whole revolutions"), std::string::npos)
      << e.error().message();
  runs = ideal_runs(standard_rate_design(), options.spec);
  runs[0].axis_box = {0, 0, 2};
  EXPECT_FALSE(estimate_rate_transfer(runs, options));
}

// ---- the design --------------------------------------------------------------------------------

TEST(ImuDesign, StandardMultiPositionDesign) {
  const auto design = standard_multiposition_design(40);
  ASSERT_EQ(design.size(), 18u);
  int faces[6] = {};
  for (const auto& p : design) {
    const Eigen::Vector3d down = dcm_from_euler(p.pose).transpose() * Eigen::Vector3d::UnitZ();
    for (int a = 0; a < 3; ++a)
      for (int s = 0; s < 2; ++s)
        if (down(a) * (s ? -1 : 1) > 0.99) ++faces[2 * a + s];
    EXPECT_EQ(p.dwell_s, 40);
  }
  for (int f : faces)
    EXPECT_EQ(f, 3);  // every axis down and up, at three headings
  auto fit = predict_multiposition(design, {});
  ASSERT_TRUE(fit);
  EXPECT_LT(fit->condition_number, 1.5);
  // The order: the least motion among the same poses, from the level pose.
  const std::array<AxisMotion, 3> motion{AxisMotion{60, 60, true}, AxisMotion{60, 60, false},
                                         AxisMotion{60, 60, true}};
  auto total = [&](const std::vector<PositionPlan>& d) {
    AxisAngles at{};
    double t = 0;
    for (const auto& p : d) {
      const auto a = axes_for_housing_attitude({}, dcm_from_euler(p.pose));
      t += move_time_s(at, *a, motion);
      at = *a;
    }
    return t;
  };
  std::vector<PositionPlan> by_face = design;
  std::sort(by_face.begin(), by_face.end(),
            [](const auto& a, const auto& b) { return a.name < b.name; });
  EXPECT_LT(total(design), total(by_face));
  EXPECT_NEAR(total(design), 43.5, 0.01);
  EXPECT_EQ(standard_multiposition_design(40)[5].name, design[5].name);  // deterministic
}

TEST(ImuDesign, MoveTimeAndOrder) {
  const std::array<AxisMotion, 3> motion{AxisMotion{60, 60, true}, AxisMotion{60, 60, false},
                                         AxisMotion{60, 60, true}};
  // 90 deg at 60 deg/s, 60 deg/s^2: 1 s ramps and 0.5 s at speed.
  EXPECT_DOUBLE_EQ(move_time_s({}, {90, 0, 0}, motion), 2.5);
  // 30 deg never reaches 60 deg/s: 2 sqrt(30 / 60).
  EXPECT_DOUBLE_EQ(move_time_s({}, {0, 30, 0}, motion), 2 * std::sqrt(0.5));
  // The unlimited outer axis goes the short way from 350 to 10.
  EXPECT_DOUBLE_EQ(move_time_s({0, 0, 350}, {0, 0, 10}, motion), 2 * std::sqrt(20.0 / 60));
  const std::vector<AxisAngles> poses = {{0, 0, 180}, {0, 0, 10}, {0, 0, 90}};
  EXPECT_EQ(order_positions(poses, {}, motion), (std::vector<std::size_t>{1, 2, 0}));
}

TEST(ImuDesign, PredictedFiguresOfTheStandardDesign) {
  // docs/methods.md §8 quotes these (rig-sim's spec: T 0.003, M 0.002 deg; 1 ppm table rate and
  // time base).
  SensorSpec s;
  s.table_pose_sigma_deg = 0.003;
  s.table_mount_sigma_deg = 0.002;
  s.table_rate_accuracy_ppm = 1;
  s.time_base_ppm = 1;
  MultiPositionOptions mp;
  mp.spec = imu_test_spec(s);
  RateTransferOptions rt;
  rt.spec = mp.spec;
  auto fit = predict_calibration(standard_multiposition_design(40), mp, standard_rate_design(), rt);
  ASSERT_TRUE(fit) << fit.error().message();
  EXPECT_NEAR(fit->parameter("accel_bias_x")->sigma, 3.2, 0.3);
  EXPECT_NEAR(fit->parameter("accel_sf_x")->sigma, 3.2, 0.3);
  EXPECT_NEAR(fit->parameter("gyro_sf_x")->sigma, 1.42, 0.05);
  EXPECT_NEAR(fit->parameter("gyro_bias_x")->sigma, 0.0045, 0.0003);
}

// ---- the window of the raw stream --------------------------------------------------------------

TEST(ImuWindow, MeanOfTotalsLosesNothingWithLostSamples) {
  ImuWindow w;
  const Eigen::Vector3d rate(0.1, -0.2, 0.3), force(0, 0, -9.8);
  std::mt19937_64 rng(3);
  std::normal_distribution<double> noise(0, 1e-6);
  for (int i = 0; i <= 1000; ++i) {
    const double t = i * 0.005;
    if (i % 7 == 3) continue;  // lost samples: the totals carry them
    const Eigen::Vector3d n(noise(rng), noise(rng), noise(rng));
    w.add(t, rate * t + n, force * t + n);
  }
  auto m = w.mean();
  ASSERT_TRUE(m);
  EXPECT_LT((m->angular_rate - rate).norm(), 1e-6);
  EXPECT_LT((m->specific_force - force).norm(), 1e-6);
  EXPECT_NEAR(m->duration_s, 5.0, 1e-12);
  ASSERT_TRUE(m->angular_rate_sigma);
  EXPECT_EQ(w.segments(), 1u);
  // A break: the increment across it is not counted.
  ImuWindow b;
  b.add(0, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  b.add(1, rate, force);
  b.add(5, rate * 1000, force, false);  // after a reboot, new totals
  b.add(6, rate * 1001, force * 2);
  m = b.mean();
  ASSERT_TRUE(m);
  EXPECT_LT((m->angular_rate - rate).norm(), 1e-12);
  EXPECT_LT((m->specific_force - force).norm(), 1e-12);
  EXPECT_EQ(b.segments(), 2u);
  EXPECT_FALSE(m->angular_rate_sigma);  // 2 intervals
  EXPECT_FALSE(ImuWindow().mean());
}

TEST(ImuWindow, StdIsThatOfThePerIntervalRates) {
  // Rates drawn per interval, integrated into totals: the window's std is theirs, computed here
  // the two-pass way.
  ImuWindow w;
  std::mt19937_64 rng(11);
  std::normal_distribution<double> noise(0, 0.01);
  Eigen::Vector3d angle = Eigen::Vector3d::Zero(), velocity = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> rates, forces;
  const double dt = 0.005;
  w.add(0, angle, velocity);
  for (int i = 1; i <= 400; ++i) {
    const Eigen::Vector3d r(1 + noise(rng), 2 * noise(rng), -3 + 3 * noise(rng));
    const Eigen::Vector3d f(noise(rng), 5 * noise(rng), -9.8 + noise(rng));
    angle += r * dt;
    velocity += f * dt;
    rates.push_back(r);
    forces.push_back(f);
    w.add(i * dt, angle, velocity);
  }
  auto two_pass = [](const std::vector<Eigen::Vector3d>& v) {
    Eigen::Vector3d mean = Eigen::Vector3d::Zero(), ss = Eigen::Vector3d::Zero();
    for (const auto& x : v)
      mean += x / static_cast<double>(v.size());
    for (const auto& x : v)
      ss += (x - mean).cwiseAbs2();
    return Eigen::Vector3d((ss / static_cast<double>(v.size() - 1)).cwiseSqrt());
  };
  auto m = w.mean();
  ASSERT_TRUE(m && m->angular_rate_std && m->specific_force_std);
  EXPECT_LT((*m->angular_rate_std - two_pass(rates)).norm(), 1e-9);
  EXPECT_LT((*m->specific_force_std - two_pass(forces)).norm(), 1e-9);
  EXPECT_NEAR(m->angular_rate_std->z(), 0.03, 0.004);
  ImuWindow one;
  one.add(0, angle, velocity);
  one.add(dt, angle, velocity);
  EXPECT_FALSE(one.mean()->angular_rate_std);  // one interval: no std
}

}  // namespace
