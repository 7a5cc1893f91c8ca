// End to end, the shipped procedure (slow: 24 stations, 4 runs at a rate, two re-powers, about 3
// minutes): the multi-position test of the INS's sensors on rig-sim (1 s per position): every
// capture records the raw IMU means beside the attitude, the estimate finds the simulated
// sensor's accelerometer scale factor and bias and its gyro bias within their reported sigmas,
// the upload puts them into the INS (active sets and CRCs after the re-power), the check after
// it finds what the simulator says is left, its rate check passes, and rigd records every
// estimated parameter in its results database.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <thread>

#include "rig_harness.hpp"

namespace {

using namespace std::chrono;
using rig::e2e::json;
using rig::e2e::RigHarness;
namespace fs = std::filesystem;

json read_json(const fs::path& p) {
  std::ifstream in(p);
  return json::parse(in, nullptr, false);
}

TEST(ImuProcedureEndToEnd, ShippedMultipositionCalibratesUploadsAndChecks) {
  RigHarness rig;
  ASSERT_TRUE(rig.ok()) << rig.failure();
  auto run = rig.api().call("procedure.run",
                            {{"path", RIG_SOURCE_DIR "/procedures/imu-multiposition.yaml"},
                             {"set",
                              {{"capture_s", "1"},
                               {"align_timeout_s", "60"},
                               // 1 s per position: the gyro bias' sigma is about 0.03 deg/h
                               {"gyro_bias_dph", "0.3"},
                               {"verify_accel_bias_ug", "300"},
                               {"verify_accel_sf_ppm", "300"},
                               {"verify_accel_nonorth_urad", "300"},
                               {"verify_gyro_bias_dph", "0.3"}}}});
  ASSERT_TRUE(run.ok()) << run.error().message();
  auto end = rig.wait_procedure_end(seconds(360));
  ASSERT_TRUE(end.has_value());
  const fs::path session = (*end)["path"].get<std::string>();
  auto result = read_json(session / "result.json");
  ASSERT_TRUE(result.is_object());
  EXPECT_EQ(result.value("outcome", ""), "pass") << result.value("reason", "");
  // The teardown switched the INS off: on again, it applies what it stored (and draws its
  // biases' power-on repeatability anew).
  ASSERT_TRUE(rig.power_ins_and_wait_boot(seconds(30)));
  auto truth = rig.sim({{"cmd", "truth"}});
  const json& imu = truth["ins"]["imu"];

  // Every capture: raw means beside the attitude, at 200 Hz; the 18 of the calibration on the
  // raw sensors, the 6 positions of the check on the calibrated ones (about a second each) and
  // the 4 runs of its rate check (whole revolutions).
  ASSERT_EQ(result["captures"].size(), 28u);
  for (const auto& c : result["captures"]) {
    const bool check = c["name"].get<std::string>().starts_with("verify_");
    if (c["name"].get<std::string>().starts_with("verify_rate")) {
      ASSERT_TRUE(c["rotation"].is_object()) << c["name"];
      EXPECT_TRUE(c["imu"]["gyro_calibrated"].get<bool>()) << c["name"];
      continue;
    }
    ASSERT_TRUE(c["imu"].is_object()) << c.dump();
    EXPECT_GT(c["imu"]["samples"].get<int>(), 100)
        << c["name"];  // 200 Hz, about 1 s (a busy host delays frames)
    EXPECT_EQ(c["imu"]["lost"], 0) << c["name"];
    const auto& f = c["imu"]["specific_force_mps2"];
    const double g = std::hypot(f["x"].get<double>(), f["y"].get<double>(), f["z"].get<double>());
    EXPECT_NEAR(g, 9.8, 0.02) << c["name"];
    EXPECT_EQ(c["imu"]["accel_calibrated"].get<bool>(), check) << c["name"];
    EXPECT_EQ(c["imu"]["gyro_calibrated"].get<bool>(), check) << c["name"];
    // The capture file is the same summary.
    auto file = read_json(session / "captures" / (c["name"].get<std::string>() + ".json"));
    EXPECT_EQ(file["imu"], c["imu"]);
  }

  ASSERT_TRUE(result["imu_estimates"].is_array()) << result.dump(1).substr(0, 2000);
  ASSERT_EQ(result["imu_estimates"].size(), 3u);
  const auto& e = result["imu_estimates"][0];
  const auto& check = result["imu_estimates"][1];
  const auto& rate_check = result["imu_estimates"][2];
  EXPECT_TRUE(e["pass"].get<bool>()) << e["worst_residual"];
  EXPECT_TRUE(check["pass"].get<bool>()) << check["worst_residual"];
  EXPECT_TRUE(rate_check["pass"].get<bool>()) << rate_check["worst_residual"];
  EXPECT_EQ(rate_check["model"], "gyro-rate-transfer");
  auto within = [](const json& est, const std::string& name, double truth_value, double margin) {
    const auto& p = est["parameters"][name];
    const double v = p["value"].get<double>(), s = p["sigma"].get<double>();
    EXPECT_GT(s, 0) << name;
    EXPECT_LT(std::abs(v - truth_value), 5 * s + margin)
        << est["name"] << " " << name << " " << v << " truth " << truth_value << " sigma " << s;
  };
  // The truth is of the INS's last power-on: the re-powers drew the biases' power-on
  // repeatability anew (10 ug, 0.001 deg/h in config/sim.yaml) after the estimates saw them.
  const char* axis[] = {"x", "y", "z"};
  for (int k = 0; k < 3; ++k) {
    const std::string a = axis[k];
    within(e, "accel_bias_" + a, imu["accel"]["bias_ug"][k].get<double>(), 40);
    within(e, "accel_sf_" + a, imu["accel"]["scale_factor_ppm"][k].get<double>(), 0);
    within(e, "gyro_bias_" + a, imu["gyro"]["bias_dph"][k].get<double>(), 0.004);
    // What the check after the re-power found is what the simulator says is left.
    within(check, "accel_bias_" + a, imu["accel_residual_ug"][k].get<double>(), 40);
  }
  // The upload: the sensor blocks active after the re-power with their CRCs, the misalignment
  // set untouched by it.
  const auto& up = result["uploads"][1];
  EXPECT_TRUE(up["pass"].get<bool>()) << up["message"];
  EXPECT_TRUE(up["written"].is_null());
  ASSERT_EQ(up["blocks"].size(), 2u);
  for (const auto& b : up["blocks"]) {
    EXPECT_EQ(b["active"], b["written"]) << b["key"];
    EXPECT_EQ(b["crc"], b["expected_crc"]) << b["key"];
  }
  EXPECT_TRUE(imu["calibration_applied"]["accel"]["enabled"].get<bool>());

  // rigd recorded the session in its results database, every estimated parameter a row:
  // `rigctl history --json` gives back result.json's estimates value for value.
  const std::string db = (rig.sessions() / "results.sqlite").string();
  const fs::path out = rig.dir() / "history.json";
  json record;
  for (auto deadline = steady_clock::now() + seconds(60);
       record.is_null() && steady_clock::now() < deadline;
       std::this_thread::sleep_for(milliseconds(200))) {
    const std::string cmd = std::string(RIGCTL_BIN) + " history --json --db '" + db + "' >" +
                            out.string() + " 2>/dev/null";
    if (std::system(cmd.c_str()) != 0) continue;
    for (const auto& r : read_json(out))
      if (r.value("session", "") == session.filename().string()) record = r;
  }
  ASSERT_TRUE(record.is_object()) << "session not recorded in " << db;
  ASSERT_EQ(record["imu_estimates"].size(), 3u) << record.dump(1).substr(0, 2000);
  for (std::size_t i = 0; i < 3; ++i) {
    const auto& recorded = record["imu_estimates"][i];
    const auto& written = result["imu_estimates"][i];
    EXPECT_EQ(recorded["name"], written["name"]);
    ASSERT_EQ(recorded["parameters"].size(), written["parameters"].size());
    for (const auto& p : recorded["parameters"]) {
      const auto& w = written["parameters"][p["parameter"].get<std::string>()];
      EXPECT_EQ(p["value"], w["value"]) << p["parameter"];
      EXPECT_EQ(p["sigma"], w["sigma"]) << p["parameter"];
      EXPECT_EQ(p["pass"], w["tolerance"].is_null() ? json(nullptr) : w["pass"]) << p["parameter"];
    }
  }
}

}  // namespace
