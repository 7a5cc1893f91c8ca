// End to end, the shipped gyro-rate-transfer procedure on rig-sim (slow: 18 runs at 20, 40 and
// 60 deg/s, one revolution each, about 4 minutes): each capture spins the outer axis up through
// rigd's supervisor, averages the raw IMU stream over its revolution and brakes; the estimate
// finds the simulated gyros' scale factor, asymmetry and misalignment against the housing within
// its reported 2 sigma, and the scale factor of each gyro (the norm of its row, which the housing
// misalignment does not change) within the 10 ppm.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "rig/math/imu_model.hpp"
#include "rig_harness.hpp"
#include "sim/ins/error_model.hpp"

namespace {

using namespace std::chrono;
using rig::e2e::json;
using rig::e2e::read_json;
using rig::e2e::RigHarness;
namespace fs = std::filesystem;

Eigen::Vector3d vec(const json& j) {
  return {j[0].get<double>(), j[1].get<double>(), j[2].get<double>()};
}

TEST(RateTransferEndToEnd, ShippedProcedureFindsTheGyrosScaleFactorAndMisalignment) {
  RigHarness rig;
  ASSERT_TRUE(rig.ok()) << rig.failure();
  auto run = rig.api().call("procedure.run",
                            {{"path", RIG_SOURCE_DIR "/procedures/gyro-rate-transfer.yaml"},
                             {"set",
                              {{"rate1_dps", "20"},
                               {"rate2_dps", "40"},
                               {"rate3_dps", "60"},
                               {"revolutions2", "1"},
                               {"revolutions3", "1"},
                               {"accel_dps2", "60"},
                               {"align_timeout_s", "60"}}}});
  ASSERT_TRUE(run.ok()) << run.error().message();
  auto end = rig.wait_procedure_end(seconds(540));
  ASSERT_TRUE(end.has_value());
  const fs::path session = (*end)["path"].get<std::string>();
  auto result = read_json(session / "result.json");
  ASSERT_TRUE(result.is_object());
  EXPECT_EQ(result.value("outcome", ""), "pass") << result.value("reason", "");
  ASSERT_EQ(result["captures"].size(), 18u);
  for (const auto& c : result["captures"]) {
    ASSERT_TRUE(c["rotation"].is_object()) << c["name"];
    ASSERT_TRUE(c["imu"].is_object()) << c["name"];
    EXPECT_EQ(c["imu"]["lost"], 0) << c["name"];
    EXPECT_FALSE(c["imu"]["gyro_calibrated"].get<bool>()) << c["name"];
    // Whole revolutions of the INS's own time, to within a sample or two.
    const double revs = std::abs(c["rotation"]["rate_dps"].get<double>()) *
                        c["imu"]["duration_s"].get<double>() / 360.0;
    EXPECT_NEAR(revs, c["rotation"]["revolutions"].get<double>(), 0.005) << c["name"];
  }
  ASSERT_TRUE(result["imu_estimates"].is_array()) << result.dump(1).substr(0, 2000);
  const auto& e = result["imu_estimates"][0];
  EXPECT_EQ(e["model"], "gyro-rate-transfer");
  EXPECT_TRUE(e["pass"].get<bool>()) << e["worst_residual"];

  // The truth against the housing: K^box = K_g C_box^b (the sensor's matrix turned by the
  // housing misalignment), the asymmetry as it is.
  auto truth = rig.sim({{"cmd", "truth"}});
  const json& g = truth["ins"]["imu"]["gyro"];
  rig::math::TriadErrors gyro;
  gyro.scale_factor = vec(g["scale_factor_ppm"]) * 1e-6;
  for (int t = 0; t < 6; ++t)
    gyro.misalignment(rig::math::kMisalignmentTerms[t][0], rig::math::kMisalignmentTerms[t][1]) =
        g["misalignment_urad"][t].get<double>() * 1e-6;
  const Eigen::Matrix3d k_box =
      gyro.matrix() * rig::sim::ins_model::c_box_b(vec(truth["ins"]["misalignment_deg"]));
  const Eigen::Vector3d asym = vec(g["scale_asymmetry_ppm"]);
  const auto& p = e["parameters"];
  // Each term within its 2 sigma. The largest part of the errors is not chance but rig-sim's
  // fixed table survey errors (the axis' direction, 0.9 sigma on the misalignment terms, which
  // reaches the diagonal through the housing misalignment: docs/methods.md §8); the noise adds
  // about 0.6 of a sigma. Every term's error is printed.
  int terms = 0, within_2 = 0;
  auto within_2_sigma = [&](const std::string& name, double expected) {
    const double v = p[name]["value"].get<double>(), s = p[name]["sigma"].get<double>();
    EXPECT_GT(s, 0) << name;
    ++terms;
    within_2 += std::abs(v - expected) <= 2 * s;
    std::printf("%-14s error %+.4f sigma %.4f (%+.2f sigma)\n", name.c_str(), v - expected, s,
                (v - expected) / s);
    EXPECT_LT(std::abs(v - expected), 2 * s)
        << name << " " << v << " truth " << expected << " sigma " << s;
  };
  static constexpr const char* kAxis[] = {"x", "y", "z"};
  Eigen::Matrix3d k_est;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      k_est(i, j) =
          i == j ? 1 + p[std::string("gyro_sf_") + kAxis[i]]["value"].get<double>() * 1e-6
                 : p[std::string("gyro_box_") + kAxis[i] + kAxis[j]]["value"].get<double>() * 1e-6;
  for (int i = 0; i < 3; ++i) {
    within_2_sigma(std::string("gyro_sf_") + kAxis[i], (k_box(i, i) - 1) * 1e6);
    within_2_sigma(std::string("gyro_asym_") + kAxis[i], asym[i]);
    for (int j = 0; j < 3; ++j)
      if (i != j) within_2_sigma(std::string("gyro_box_") + kAxis[i] + kAxis[j], k_box(i, j) * 1e6);
    // The figure: each gyro's scale factor (its row's norm: the housing misalignment
    // only turns the row) within 10 ppm of the sensor's.
    const double sf = (k_est.row(i).norm() - 1) * 1e6;
    const double true_sf = (gyro.matrix().row(i).norm() - 1) * 1e6;
    // The estimate reports it, with its sigma.
    within_2_sigma(std::string("gyro_sensor_sf_") + kAxis[i], true_sf);
    EXPECT_NEAR(p[std::string("gyro_sensor_sf_") + kAxis[i]]["value"].get<double>(), sf, 1e-6);
    std::printf("gyro %s scale factor: estimated %.3f ppm, truth %.3f ppm, error %.3f ppm\n",
                kAxis[i], sf, true_sf, sf - true_sf);
    EXPECT_LT(std::abs(sf - true_sf), 10) << kAxis[i];
  }
  std::printf("%d of %d terms within their 2 sigma\n", within_2, terms);
}

}  // namespace
