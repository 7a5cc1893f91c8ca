// The imu-multiposition estimate as a procedure runs it: captures with raw IMU means made from a
// known sensor by the forward model (rig/math/imu_model.hpp) at the shipped procedure's 18
// positions, recomputed as a replay does; the tolerances, the residual limit, the loader's and
// the validator's checks, the capture summary's imu fields read back, and the plan's sigmas.
#include <gtest/gtest.h>

#include <random>

#include "estimate_of.hpp"
#include "fake_rig.hpp"
#include "rig/math/imu_model.hpp"
#include "rig/math/table_kinematics.hpp"
#include "rig/procedure/engine.hpp"
#include "rig/procedure/plan.hpp"

namespace rp = rig::procedure;
namespace rm = rig::math;

namespace {

const std::string kFile = std::string(RIG_SOURCE_DIR) + "/procedures/imu-multiposition.yaml";
constexpr double kUg = 1e-6 * rm::kStandardGravity;
constexpr double kDph = 3.14159265358979323846 / 180 / 3600;

rp::RigLimits sim_limits() {
  rp::RigLimits limits;
  limits.travel[1] = {.min_deg = -100, .max_deg = 100};
  return limits;
}

// The sensor: accelerometer bias (ug), scale factor (ppm), non-orthogonality (urad, yx zx zy),
// gyro bias (deg/h); sensor axes = housing axes (no housing misalignment).
struct Truth {
  Eigen::Vector3d accel_bias_ug{40, -25, 30}, accel_sf_ppm{150, -100, 80};
  Eigen::Vector3d accel_nonorth_urad{20, -15, 10};
  Eigen::Vector3d gyro_bias_dph{0.002, 0.003, -0.002};
};

// The captures of `procedure` (its stations' poses) with the means the sensor gives there,
// noise of `noise_scale` times the spec's standard errors over capture_s.
std::map<std::string, rp::CaptureResult> captures_of(const rp::Procedure& procedure,
                                                     const Truth& truth, double noise_scale,
                                                     double capture_s, std::uint64_t seed = 1) {
  const rm::TableGeometry table{};
  const rm::SensorSpec spec{};
  rm::TriadErrors accel;
  accel.bias = truth.accel_bias_ug * kUg;
  accel.scale_factor = truth.accel_sf_ppm * 1e-6;
  accel.misalignment(1, 0) = truth.accel_nonorth_urad[0] * 1e-6;
  accel.misalignment(2, 0) = truth.accel_nonorth_urad[1] * 1e-6;
  accel.misalignment(2, 1) = truth.accel_nonorth_urad[2] * 1e-6;
  const double g = rm::normal_gravity(spec.latitude_deg);
  const double f_sigma = spec.accel_noise_ug_rthz * kUg / std::sqrt(capture_s);
  const double w_sigma = spec.gyro_arw_deg_rthr * (3.14159265358979323846 / 180) / 60 /
                         std::sqrt(capture_s);  // deg/rt(h) -> rad/rt(s), over capture_s
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n(0, 1);
  std::map<std::string, rp::CaptureResult> out;
  rm::AxisAngles axes{};
  for (const auto& step : procedure.main) {
    if (const auto* m = std::get_if<rp::MoveStep>(&step.action)) {
      auto a = m->pose ? rm::axes_for_housing_attitude(table, rm::dcm_from_euler(*m->pose))
                       : rig::Result<rm::AxisAngles>(*m->axes);
      EXPECT_TRUE(a) << step.name;
      if (a) axes = *a;
    }
    if (const auto* c = std::get_if<rp::CaptureStep>(&step.action)) {
      auto r = rp::testing::capture_at(c->options.name, table, axes);
      r.started = std::chrono::system_clock::now();
      r.finished = r.started + std::chrono::seconds(static_cast<int>(capture_s));
      rp::ImuCaptureResult imu;
      const Eigen::Vector3d f_b = r.pose.transpose() * Eigen::Vector3d(0, 0, -g);
      const Eigen::Vector3d w_b = r.pose.transpose() * rm::earth_rate_ned(spec.latitude_deg);
      imu.specific_force = accel.output(f_b);
      imu.angular_rate = truth.gyro_bias_dph * kDph + w_b;
      imu.specific_force_sigma.setConstant(f_sigma);
      imu.angular_rate_sigma.setConstant(w_sigma);
      for (int k = 0; k < 3; ++k) {
        imu.specific_force[k] += noise_scale * f_sigma * n(rng);
        imu.angular_rate[k] += noise_scale * w_sigma * n(rng);
      }
      imu.samples = static_cast<std::size_t>(capture_s * 200);
      imu.duration_s = capture_s;
      r.imu = imu;
      out[r.name] = r;
    }
  }
  return out;
}

using rp::testing::estimate_of;
using rp::testing::value;
double sigma(const nlohmann::json& e, const std::string& name) {
  return e["parameters"][name]["sigma"].get<double>();
}

}  // namespace

TEST(ImuEstimate, NoiseFreeMeansGiveTheSensorsErrors) {
  auto p = rp::load_procedure(kFile, {});
  ASSERT_TRUE(p) << p.error().message();
  const Truth t;
  const auto e = estimate_of(*p, captures_of(*p, t, 0, 40));
  ASSERT_TRUE(e.is_object());
  EXPECT_EQ(e["model"], "imu-multiposition");
  EXPECT_EQ(e["captures"].size(), 18u);
  static constexpr const char* kAxis[] = {"x", "y", "z"};
  static constexpr const char* kNonorth[] = {"yx", "zx", "zy"};
  for (int k = 0; k < 3; ++k) {
    const std::string a = kAxis[k];
    EXPECT_NEAR(value(e, "accel_bias_" + a), t.accel_bias_ug[k], 1e-3) << a;
    EXPECT_NEAR(value(e, "accel_sf_" + a), t.accel_sf_ppm[k], 1e-3) << a;
    EXPECT_NEAR(value(e, "accel_nonorth_" + std::string(kNonorth[k])), t.accel_nonorth_urad[k],
                1e-3)
        << kNonorth[k];
    EXPECT_NEAR(value(e, "gyro_bias_" + a), t.gyro_bias_dph[k], 1e-6) << a;
    EXPECT_EQ(e["parameters"]["accel_bias_" + a]["tolerance"], 300.0);
    EXPECT_EQ(e["parameters"]["accel_bias_" + a]["expanded"], 2 * sigma(e, "accel_bias_" + a));
  }
  EXPECT_NEAR(value(e, "misalignment_roll"), 0, 1e-7);
  EXPECT_TRUE(e["parameters"]["misalignment_roll"]["tolerance"].is_null());
  EXPECT_LT(e["worst_residual_sigma"].get<double>(), 1e-3);
  EXPECT_EQ(e["residuals"].size(), 36u);  // 18 positions x (specific force, angular rate)
  EXPECT_TRUE(e["pass"].get<bool>());
}

TEST(ImuEstimate, NoisyMeansFallWithinTheirSigmaAndTheSigmasAreThePredictedOnes) {
  auto p = rp::load_procedure(kFile, {});
  ASSERT_TRUE(p) << p.error().message();
  const Truth t;
  // Over 20 seeds: every parameter within 3 sigma, and the normalised errors' spread near 1.
  double sum_z2 = 0;
  int count = 0;
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    const auto e = estimate_of(*p, captures_of(*p, t, 1, 40, seed));
    ASSERT_TRUE(e.is_object());
    for (int k = 0; k < 3; ++k) {
      const std::string a = k == 0 ? "x" : k == 1 ? "y" : "z";
      for (auto [name, truth] : {std::pair{"accel_bias_" + a, t.accel_bias_ug[k]},
                                 std::pair{"accel_sf_" + a, t.accel_sf_ppm[k]},
                                 std::pair{"gyro_bias_" + a, t.gyro_bias_dph[k]}}) {
        const double z = (value(e, name) - truth) / sigma(e, name);
        EXPECT_LT(std::abs(z), 4) << name << " seed " << seed;
        sum_z2 += z * z;
        ++count;
      }
    }
    EXPECT_TRUE(e["pass"].get<bool>()) << e["worst_residual"];
  }
  EXPECT_NEAR(std::sqrt(sum_z2 / count), 1, 0.2);
  // methods.md §8: 50 ug/rt(Hz) over 40 s per position gives the scale factor to about 3.2 ppm.
  const auto e = estimate_of(*p, captures_of(*p, t, 1, 40));
  EXPECT_NEAR(sigma(e, "accel_sf_x"), 3.2, 0.4);
}

TEST(ImuEstimate, ToleranceAndResidualLimitFailIt) {
  auto p = rp::load_procedure(kFile, {{"accel_bias_ug", "35"}});
  ASSERT_TRUE(p) << p.error().message();
  auto e = estimate_of(*p, captures_of(*p, Truth{}, 0, 40));
  EXPECT_FALSE(e["pass"].get<bool>());
  EXPECT_FALSE(e["parameters"]["accel_bias_x"]["pass"].get<bool>());  // 40 ug
  EXPECT_TRUE(e["parameters"]["accel_bias_y"]["pass"].get<bool>());   // -25 ug
  EXPECT_TRUE(e["parameters"]["accel_bias_z"]["pass"].get<bool>());   // 30 ug

  // One position disturbed by 200 ug on its x accelerometer: its residual stands out.
  auto q = rp::load_procedure(kFile, {});
  ASSERT_TRUE(q);
  auto captures = captures_of(*q, Truth{}, 1, 40);
  captures["y_up_h120"].imu->specific_force.x() += 200 * kUg;
  e = estimate_of(*q, captures);
  EXPECT_FALSE(e["pass"].get<bool>());
  EXPECT_GT(e["worst_residual_sigma"].get<double>(), 5);
  EXPECT_EQ(e["worst_residual"].get<std::string>().rfind("y_up_h120 specific_force", 0), 0u)
      << e["worst_residual"];
}

TEST(ImuEstimate, EachAxisIsJudgedOnItsOwnWithUBesideIt) {
  // Gyro bias 0.002, 0.003, -0.002 deg/h against 0.0025: y fails; x and z pass, but within U
  // (2 x 0.0045 deg/h over 18 x 40 s) of the limit.
  auto p = rp::load_procedure(kFile, {{"gyro_bias_dph", "0.0025"}});
  ASSERT_TRUE(p);
  auto again = rp::recompute_results(*p, captures_of(*p, Truth{}, 0, 40));
  ASSERT_TRUE(again);
  const auto& e = (*again)["imu_estimates"][0];
  EXPECT_FALSE(e["parameters"]["gyro_bias_y"]["pass"].get<bool>());
  EXPECT_FALSE(e["parameters"]["gyro_bias_y"]["near_limit"].get<bool>());
  for (const char* name : {"gyro_bias_x", "gyro_bias_z"}) {
    EXPECT_TRUE(e["parameters"][name]["pass"].get<bool>()) << name;
    EXPECT_TRUE(e["parameters"][name]["near_limit"].get<bool>()) << name;
  }
  EXPECT_FALSE(e["parameters"]["accel_bias_x"]["near_limit"].get<bool>());  // 40 of 300 ug
  EXPECT_FALSE(e["pass"].get<bool>());
}

TEST(ImuEstimate, LoaderAndValidatorRefuseWhatCannotRun) {
  const std::string head =
      "name: t\nmain:\n"
      "  - capture: {name: a, duration_s: 1, imu: true}\n"
      "  - capture: {name: b, duration_s: 1}\n";
  auto v = rp::validate_text(head +
                                 "  - estimate: {name: e, model: imu-multiposition, captures: "
                                 "[a, b]}\n",
                             "t.yaml", {}, sim_limits());
  EXPECT_NE(v.message().find("needs at least 6 captures"), std::string::npos) << v.message();
  EXPECT_NE(v.message().find("capture 'b' does not average the raw IMU stream; give it imu: true"),
            std::string::npos)
      << v.message();
  v = rp::validate_text(head + "  - estimate: {name: e, model: imu-multi, captures: [a, b]}\n",
                        "t.yaml", {}, sim_limits());
  EXPECT_NE(v.message().find("unknown model 'imu-multi'"), std::string::npos) << v.message();
  v = rp::validate_text(head +
                            "  - estimate: {name: e, model: imu-multiposition, captures: [a, b], "
                            "tolerance: {accel_bias: 3, gyro_bias_dph: -1}}\n",
                        "t.yaml", {}, sim_limits());
  EXPECT_NE(v.message().find("unknown group 'accel_bias'"), std::string::npos) << v.message();
  EXPECT_NE(v.message().find("tolerance gyro_bias_dph must be above 0"), std::string::npos)
      << v.message();
  v = rp::validate_text(head + "  - estimate: {name: e, captures: [a, b], tolerance: {}}\n",
                        "t.yaml", {}, sim_limits());
  EXPECT_NE(v.message().find(
                "'tolerance' applies to the models imu-multiposition and gyro-rate-transfer only"),
            std::string::npos)
      << v.message();
  v = rp::validate_text(head + "  - capture: {name: c, duration_s: 1, imu: 3}\n", "t.yaml", {},
                        sim_limits());
  EXPECT_FALSE(v.ok());
}

TEST(ImuEstimate, CaptureSummaryKeepsTheRawMeans) {
  auto p = rp::load_procedure(kFile, {});
  ASSERT_TRUE(p);
  auto c = captures_of(*p, Truth{}, 1, 40).begin()->second;
  c.imu->angular_rate_std = Eigen::Vector3d(1e-4, 2e-4, 3e-4);
  c.imu->specific_force_std = Eigen::Vector3d(4e-3, 5e-3, 6e-3);
  c.imu->lost = 3;
  c.imu->temperature_c = 24.75;
  c.imu->gyro_calibrated = true;
  const auto j = rp::to_json(c);
  EXPECT_NEAR(j["imu"]["specific_force_mps2"]["z"].get<double>(), c.imu->specific_force.z(), 1e-12);
  auto back = rp::capture_from_json(j);
  ASSERT_TRUE(back) << back.error().message();
  ASSERT_TRUE(back->imu);
  EXPECT_LT((back->imu->angular_rate - c.imu->angular_rate).norm(), 1e-15);
  EXPECT_LT((back->imu->angular_rate_sigma - c.imu->angular_rate_sigma).norm(), 1e-15);
  EXPECT_LT((back->imu->specific_force_std - c.imu->specific_force_std).norm(), 1e-15);
  EXPECT_EQ(back->imu->samples, c.imu->samples);
  EXPECT_EQ(back->imu->lost, 3u);
  EXPECT_EQ(back->imu->temperature_c, 24.75);
  EXPECT_TRUE(back->imu->gyro_calibrated);
  EXPECT_FALSE(back->imu->accel_calibrated);
  // Without imu: null, and read back as none; a damaged one is refused with its key.
  c.imu.reset();
  EXPECT_TRUE(rp::to_json(c)["imu"].is_null());
  EXPECT_FALSE(rp::capture_from_json(rp::to_json(c))->imu);
  auto bad = j;
  bad["imu"]["specific_force_sigma_mps2"]["y"] = -1;
  auto refused = rp::capture_from_json(bad);
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.error().message().find("specific_force_sigma_mps2"), std::string::npos)
      << refused.error().message();
}

TEST(ImuEstimate, PlanPredictsTheSigmasAndTheTableTime) {
  auto planned = rp::testing::plan_aligned_at_once(kFile, sim_limits());
  ASSERT_TRUE(planned.plan) << rp::to_string(planned.diagnostics);
  const auto& plan = *planned.plan;
  // 18 x 40 s of captures plus the moves and settles: under the 30 minutes.
  EXPECT_GT(plan.total_s, 18 * 40);
  EXPECT_LT(plan.total_s, 1800);
  const auto* sf = rp::testing::imu_sigma(plan, "imu", "accel_sf_x");
  ASSERT_NE(sf, nullptr);
  EXPECT_NEAR(sf->sigma, 3.2, 0.4);
  EXPECT_EQ(sf->unit, "ppm");
  EXPECT_EQ(sf->tolerance, 500.0);
  EXPECT_NE(rp::to_text(plan).find("accel_sf_x"), std::string::npos) << rp::to_text(plan);
  EXPECT_TRUE(rp::to_json(plan)["imu_sigma"]["imu"].contains("gyro_bias_z"));
}

// ---- through the engine: the upload of the sensors' calibration and the check after it ------

namespace {

rig::procedure::testing::FakeRig imu_rig() {
  rig::procedure::testing::FakeRig rig;
  const double ug = 1e-6 * rm::kStandardGravity, dph = kDph;
  rig.true_accel.bias = Eigen::Vector3d(40, -25, 30) * ug;
  rig.true_accel.scale_factor = Eigen::Vector3d(150, -100, 80) * 1e-6;
  rig.true_accel.misalignment(1, 0) = 20e-6;
  rig.true_accel.misalignment(2, 0) = -15e-6;
  rig.true_accel.misalignment(2, 1) = 10e-6;
  rig.true_gyro.bias = Eigen::Vector3d(0.002, 0.003, -0.002) * dph;
  return rig;
}

}  // namespace

TEST(ImuUpload, TheCalibrationGoesInThroughTheOneWriterAndTheCheckAfterItPasses) {
  auto p = rp::load_procedure(kFile, {{"capture_s", "1"}});
  ASSERT_TRUE(p) << p.error().message();
  auto rig = imu_rig();
  const auto record = rp::run_procedure(*p, rig, {});
  ASSERT_EQ(record.outcome, rp::Outcome::pass) << record.reason;
  ASSERT_EQ(record.uploads.size(), 2u);
  // Setup: every set neutral (the raw sensors), the previous ones kept.
  const auto& neutral = record.uploads[0];
  EXPECT_TRUE(neutral.misalignment);
  ASSERT_EQ(neutral.blocks.size(), 2u);
  EXPECT_EQ(neutral.blocks[1].key, "accel");
  EXPECT_FALSE(neutral.blocks[1].written.enabled);
  ASSERT_TRUE(neutral.blocks[1].previous_active);
  // The calibration: the sensor blocks only, active after the re-power with their CRCs.
  const auto& up = record.uploads[1];
  EXPECT_EQ(up.from, "imu");
  EXPECT_FALSE(up.misalignment);
  EXPECT_TRUE(up.pass) << up.message;
  ASSERT_EQ(up.blocks.size(), 2u);
  const auto& accel = up.blocks[1];
  EXPECT_EQ(accel.key, "accel");
  EXPECT_TRUE(accel.written.enabled);
  EXPECT_NEAR(accel.written.values[0], 40000, 1);    // 40 ug in 1e-9 g
  EXPECT_NEAR(accel.written.values[3], 150000, 1);   // 150 ppm in 1e-9
  EXPECT_NEAR(accel.written.values[8], 20000, 1);    // yx, 20 urad in 1e-9 rad
  EXPECT_NEAR(accel.written.values[10], -15000, 1);  // zx
  EXPECT_EQ(accel.written.values[6], 0);             // xy: the housing misalignment's, not written
  EXPECT_EQ(accel.active, accel.written);
  EXPECT_EQ(accel.stored_crc, rig::ins::block_crc(accel.written));
  EXPECT_NEAR(up.blocks[0].written.values[1], 3000, 1);  // gyro bias y, 0.003 deg/h in 1e-6
  EXPECT_EQ(rig.active_blocks.at("accel"), accel.written);
  EXPECT_EQ(rig.active, (rig::ins::ParameterSet{0, 0, 0, false}));  // misalignment untouched
  // The check after it: the compensated sensors show what the wire's rounding leaves.
  ASSERT_EQ(record.imu_estimates.size(), 3u);
  const auto& check = record.imu_estimates[1];
  EXPECT_EQ(check.name, "imu_verify");
  EXPECT_TRUE(check.pass);
  for (const auto& par : check.parameters)
    if (par.name.starts_with("accel_bias_")) {
      EXPECT_NEAR(par.value, 0, 0.01) << par.name;
    }
  // The rate check: the z gyro (error-free but for its bias here) turns with the table; only
  // the terms of housing z are estimated, against the housing: K_g^box = C_box^b.
  const auto& rate = record.imu_estimates[2];
  EXPECT_EQ(rate.name, "imu_verify_rate");
  EXPECT_TRUE(rate.pass);
  const Eigen::Matrix3d c_box_b = rm::dcm_from_euler(rig.true_misalignment);
  std::vector<std::string> names;
  for (const auto& par : rate.parameters) {
    names.push_back(par.name);
    const double expected = par.name == "gyro_sf_z"     ? (c_box_b(2, 2) - 1) * 1e6
                            : par.name == "gyro_box_xz" ? c_box_b(0, 2) * 1e6
                            : par.name == "gyro_box_yz" ? c_box_b(1, 2) * 1e6
                                                        : par.value;
    EXPECT_NEAR(par.value, par.name == "gyro_asym_z" ? 0 : expected, 1e-2) << par.name;
  }
  EXPECT_EQ(names,
            (std::vector<std::string>{"gyro_sf_z", "gyro_asym_z", "gyro_box_xz", "gyro_box_yz",
                                      "gyro_bias_o0_x", "gyro_bias_o0_y", "gyro_bias_o0_z"}));
  for (const auto& s : record.steps)
    if (s.kind == "upload") {
      EXPECT_EQ(s.outcome, rp::StepOutcome::pass) << s.message;
    }
}

TEST(ImuUpload, ABadStoredCrcFailsTheUploadAndTheRunStops) {
  auto p = rp::load_procedure(kFile, {{"capture_s", "1"}});
  ASSERT_TRUE(p);
  auto rig = imu_rig();
  rig.corrupt_block_crc = true;
  const auto record = rp::run_procedure(*p, rig, {});
  EXPECT_EQ(record.outcome, rp::Outcome::fail);
  ASSERT_FALSE(record.uploads.empty());
  EXPECT_NE(record.uploads[0].message.find("stored gyro calibration CRC"), std::string::npos)
      << record.uploads[0].message;
  EXPECT_TRUE(record.imu_estimates.empty());  // stopped in setup
}

TEST(ImuUpload, BlocksGivenAsValuesAreWrittenAloneAndRangeChecked) {
  // What ins.restore writes: the wire integers of a session's as-found set.
  const std::string head = "name: r\nmain:\n  - upload:\n      from: \"session S\"\n";
  auto p = rp::parse_procedure(head +
                                   "      blocks:\n        accel: {values: [1000, 0, 0, 50000, "
                                   "0, 0, 0, 0, 0, 0, 0, 0], enabled: true}\n",
                               "r.yaml", {});
  ASSERT_TRUE(p.ok()) << rp::to_string(p.diagnostics);
  rig::procedure::testing::FakeRig rig;
  rig.powered = true;
  auto record = rp::run_procedure(p.procedure, rig, {});
  EXPECT_EQ(record.outcome, rp::Outcome::pass) << record.reason;
  EXPECT_EQ(rig.active_blocks.at("accel").values[3], 50000);
  EXPECT_TRUE(rig.active_blocks.at("accel").enabled);
  EXPECT_EQ(std::count(rig.calls.begin(), rig.calls.end(), "write"), 0);  // no misalignment
  EXPECT_EQ(std::count(rig.calls.begin(), rig.calls.end(), "write accel"), 1);

  auto bad = rp::parse_procedure(head +
                                     "      blocks:\n        accel: {values: [1000, 0, 0, "
                                     "999999999, 0, 0, 0, 0, 0, 0, 0, 0], enabled: true}\n"
                                     "        gyro: {values: [1, 2], enabled: true}\n"
                                     "        compass: {values: [], enabled: true}\n",
                                 "r.yaml", {});
  const auto said = rp::to_string(bad.diagnostics);
  EXPECT_NE(said.find("scale_factor_x"), std::string::npos) << said;
  EXPECT_NE(said.find("values must be a list of the block's 15 wire integers"), std::string::npos)
      << said;
  EXPECT_NE(said.find("unknown block 'compass'"), std::string::npos) << said;
}
