// Every shipped procedure validates against the simulator's default rig (3 axes, zero survey,
// generous limits), and runs to a pass on a rig modelled from the math.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "fake_rig.hpp"
#include "rig/procedure/engine.hpp"

namespace rp = rig::procedure;
namespace fs = std::filesystem;

namespace {

rp::RigLimits sim_limits() {
  rp::RigLimits limits;  // rig::math::TableGeometry{}: 3 axes, perfect survey
  limits.travel[1] = {.min_deg = -100, .max_deg = 100};
  limits.max_speed_dps = 60;
  limits.max_accel_dps2 = 60;
  return limits;
}

std::string path(const std::string& name) {
  return std::string(RIG_SOURCE_DIR) + "/procedures/" + name;
}

}  // namespace

TEST(ShippedProcedures, AllValidate) {
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(std::string(RIG_SOURCE_DIR) + "/procedures"))
    if (entry.path().extension() == ".yaml") names.push_back(entry.path().filename().string());
  for (const char* expected : {"method1-rate-table.yaml", "method2-level-reversal.yaml",
                               "method3-standing-reversal.yaml", "method4-roll-reversal.yaml",
                               "multi-pose.yaml", "full-calibration.yaml", "verify-only.yaml"})
    EXPECT_NE(std::find(names.begin(), names.end(), expected), names.end()) << expected;
  for (const auto& name : names) {
    auto v = rp::validate_file(path(name), {}, sim_limits());
    EXPECT_TRUE(v.ok()) << name << ":\n" << v.message();
  }
}

TEST(ShippedProcedures, OverridesApply) {
  auto v = rp::validate_file(path("full-calibration.yaml"), {{"capture_s", "5"}}, sim_limits());
  ASSERT_TRUE(v.ok()) << v.message();
  EXPECT_EQ(v.procedure->parameter_values()["capture_s"], 5.0);
  auto bad = rp::validate_file(path("full-calibration.yaml"), {{"capture_s", "900"}}, sim_limits());
  EXPECT_FALSE(bad.ok());
  EXPECT_NE(bad.message().find("900 is above max 600"), std::string::npos) << bad.message();
}

TEST(ShippedProcedures, AllValidateOnTheLabExampleLimits) {
  // config/rig-lab.example.yaml: 20 deg/s and 10 deg/s^2 on its slowest axis, middle +-92.
  rp::RigLimits lab;
  lab.travel[1] = {.min_deg = -92, .max_deg = 92};
  lab.max_speed_dps = 20;
  lab.max_accel_dps2 = 10;
  lab.fixtures = std::map<std::string, rp::FixtureSpec>{
      {"surface-plate", {.kind = "manual", .flatness_sigma_deg = 0.001, .reseat_sigma_deg = 0.002}},
      {"airframe", {.kind = "manual", .flatness_sigma_deg = 0.002, .reseat_sigma_deg = 0.003}}};
  lab.travel[0].max_rate_dps = lab.travel[2].max_rate_dps = 30;  // the continuous axes' own
  lab.travel[0].max_accel_dps2 = lab.travel[2].max_accel_dps2 = 20;
  for (const auto& entry : fs::directory_iterator(std::string(RIG_SOURCE_DIR) + "/procedures")) {
    if (entry.path().extension() != ".yaml") continue;
    auto v = rp::validate_file(entry.path().string(), {}, lab);
    EXPECT_TRUE(v.ok()) << entry.path() << ":\n" << v.message();
  }
}

class ShippedRun : public ::testing::TestWithParam<const char*> {};

TEST_P(ShippedRun, PassesOnTheModelledRig) {
  auto v = rp::validate_file(path(GetParam()), {}, sim_limits());
  ASSERT_TRUE(v.ok()) << v.message();
  rp::testing::FakeRig rig;
  rp::RunRecord record = rp::run_procedure(*v.procedure, rig, {});
  EXPECT_EQ(record.outcome, rp::Outcome::pass) << record.reason;
  EXPECT_EQ(rig.calls.back(), "stop_table");
  for (const auto& r : record.results) {
    const auto& m = r.result.misalignment_deg;
    if (m.roll) {
      EXPECT_NEAR(*m.roll, rig.true_misalignment.roll_deg, 1e-3) << r.name;
    }
    if (m.pitch) {
      EXPECT_NEAR(*m.pitch, rig.true_misalignment.pitch_deg, 1e-3) << r.name;
    }
    if (m.yaw) {
      EXPECT_NEAR(*m.yaw, rig.true_misalignment.heading_deg, 1e-3) << r.name;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Methods, ShippedRun,
                         ::testing::Values("method1-rate-table.yaml", "method2-level-reversal.yaml",
                                           "method3-standing-reversal.yaml",
                                           "method4-roll-reversal.yaml", "multi-pose.yaml",
                                           "full-calibration.yaml", "until-precise.yaml"));

TEST(ShippedRun, TheProceduresByHandPassWithAnOperatorWhoTurnsAsAsked) {
  // The operator's hands put the housing, at each prompt, in the next of these poses on a
  // fixture tilted by (0.01, -0.02) deg at azimuth 40 deg; the turns are 184 deg, as the study's.
  const std::map<std::string, std::vector<rig::math::Euler>> poses = {
      {"method2-surface-plate.yaml", {{0, 0, 5.44}, {0, 0, 189.44}}},
      {"method3-standing-reversal-by-hand.yaml", {{0, 90, 0}, {0, 90, 184}}},
      {"method4-airframe.yaml", {{0, 0, 0}, {184, 0, 0}}}};
  for (const auto& entry : poses) {
    // Named, not a structured binding: clang 14 (the sanitizer stages) cannot capture one.
    const std::string& name = entry.first;
    const std::vector<rig::math::Euler>& at = entry.second;
    auto v = rp::validate_file(path(name), {}, sim_limits());
    ASSERT_TRUE(v.ok()) << name << ":\n" << v.message();
    rp::testing::FakeRig rig;
    std::size_t next = 0;
    rig.hands = [&rig, &next, &at](const rp::PromptRequest&) {
      if (next < at.size())
        rig.fixture_attitude =
            rig::math::dcm_from_euler({0.01, -0.02, 40}) * rig::math::dcm_from_euler(at[next++]);
    };
    const auto record = rp::run_procedure(*v.procedure, rig, {});
    EXPECT_EQ(record.outcome, rp::Outcome::pass) << name << ": " << record.reason;
    EXPECT_EQ(record.prompts.size(), 2u) << name;
    for (const auto& call : rig.calls)
      EXPECT_TRUE(call.rfind("move", 0) && call.rfind("drives", 0)) << name << ": " << call;
    ASSERT_EQ(record.results.size(), 1u) << name;
    const auto& m = record.results[0].result.misalignment_deg;
    // A 4 deg hand error leaks sin(2 deg) of the 0.022 deg tilt: below 1e-3 deg.
    if (m.roll) {
      EXPECT_NEAR(*m.roll, rig.true_misalignment.roll_deg, 2e-3) << name;
    }
    if (m.pitch) {
      EXPECT_NEAR(*m.pitch, rig.true_misalignment.pitch_deg, 2e-3) << name;
    }
    if (m.yaw) {
      EXPECT_NEAR(*m.yaw, rig.true_misalignment.heading_deg, 2e-3) << name;
    }
  }
}

TEST(ShippedRun, TheFullCalibrationByHandKeepsTheTableStillWhileTheInsIsOffIt) {
  auto v = rp::validate_file(path("full-calibration-by-hand.yaml"), {}, sim_limits());
  ASSERT_TRUE(v.ok()) << v.message();
  rp::testing::FakeRig rig;
  rig.true_misalignment = {-0.3, 0.25, -0.4};
  // Plate (tilted, at azimuth 40) heading 5.44 then +184; airframe roll 0 then 184; the table.
  const std::vector<std::optional<Eigen::Matrix3d>> at = {
      rig::math::dcm_from_euler({0.01, -0.02, 40}) * rig::math::dcm_from_euler({0, 0, 5.44}),
      rig::math::dcm_from_euler({0.01, -0.02, 40}) * rig::math::dcm_from_euler({0, 0, 189.44}),
      rig::math::dcm_from_euler({0, 0, 0}), rig::math::dcm_from_euler({184, 0, 0}), std::nullopt};
  std::size_t next = 0;
  std::vector<std::size_t> prompted_at;  // rig.calls.size() at each prompt
  rig.hands = [&rig, &next, &at, &prompted_at](const rp::PromptRequest&) {
    prompted_at.push_back(rig.calls.size());
    if (next < at.size()) rig.fixture_attitude = at[next++];
  };
  const auto record = rp::run_procedure(*v.procedure, rig, {});
  ASSERT_EQ(record.outcome, rp::Outcome::pass) << record.reason;
  ASSERT_EQ(prompted_at.size(), 5u);
  // From the first prompt (off the table) to the last (back on it): nothing moves the table.
  ASSERT_GT(prompted_at.front(), 0u);
  EXPECT_EQ(rig.calls[prompted_at.front() - 2], "drives off");
  for (std::size_t i = prompted_at.front(); i < prompted_at.back(); ++i)
    EXPECT_TRUE(rig.calls[i].rfind("move", 0) && rig.calls[i] != "drives on") << rig.calls[i];
  EXPECT_EQ(rig.calls[prompted_at.back()], "drives on");
  EXPECT_EQ(record.prompts.size(), 5u);
  // Each prompt says on what and in which pose, for a front end or a scripted operator.
  ASSERT_EQ(rig.prompts_shown.size(), 5u);
  const std::vector<std::string> fixtures = {"surface-plate", "surface-plate", "airframe",
                                             "airframe", ""};
  for (std::size_t i = 0; i < 5; ++i)
    EXPECT_EQ(rig.prompts_shown[i].fixture, fixtures[i]) << i;
  ASSERT_TRUE(rig.prompts_shown[1].pose && rig.prompts_shown[3].pose);
  EXPECT_EQ(rig.prompts_shown[1].pose->heading_deg, 180);
  EXPECT_EQ(rig.prompts_shown[3].pose->roll_deg, 180);
  EXPECT_FALSE(rig.prompts_shown[4].pose.has_value());
  ASSERT_TRUE(record.best && record.best->ok());
  EXPECT_EQ(record.best->chosen, "m1");
  EXPECT_EQ(record.uploads.back().from, "m1");
  EXPECT_EQ(record.comparison.size(), 3u);  // m1-m2, m1-m4, m2-m4
  for (const auto& c : record.comparison)
    EXPECT_TRUE(c.agree) << c.a << " vs " << c.b;
  for (const char* name : {"m2", "m4"}) {
    const auto* r = record.result(name);
    ASSERT_NE(r, nullptr) << name;
    EXPECT_EQ(r->details["fixture"]["name"],
              name == std::string("m2") ? "surface-plate" : "airframe");
  }
  ASSERT_EQ(record.verifies.size(), 2u);
  for (const auto& check : record.verifies)
    EXPECT_TRUE(check.pass) << check.name;
  EXPECT_NEAR(rig.stored.roll_deg, -0.3, 1e-3);
  EXPECT_NEAR(rig.stored.pitch_deg, 0.25, 1e-3);
  EXPECT_NEAR(rig.stored.yaw_deg, -0.4, 1e-3);
}

TEST(ShippedRun, FullCalibrationUploadsTheBestResultAndVerifies) {
  auto v = rp::validate_file(path("full-calibration.yaml"), {}, sim_limits());
  ASSERT_TRUE(v.ok()) << v.message();
  rp::testing::FakeRig rig;
  rig.true_misalignment = {-0.3, 0.25, -0.4};
  const auto record = rp::run_procedure(*v.procedure, rig, {});
  ASSERT_EQ(record.outcome, rp::Outcome::pass) << record.reason;
  EXPECT_EQ(record.final_source, "multipose");
  ASSERT_TRUE(record.best && record.best->ok());
  EXPECT_EQ(record.best->chosen, "multipose");
  EXPECT_EQ(record.uploads.back().from, "multipose");
  EXPECT_NE(record.best->why.find("smallest uncertainty"), std::string::npos) << record.best->why;
  EXPECT_EQ(record.best->checks.size(), 4u);  // against m1, m2, m3, m4
  EXPECT_NEAR((*record.misalignment_deg)[0], -0.3, 1e-4);
  EXPECT_NEAR((*record.misalignment_deg)[1], 0.25, 1e-4);
  EXPECT_NEAR((*record.misalignment_deg)[2], -0.4, 1e-4);
  ASSERT_NE(record.result("m1"), nullptr);  // method 1 stays computed and reported
  const auto* mp = record.result("multipose");
  ASSERT_NE(mp, nullptr);
  EXPECT_NEAR(*mp->result.misalignment_deg.yaw, -0.4, 1e-4);
  EXPECT_EQ(record.comparison.size(), 10u);
  for (const auto& c : record.comparison)
    EXPECT_TRUE(c.agree) << c.a << " vs " << c.b;
  ASSERT_EQ(record.verifies.size(), 2u);
  for (const auto& check : record.verifies)
    EXPECT_TRUE(check.pass) << check.name;
  EXPECT_NEAR(rig.stored.roll_deg, -0.3, 1e-4);
  EXPECT_NEAR(rig.stored.yaw_deg, -0.4, 1e-4);
  EXPECT_TRUE(rig.stored.enabled);
}

TEST(ShippedRun, FullCalibrationRefusesToUploadWhenTheBestDisagrees) {
  auto v = rp::validate_file(path("full-calibration.yaml"), {}, sim_limits());
  ASSERT_TRUE(v.ok()) << v.message();
  rp::testing::FakeRig rig;
  rig.capture_offset["h180"] = {0.3, 0.0, 0.0};  // one reading off: m2 and the estimate move
  const auto record = rp::run_procedure(*v.procedure, rig, {});
  EXPECT_EQ(record.outcome, rp::Outcome::fail);
  EXPECT_NE(record.reason.find("disagrees with"), std::string::npos) << record.reason;
  EXPECT_NE(record.reason.find("Comparison (a - b"), std::string::npos) << record.reason;
  ASSERT_TRUE(record.best.has_value());
  EXPECT_FALSE(record.best->ok());
  EXPECT_EQ(rig.writes, 1);  // the neutral set of the setup only
  EXPECT_FALSE(rig.stored.enabled);
  ASSERT_FALSE(record.uploads.empty());
  EXPECT_EQ(record.uploads.back().from, "best");
  EXPECT_FALSE(record.uploads.back().pass);
}

TEST(ShippedProcedures, BestIsReservedAndNeedsAFullResult) {
  const std::string text =
      "name: x\nmain:\n  - drives: {on: true}\n  - move: {pose: {roll: 0, pitch: 0, heading: "
      "0}}\n  - capture: {name: a, duration_s: 1}\n  - capture: {name: b, duration_s: 1}\n"
      "  - compute: {method: level-reversal, name: best, before: a, after: b}\n"
      "  - upload: {from: best}\n";
  auto v = rp::validate_text(text, "x.yaml", {}, sim_limits());
  EXPECT_NE(v.message().find("x.yaml:7: compute best: 'best' is reserved"), std::string::npos)
      << v.message();
  EXPECT_NE(v.message().find("x.yaml:8: upload: 'best' chooses among the results with all three"),
            std::string::npos)
      << v.message();
}

TEST(ShippedRun, VerifyOnlyFailsOnAnUncalibratedInsAndPassesOnACalibratedOne) {
  auto v = rp::validate_file(path("verify-only.yaml"), {}, sim_limits());
  ASSERT_TRUE(v.ok()) << v.message();
  rp::testing::FakeRig uncalibrated;
  EXPECT_EQ(rp::run_procedure(*v.procedure, uncalibrated, {}).outcome, rp::Outcome::fail);
  rp::testing::FakeRig calibrated;
  const auto& m = calibrated.true_misalignment;
  calibrated.stored = {m.roll_deg, m.pitch_deg, m.heading_deg, true};
  const auto record = rp::run_procedure(*v.procedure, calibrated, {});
  EXPECT_EQ(record.outcome, rp::Outcome::pass) << record.reason;
  EXPECT_EQ(record.verifies.size(), 2u);
}

TEST(Docs, TheCompleteExampleValidatesAndRuns) {
  std::ifstream in(std::string(RIG_SOURCE_DIR) + "/docs/procedures.md");
  ASSERT_TRUE(in);
  std::stringstream text;
  text << in.rdbuf();
  const std::string doc = text.str();
  const auto start = doc.find("```yaml\n");
  ASSERT_NE(start, std::string::npos);
  const auto end = doc.find("```", start + 8);
  const std::string yaml = doc.substr(start + 8, end - start - 8);
  auto v = rp::validate_text(yaml, "docs/procedures.md", {}, sim_limits());
  ASSERT_TRUE(v.ok()) << v.message();
  rp::testing::FakeRig rig;
  const auto record = rp::run_procedure(*v.procedure, rig, {});
  EXPECT_EQ(record.outcome, rp::Outcome::pass) << record.reason;
}

// A procedure that computes without uploading still records its answer: method 2 gives roll
// and pitch, which result.json carries (yaw not observable), with the final named; report.md
// says so too (tests/session/test_report_markdown.cpp).
TEST(ShippedRun, LevelReversalRecordsRollAndPitchWithoutAnUpload) {
  auto v = rp::validate_file(path("method2-level-reversal.yaml"), {}, sim_limits());
  ASSERT_TRUE(v.ok()) << v.message();
  rp::testing::FakeRig rig;
  rig.true_misalignment = {-0.3, 0.25, -0.4};
  const auto record = rp::run_procedure(*v.procedure, rig, {});
  ASSERT_EQ(record.outcome, rp::Outcome::pass) << record.reason;
  EXPECT_FALSE(record.misalignment_deg);
  const auto j = rp::to_result_json(record);
  ASSERT_TRUE(j["misalignment_deg"].is_object()) << j.dump();
  const auto& m2 = record.results.back().result.misalignment_deg;
  EXPECT_EQ(j["misalignment_deg"]["roll"].get<double>(), *m2.roll);
  EXPECT_EQ(j["misalignment_deg"]["pitch"].get<double>(), *m2.pitch);
  EXPECT_NEAR(*m2.roll, -0.3, 0.01);
  EXPECT_NEAR(*m2.pitch, 0.25, 0.01);
  EXPECT_TRUE(j["misalignment_deg"]["yaw"].is_null());
  EXPECT_EQ(j["misalignment_complete"], false);
  EXPECT_EQ(j["final"], record.results.back().name);
}

TEST(ShippedRun, FullCalibrationRecordsItsUploadCrc) {
  auto v = rp::validate_file(path("full-calibration.yaml"), {}, sim_limits());
  ASSERT_TRUE(v.ok()) << v.message();
  rp::testing::FakeRig rig;
  const auto record = rp::run_procedure(*v.procedure, rig, {});
  ASSERT_EQ(record.outcome, rp::Outcome::pass) << record.reason;
  const auto j = rp::to_result_json(record);
  EXPECT_TRUE(j["upload"]["crc"].is_string());
  EXPECT_EQ(j["upload"]["crc"].get<std::string>().rfind("0x", 0), 0u);
}
