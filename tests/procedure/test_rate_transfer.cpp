// The gyro-rate-transfer estimate as a procedure runs it: captures at constant rates (capture
// `rotate:`) with the gyro means a known triad gives over whole revolutions, computed here from
// the housing pose and the outer axis along the vertical (not through the estimator's own
// kinematics), recomputed as a replay does; the loader's and the validator's refusals (a
// limited axis, a rate over the axis' limit, a length besides the revolutions, an upload from
// it), and the plan's table time of a rotation.
#include <gtest/gtest.h>

#include <cmath>
#include <utility>

#include "estimate_of.hpp"
#include "rig/math/imu_model.hpp"
#include "rig/math/table_kinematics.hpp"
#include "rig/procedure/engine.hpp"
#include "rig/procedure/plan.hpp"

namespace rp = rig::procedure;
namespace rm = rig::math;

namespace {

const std::string kFile = std::string(RIG_SOURCE_DIR) + "/procedures/gyro-rate-transfer.yaml";
constexpr double kPi = 3.14159265358979323846;
constexpr double kDph = kPi / 180 / 3600;

rp::RigLimits sim_limits() {
  rp::RigLimits limits;
  limits.travel[1] = {.min_deg = -95, .max_deg = 95};
  return limits;
}

struct GyroTruth {
  Eigen::Vector3d sf_ppm{60, -40, 25}, asym_ppm{3, -2, 1}, bias_dph{0.002, 0.003, -0.002};
  // xy, xz, yx, yz, zx, zy (urad): row sensor, column input
  std::array<double, 6> misalignment_urad{120, -80, 60, 150, -100, 90};
  rm::TriadErrors triad() const {
    rm::TriadErrors t;
    t.bias = bias_dph * kDph;
    t.scale_factor = sf_ppm * 1e-6;
    t.scale_asymmetry = asym_ppm * 1e-6;
    for (int k = 0; k < 6; ++k)
      t.misalignment(rm::kMisalignmentTerms[k][0], rm::kMisalignmentTerms[k][1]) =
          misalignment_urad[k] * 1e-6;
    return t;
  }
};

// The captures of the procedure: at each run the outer axis, along N's down, turns the housing
// at rate_dps (a positive rate turns the heading up); the gyros see that rate plus the Earth
// rate along the vertical in the housing's axes, the rest of the Earth rate averaging out over
// the whole revolutions.
std::map<std::string, rp::CaptureResult> rate_captures(const rp::Procedure& procedure,
                                                       const GyroTruth& truth) {
  const rm::TableGeometry table{};
  const double lat = rm::SensorSpec{}.latitude_deg;
  const double sigma = 0.001 * kDph;
  const auto gyro = truth.triad();
  std::map<std::string, rp::CaptureResult> out;
  rm::AxisAngles axes{};
  for (const auto& step : procedure.main) {
    if (const auto* m = std::get_if<rp::MoveStep>(&step.action)) {
      auto a = rm::axes_for_housing_attitude(table, rm::dcm_from_euler(*m->pose));
      EXPECT_TRUE(a) << step.name;
      if (a) axes = *a;
    }
    const auto* c = std::get_if<rp::CaptureStep>(&step.action);
    if (!c || !c->options.rotate) continue;
    const auto& rot = *c->options.rotate;
    auto r = rp::testing::capture_at(c->options.name, table, axes);
    const Eigen::Vector3d down_box = r.pose.transpose() * Eigen::Vector3d::UnitZ();
    const double along = rot.rate_dps * kPi / 180 + rm::earth_rate_ned(lat).z();
    rp::ImuCaptureResult imu;
    imu.angular_rate = gyro.output(along * down_box);
    imu.angular_rate_sigma.setConstant(sigma);
    imu.specific_force_sigma.setConstant(1e-4);
    imu.duration_s = rot.window().count();
    imu.samples = static_cast<std::size_t>(imu.duration_s * 200);
    r.imu = imu;
    out[r.name] = r;
  }
  return out;
}

using rp::testing::estimate_of;
using rp::testing::value;

rp::Validation check(const std::string& capture, const rp::RigLimits& limits = sim_limits()) {
  return rp::validate_text(
      "name: x\nsetup:\n  - drives: {on: true}\nmain:\n  - capture: " + capture + "\n", "x.yaml",
      {}, limits);
}

}  // namespace

TEST(RateTransfer, NoiseFreeRunsGiveTheGyrosScaleFactorAsymmetryAndMisalignment) {
  auto p = rp::load_procedure(kFile, {});
  ASSERT_TRUE(p) << p.error().message();
  const GyroTruth t;
  const auto e = estimate_of(*p, rate_captures(*p, t));
  ASSERT_TRUE(e.is_object());
  EXPECT_EQ(e["model"], "gyro-rate-transfer");
  EXPECT_EQ(e["captures"].size(), 18u);
  static constexpr const char* kAxis[] = {"x", "y", "z"};
  for (int k = 0; k < 3; ++k) {
    const std::string a = kAxis[k];
    EXPECT_NEAR(value(e, "gyro_sf_" + a), t.sf_ppm[k], 1e-3) << a;
    EXPECT_NEAR(value(e, "gyro_asym_" + a), t.asym_ppm[k], 1e-3) << a;
    EXPECT_EQ(e["parameters"]["gyro_sf_" + a]["tolerance"], 500.0);
    // Its budget: the sources add up to its sigma.
    double sum = 0;
    for (const auto& [source, s] : e["parameters"]["gyro_sf_" + a]["budget"].items())
      sum += s.get<double>() * s.get<double>();
    EXPECT_NEAR(std::sqrt(sum), e["parameters"]["gyro_sf_" + a]["sigma"].get<double>(), 1e-9);
  }
  for (int k = 0; k < 6; ++k) {
    const std::string term = rm::misalignment_term_name(k);
    EXPECT_NEAR(value(e, "gyro_box_" + term), t.misalignment_urad[k], 1e-3) << term;
  }
  // The bias of each orientation (no g-sensitivity: the same three).
  for (int o = 0; o < 3; ++o)
    for (int k = 0; k < 3; ++k)
      EXPECT_NEAR(value(e, "gyro_bias_o" + std::to_string(o) + "_" + kAxis[k]), t.bias_dph[k],
                  1e-6);
  EXPECT_LT(e["worst_residual_sigma"].get<double>(), 1e-3);
  EXPECT_TRUE(e["pass"].get<bool>());
}

TEST(RateTransfer, TheValidatorRefusesALimitedAxisARateOverTheLimitAndNoTable) {
  auto limited =
      check("{name: a, imu: true, rotate: {axis: middle, rate_dps: 10, revolutions: 1}}");
  EXPECT_NE(limited.message().find("x.yaml:5: capture a: rotate: the middle axis has limited "
                                   "travel"),
            std::string::npos)
      << limited.message();
  auto fast = check("{name: a, imu: true, rotate: {axis: outer, rate_dps: -75, revolutions: 1}}");
  EXPECT_NE(fast.message().find("rate_dps -75 is over the outer axis' rate limit of 60"),
            std::string::npos)
      << fast.message();
  auto own = sim_limits();
  own.travel[2].max_rate_dps = 20;  // the axis' own limit, below the rig's lowest
  auto slow_axis =
      check("{name: a, imu: true, rotate: {axis: outer, rate_dps: 30, revolutions: 1}}", own);
  EXPECT_NE(slow_axis.message().find("rate limit of 20"), std::string::npos) << slow_axis.message();
  auto none = sim_limits();
  none.has_table = false;
  auto no_table =
      check("{name: a, imu: true, rotate: {axis: outer, rate_dps: 30, revolutions: 1}}", none);
  EXPECT_NE(no_table.message().find("needs the table"), std::string::npos) << no_table.message();
  EXPECT_TRUE(
      check("{name: a, imu: true, rotate: {axis: outer, rate_dps: 60, revolutions: 2}}").ok());
}

TEST(RateTransfer, TheLoaderRefusesWhatIsNotWholeRevolutionsOfTheRawStream) {
  const std::pair<const char*, const char*> refused[] = {
      {"{name: a, imu: true, rotate: {axis: outer, rate_dps: 30, revolutions: 1.5}}",
       "revolutions must be a whole number"},
      {"{name: a, imu: true, rotate: {axis: outer, rate_dps: 0, revolutions: 1}}",
       "rate_dps must not be 0"},
      {"{name: a, imu: true, duration_s: 5, rotate: {axis: outer, rate_dps: 30, revolutions: 1}}",
       "duration_s does not apply with rotate"},
      {"{name: a, rotate: {axis: outer, rate_dps: 30, revolutions: 1}}",
       "give the capture imu: true"},
      {"{name: a, imu: true, rotate: {axis: sideways, rate_dps: 30, revolutions: 1}}",
       "is not a table axis"},
  };
  for (const auto& [capture, expected] : refused) {
    const auto message = check(capture).message();
    EXPECT_NE(message.find(expected), std::string::npos) << capture << "\n" << message;
  }
  auto ok = check("{name: a, imu: true, rotate: {axis: outer, rate_dps: -30, revolutions: 3}}");
  ASSERT_TRUE(ok.ok()) << ok.message();
  const auto& c = std::get<rp::CaptureStep>(ok.procedure->main[0].action);
  EXPECT_DOUBLE_EQ(c.options.duration.count(), 36.0);  // 3 x 360 deg at 30 deg/s
}

TEST(RateTransfer, ItIsNotUploadedAndTakesOnlyCapturesAtARate) {
  const std::string head =
      "name: x\nsetup:\n  - drives: {on: true}\nmain:\n"
      "  - capture: {name: s, imu: true, duration_s: 1}\n"
      "  - capture: {name: a, imu: true, rotate: {axis: outer, rate_dps: 30, revolutions: 1}}\n"
      "  - capture: {name: b, imu: true, rotate: {axis: outer, rate_dps: -30, revolutions: 1}}\n"
      "  - capture: {name: c, imu: true, rotate: {axis: outer, rate_dps: 60, revolutions: 1}}\n";
  auto static_one = rp::validate_text(
      head + "  - estimate: {name: g, model: gyro-rate-transfer, captures: [s, a, b, c]}\n",
      "x.yaml", {}, sim_limits());
  EXPECT_NE(static_one.message().find("capture 's' is not taken at a rate"), std::string::npos)
      << static_one.message();
  auto upload = rp::validate_text(
      head +
          "  - estimate: {name: g, model: gyro-rate-transfer, captures: [a, b, c, c]}\n"
          "  - upload: {from: g}\n",
      "x.yaml", {}, sim_limits());
  EXPECT_NE(upload.message().find("'g' is a gyro-rate-transfer estimate"), std::string::npos)
      << upload.message();
}

TEST(RateTransfer, PlanTimesEachRotationAndPredictsTheScaleFactorSigma) {
  auto planned = rp::testing::plan_aligned_at_once(kFile, sim_limits());
  ASSERT_TRUE(planned.plan) << rp::to_string(planned.diagnostics);
  const auto& plan = *planned.plan;
  // 18 runs of 36 s (the revolutions) + 1 s settle each, spin-up and stop at the procedure's
  // 10 deg/s^2: 2 x (1 + 2 + 3) s per orientation and direction.
  const double runs = 18 * 37.0 + 3 * 2 * 2 * (1 + 2 + 3);
  EXPECT_GT(plan.total_s, runs);
  EXPECT_LT(plan.total_s, runs + 30);
  const auto* sf = rp::testing::imu_sigma(plan, "gyro", "gyro_sf_z");
  ASSERT_NE(sf, nullptr);
  EXPECT_GT(sf->sigma, 0);
  EXPECT_LT(sf->sigma, 1);  // ppm: the ARW over whole revolutions, a perfect table
  EXPECT_EQ(sf->unit, "ppm");
}
