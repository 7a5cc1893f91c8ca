// Stations on manual fixtures: how they are written and expanded, what the validator refuses
// (an unknown fixture, a table the rig does not have, a table pose the fixture cannot give), and
// how the engine checks from the INS's attitude that the operator turned it as asked, prompts
// again when not, and computes a reversal with the fixture's terms.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <numbers>

#include "fake_rig.hpp"
#include "rig/math/methods.hpp"
#include "rig/procedure/engine.hpp"
#include "rig/procedure/procedure.hpp"

namespace rp = rig::procedure;

namespace {

const std::string kPlate =
    "name: plate\n"
    "defaults:\n  capture: {duration_s: 2}\n"
    "setup:\n  - power: {on: true}\n"
    "main:\n"
    "  - station: {name: h0, fixture: surface-plate, pose: {roll: 0, pitch: 0, heading: 0},\n"
    "              prompt: \"Put the INS on the plate\", settle: {window_s: 0.5}}\n"
    "  - station:\n"
    "      name: h180\n"
    "      fixture: surface-plate\n"
    "      pose: {roll: 0, pitch: 0, heading: 180}\n"
    "      prompt: {text: \"Turn the INS 180 deg on the plate\", timeout_s: 300,\n"
    "               tolerance_deg: 5}\n"
    "  - compute: {method: level-reversal, name: m2, before: h0, after: h180}\n";

rp::Procedure load(const std::string& text) {
  auto loaded = rp::parse_procedure(text, "plate.yaml", {});
  EXPECT_TRUE(loaded.ok()) << rp::to_string(loaded.diagnostics);
  return loaded.procedure;
}

std::string messages(const std::vector<rp::Diagnostic>& d) {
  return rp::to_string(d);
}

/// The operator: at each prompt the housing goes to the next attitude of `poses` on a plate
/// tilted by (0.01, -0.02) deg, its azimuth 30 deg.
std::function<void(const rp::PromptRequest&)> hands(rp::testing::FakeRig& rig,
                                                    std::vector<rig::math::Euler> poses) {
  return [&rig, poses, next = std::size_t(0)](const rp::PromptRequest&) mutable {
    if (next >= poses.size()) return;
    const Eigen::Matrix3d plate = rig::math::dcm_from_euler({0.01, -0.02, 30});
    rig.fixture_attitude = plate * rig::math::dcm_from_euler(poses[next++]);
  };
}

const rp::StepRecord& step_named(const rp::RunRecord& r, const std::string& name) {
  for (const auto& s : r.steps)
    if (s.name == name) return s;
  ADD_FAILURE() << "no step " << name;
  return r.steps.front();
}

double measured(const rp::StepRecord& s, const std::string& name) {
  for (const auto& m : s.measurements)
    if (m.name == name) return m.value.get<double>();
  ADD_FAILURE() << "no measurement " << name << " in " << s.name;
  return 0;
}

}  // namespace

TEST(FixtureStation, ExpandsIntoACheckedPromptWaitSettleAndCapture) {
  const auto p = load(kPlate);
  ASSERT_EQ(p.main.size(), 9u);
  std::vector<std::string> names;
  for (const auto& s : p.main)
    names.push_back(s.name);
  EXPECT_EQ(names, (std::vector<std::string>{
                       "prompt surface-plate roll 0 pitch 0 heading 0 (station h0)",
                       "wait_ins aligned (station h0)", "settle (station h0)", "capture h0",
                       "prompt surface-plate roll 0 pitch 0 heading 180 (station h180)",
                       "wait_ins aligned (station h180)", "settle (station h180)", "capture h180",
                       "compute m2"}));
  const auto& first = std::get<rp::PromptStep>(p.main[0].action);
  ASSERT_TRUE(first.fixture);
  EXPECT_EQ(first.text, "Put the INS on the plate");
  EXPECT_EQ(first.fixture->fixture, "surface-plate");
  EXPECT_EQ(first.fixture->tolerance_deg, rp::kDefaultTurnToleranceDeg);
  EXPECT_EQ(first.fixture->settle.window.count(), 0.5);        // the station's settle
  EXPECT_EQ(first.fixture->until, rp::InsCondition::aligned);  // and its wait_ins
  const auto& second = std::get<rp::PromptStep>(p.main[4].action);
  EXPECT_EQ(second.fixture->pose.heading_deg, 180);
  EXPECT_EQ(second.fixture->tolerance_deg, 5);
  EXPECT_EQ(second.timeout.count(), 300);
  EXPECT_EQ(std::get<rp::CaptureStep>(p.main[7].action).options.name, "h180");
  for (const auto& s : p.main)
    EXPECT_FALSE(std::holds_alternative<rp::MoveStep>(s.action)) << "a fixture station moved";
}

TEST(FixtureStation, MistakesAreSaidWithWhatToWrite) {
  auto bad = [](const std::string& station) {
    return messages(
        rp::parse_procedure("name: x\nmain:\n  - station: " + station + "\n", "x.yaml", {})
            .diagnostics);
  };
  EXPECT_NE(bad("{name: a, fixture: plate, pose: {roll: 0, pitch: 0, heading: 0}}")
                .find("needs pose: {roll, pitch, "
                      "heading} (its pose on the "
                      "fixture) and prompt:"),
            std::string::npos);
  EXPECT_NE(bad("{name: a, fixture: plate, axes: {outer: 0}, prompt: go}")
                .find("'axes' is the "
                      "table's"),
            std::string::npos);
  EXPECT_NE(bad("{name: a, pose: {roll: 0, pitch: 0, heading: 0}, prompt: go}")
                .find("prompt: belongs to a station "
                      "on a fixture"),
            std::string::npos);
  EXPECT_NE(
      bad("{name: a, fixture: plate, pose: {roll: 0, pitch: 0, heading: 0}, prompt: {text: go, "
          "tolerance_deg: 0}}")
          .find("tolerance_deg 0 must be above 0 and at most 90 deg"),
      std::string::npos);
  const auto plain =
      messages(rp::parse_procedure("name: x\nmain:\n  - prompt: {text: go, tolerance_deg: 3}\n",
                                   "x.yaml", {})
                   .diagnostics);
  EXPECT_NE(plain.find("tolerance_deg belongs to a prompt on a fixture"), std::string::npos)
      << plain;
}

TEST(FixtureStation, TheValidatorKnowsTheRigsFixturesAndWhetherItHasATable) {
  const auto p = load(kPlate);
  rp::RigLimits rig;
  EXPECT_EQ(messages(rp::validate(p, rig)), "");  // fixtures not known: not checked
  rig.fixtures = std::map<std::string, rp::FixtureSpec>{{"airframe", {}}};
  EXPECT_NE(messages(rp::validate(p, rig))
                .find("station on fixture 'surface-plate': the rig has no such fixture (its "
                      "fixtures: airframe): declare it under fixtures:"),
            std::string::npos);
  rig.fixtures->emplace("surface-plate", rp::FixtureSpec{});
  rig.has_table = false;
  EXPECT_EQ(messages(rp::validate(p, rig)), "");  // no table needed
  const auto on_table = load(
      "name: t\ndefaults:\n  capture: {duration_s: 2}\nsetup:\n  - drives: {on: true}\nmain:\n"
      "  - station: {name: a, pose: {roll: 0, pitch: 0, heading: 0}}\n"
      "  - station: {name: b, pose: {roll: 0, pitch: 0, heading: 90}}\n");
  const auto refused = messages(rp::validate(on_table, rig));
  EXPECT_NE(
      refused.find("plate.yaml:5: drives: this procedure needs the table, and the rig has none "
                   "(table: none in its configuration)"),
      std::string::npos)
      << refused;
  EXPECT_EQ(refused.find("move:"), std::string::npos) << "said once: " << refused;
  const auto method1 = messages(rp::validate(
      load(kPlate + "  - compute: {method: rate-table, name: m1, capture: h0}\n"), rig));
  EXPECT_NE(method1.find("capture 'h0' was taken on a manual fixture, where the table knows no "
                         "pose"),
            std::string::npos)
      << method1;
}

TEST(FixtureStation, TheValidatorRefusesAStationOnAFixtureWhileTheDrivesAreOn) {
  // The operator's hands at the INS beside a table that may move: drives off first.
  const std::string drives_on =
      "name: plate\ndefaults:\n  capture: {duration_s: 2}\nsetup:\n  - drives: {on: true}\n"
      "main:\n"
      "  - station: {name: h0, fixture: surface-plate, pose: {roll: 0, pitch: 0, heading: 0},\n"
      "              prompt: \"Put the INS on the plate\"}\n"
      "  - station: {name: h180, fixture: surface-plate, pose: {roll: 0, pitch: 0, heading: "
      "180},\n              prompt: \"Turn it\"}\n";
  const auto refused = messages(rp::validate(load(drives_on), rp::RigLimits{}));
  EXPECT_NE(refused.find("station on fixture 'surface-plate': the table's drives are on while "
                         "the operator's hands are at the INS: add '- drives: {on: false}'"),
            std::string::npos)
      << refused;
  EXPECT_EQ(refused.find("drives are on", refused.find("drives are on") + 1), std::string::npos)
      << "said once: " << refused;
  const std::string off_then_on =
      "name: plate\ndefaults:\n  capture: {duration_s: 2}\nsetup:\n  - drives: {on: true}\n"
      "main:\n  - drives: {on: false}\n"
      "  - station: {name: h0, fixture: surface-plate, pose: {roll: 0, pitch: 0, heading: 0},\n"
      "              prompt: \"Put the INS on the plate\"}\n"
      "  - prompt: {text: \"Put the INS back on the table\"}\n  - drives: {on: true}\n"
      "  - station: {name: t, pose: {roll: 0, pitch: 0, heading: 90}}\n";
  EXPECT_EQ(messages(rp::validate(load(off_then_on), rp::RigLimits{})), "");
}

TEST(FixtureStation, A184DegTurnPassesAndMethod2ComputesAsOnTheTable) {
  const auto p = load(kPlate);
  rp::testing::FakeRig rig;
  // The study's turn: heading 5.44 before, -178.56 after.
  rig.hands = hands(rig, {{0, 0, 5.44}, {0, 0, 189.44}});
  rp::RunOptions options;
  options.fixtures["surface-plate"] = {
      .kind = "manual", .flatness_sigma_deg = 0.001, .reseat_sigma_deg = 0.0005};
  const auto r = rp::run_procedure(p, rig, options);
  ASSERT_EQ(r.outcome, rp::Outcome::pass) << r.reason;
  EXPECT_EQ(r.prompts.size(), 2u);
  // 184 deg about the vertical is a rotation of 176 deg (the short way): within 5 of 180.
  EXPECT_NEAR(
      measured(step_named(r, "prompt surface-plate roll 0 pitch 0 heading 180 (station h180)"),
               "turned_deg"),
      176, 1e-6);
  const auto* m2 = r.result("m2");
  ASSERT_NE(m2, nullptr);
  // The 4 deg extra turn is a second-order term: products of the misalignment with it.
  EXPECT_NEAR(*m2->result.misalignment_deg.roll, rig.true_misalignment.roll_deg, 2e-3);
  EXPECT_NEAR(*m2->result.misalignment_deg.pitch, rig.true_misalignment.pitch_deg, 2e-3);
  EXPECT_EQ(m2->details["fixture"]["name"], "surface-plate");
  EXPECT_NEAR(m2->details["fixture"]["sigma_deg"].get<double>(), std::sqrt((1e-6 + 0.25e-6) / 2),
              1e-12);
  EXPECT_EQ(r.capture("h0")->fixture, "surface-plate");
  // No table pose on a fixture: the capture carries the pose the operator was asked for.
  EXPECT_TRUE(r.capture("h180")->pose.isApprox(rig::math::dcm_from_euler({0, 0, 180}), 1e-12));
  for (const auto& call : rig.calls)
    EXPECT_EQ(call.rfind("move", 0), std::string::npos) << call;
}

TEST(FixtureStation, TheFixturesTermsReplaceTheTablesInTheUncertainty) {
  const auto p = load(kPlate);
  rp::testing::FakeRig rig;
  rig.hands = hands(rig, {{0, 0, 0}, {0, 0, 180}});
  rp::RunOptions options;
  options.sensor.table_pose_sigma_deg = 0.5;  // would dominate, were it counted
  const auto perfect = rp::run_procedure(p, rig, options);
  ASSERT_EQ(perfect.outcome, rp::Outcome::pass) << perfect.reason;
  options.fixtures["surface-plate"] = {
      .kind = "manual", .flatness_sigma_deg = 0.02, .reseat_sigma_deg = 0.0};
  rig.hands = hands(rig, {{0, 0, 0}, {0, 0, 180}});
  rig.fixture_attitude.reset();
  const auto rough = rp::run_procedure(p, rig, options);
  const double u0 = *perfect.result("m2")->result.uncertainty_deg.roll;
  const double u1 = *rough.result("m2")->result.uncertainty_deg.roll;
  EXPECT_LT(u0, 0.05);  // the table's 0.5 deg is not in it
  EXPECT_NEAR(u1 * u1 - u0 * u0, 0.02 * 0.02 / 2, 1e-9);
}

TEST(FixtureStation, ATurnForgottenIsSaidAndPromptedAgain) {
  const auto p = load(kPlate);
  rp::testing::FakeRig rig;
  // Placed; then confirmed without a turn; then turned only 3.2 deg; then turned.
  rig.hands = hands(rig, {{0, 0, 0}, {0, 0, 0}, {0, 0, 3.2}, {0, 0, 180.5}});
  const auto r = rp::run_procedure(p, rig, {});
  ASSERT_EQ(r.outcome, rp::Outcome::pass) << r.reason;
  ASSERT_EQ(rig.prompts_shown.size(), 4u);
  EXPECT_EQ(rig.prompts_shown[1].text, "Turn the INS 180 deg on the plate");
  EXPECT_EQ(rig.prompts_shown[2].text,
            "the INS turned 0.0 deg, not about 180: turn it and confirm again. Turn the INS "
            "180 deg on the plate");
  EXPECT_EQ(rig.prompts_shown[3].text,
            "the INS turned 3.2 deg, not about 180: turn it and confirm again. Turn the INS 180 "
            "deg on the plate");
  EXPECT_EQ(rig.prompts_shown[3].step, rig.prompts_shown[1].step);  // the same step asks again
  EXPECT_EQ(r.prompts.size(), 4u);                                  // every answer is recorded
  EXPECT_NEAR(*r.result("m2")->result.misalignment_deg.roll, rig.true_misalignment.roll_deg, 1e-3);
}

TEST(FixtureStation, AfterMaxPromptsTheStepFailsWithWhatTheInsSaw) {
  auto text = kPlate;
  text.replace(text.find("tolerance_deg: 5}"), 17, "tolerance_deg: 5, max_prompts: 2}");
  const auto p = load(text);
  rp::testing::FakeRig rig;
  rig.hands = hands(rig, {{0, 0, 0}});  // never turned
  const auto r = rp::run_procedure(p, rig, {});
  EXPECT_EQ(r.outcome, rp::Outcome::fail);
  EXPECT_NE(r.reason.find("the INS turned 0.0 deg, not about 180, after 2 prompts (max_prompts)"),
            std::string::npos)
      << r.reason;
  EXPECT_EQ(rig.prompts_shown.size(), 3u);
  EXPECT_EQ(r.capture("h180"), nullptr);  // nothing captured where it was not
}

TEST(FixtureStation, AbortAndTimeoutAtAFixturesPromptEndTheRun) {
  const auto p = load(kPlate);
  rp::testing::FakeRig rig;
  rig.hands = hands(rig, {{0, 0, 0}});
  rig.prompt_answers["prompt surface-plate roll 0 pitch 0 heading 180 (station h180)"] = "abort";
  const auto aborted = rp::run_procedure(p, rig, {});
  EXPECT_EQ(aborted.outcome, rp::Outcome::aborted);
  EXPECT_EQ(rig.calls.back(), "stop_table");
  rp::testing::FakeRig late;
  late.hands = hands(late, {{0, 0, 0}});
  late.prompt_answers["prompt surface-plate roll 0 pitch 0 heading 180 (station h180)"] = "timeout";
  const auto timed_out = rp::run_procedure(p, late, {});
  EXPECT_EQ(timed_out.outcome, rp::Outcome::error);
  EXPECT_NE(timed_out.reason.find("(station h180)' at main/5 was not answered within 300 s"),
            std::string::npos)
      << timed_out.reason;
}

namespace {

// The operator's hands on a plate tilted by (roll, pitch) `tilt`, its azimuth 30 deg.
std::function<void(const rp::PromptRequest&)> hands_on(rp::testing::FakeRig& rig,
                                                       rig::math::Euler tilt,
                                                       std::vector<rig::math::Euler> poses) {
  return [&rig, tilt, poses, next = std::size_t(0)](const rp::PromptRequest&) mutable {
    if (next >= poses.size()) return;
    const Eigen::Matrix3d plate = rig::math::dcm_from_euler({tilt.roll_deg, tilt.pitch_deg, 30});
    rig.fixture_attitude = plate * rig::math::dcm_from_euler(poses[next++]);
  };
}

// The leak computed independently: the plate's normal is its z axis, R e_z, whose down
// component is cos(roll) cos(pitch) for a 321 rotation; a turn of 180 + e lets sin(e/2) of
// the tilt through.
double expected_leak(double tilt_roll, double tilt_pitch, double e) {
  const double d = std::numbers::pi / 180;
  const double tilt = std::acos(std::cos(tilt_roll * d) * std::cos(tilt_pitch * d)) / d;
  return tilt * std::sin(e * d / 2);
}

// The rig's surface plate, as config/rig-sim.yaml declares it.
rp::RunOptions with_the_plate() {
  rp::RunOptions options;
  options.fixtures["surface-plate"] = {
      .kind = "manual", .flatness_sigma_deg = 0.001, .reseat_sigma_deg = 0.0005};
  return options;
}

const std::string kStanding =
    "name: standing\n"
    "defaults:\n  capture: {duration_s: 2}\n"
    "setup:\n  - power: {on: true}\n"
    "main:\n"
    "  - station: {name: s0, fixture: surface-plate, pose: {roll: 0, pitch: 90, heading: 0},\n"
    "              prompt: \"Stand the INS on the plate\"}\n"
    "  - station: {name: s180, fixture: surface-plate, pose: {roll: 0, pitch: 90, heading: 180},\n"
    "              prompt: \"Turn it 180 deg about the vertical\"}\n"
    "  - compute: {method: standing-reversal, name: m3, before: s0, after: s180, x_up: true}\n";

}  // namespace

TEST(FixtureStation, AStandingTurnOf184DegLeaksSinHalfEOfThePlatesTiltIntoYaw) {
  const auto p = load(kStanding);
  rp::testing::FakeRig rig;
  rig.true_misalignment = {0.3, -0.4, 0.5};
  const rp::RunOptions options = with_the_plate();
  // Level plate, exact half turn: no leak, the sigma without it.
  rig.hands = hands_on(rig, {0, 0, 0}, {{0, 90, 0}, {0, 90, 180}});
  const auto level = rp::run_procedure(p, rig, options);
  ASSERT_EQ(level.outcome, rp::Outcome::pass) << level.reason;
  const auto* m3level = level.result("m3");
  ASSERT_NE(m3level, nullptr);
  EXPECT_NEAR(m3level->details["turn_leak_deg"].get<double>(), 0, 1e-9);
  const double u0 = *m3level->result.uncertainty_deg.yaw;
  // The plate tilted by (0.2, -0.25) deg and a turn of 184: the yaw is off by up to the leak,
  // which the uncertainty now carries.
  rig.fixture_attitude.reset();
  rig.hands = hands_on(rig, {0.2, -0.25, 0}, {{0, 90, 0}, {0, 90, 184}});
  const auto tilted = rp::run_procedure(p, rig, options);
  ASSERT_EQ(tilted.outcome, rp::Outcome::pass) << tilted.reason;
  const auto* m3 = tilted.result("m3");
  ASSERT_NE(m3, nullptr);
  const double leak = expected_leak(0.2, -0.25, 4);  // 0.0112 deg
  EXPECT_NEAR(m3->details["turn_error_deg"].get<double>(), 4, 1e-6);
  EXPECT_NEAR(m3->details["turn_leak_deg"].get<double>(), leak, 1e-6);
  const double u1 = *m3->result.uncertainty_deg.yaw;
  EXPECT_NEAR(u1 * u1 - u0 * u0, leak * leak, 1e-9);
  const double error = *m3->result.misalignment_deg.yaw - rig.true_misalignment.heading_deg;
  EXPECT_GT(std::abs(error), 0.3 * leak);   // the leak is real: not a term that cannot matter
  EXPECT_LT(std::abs(error), leak + 5e-4);  // ... and bounded by it (second order: 5e-4)
}

TEST(FixtureStation, ALevelTurnLeaksSinHalfEOfTheTiltWithETheTurnNotTheTilt) {
  const auto p = load(kPlate);
  rp::testing::FakeRig rig;
  rig.true_misalignment = {0.3, -0.4, 0.5};
  const rp::RunOptions options = with_the_plate();
  rig.hands = hands_on(rig, {0.15, 0.2, 0}, {{0, 0, 0}, {0, 0, 183}});
  const auto r = rp::run_procedure(p, rig, options);
  ASSERT_EQ(r.outcome, rp::Outcome::pass) << r.reason;
  const auto* m2 = r.result("m2");
  ASSERT_NE(m2, nullptr);
  // A deviation from the half turn counts the tilt twice over (about 3.2 deg here), e only the
  // turn: 3 deg.
  EXPECT_NEAR(m2->details["turn_error_deg"].get<double>(), 3, 1e-6);
  EXPECT_NEAR(m2->details["turn_axis_tilt_deg"].get<double>(), expected_leak(0.15, 0.2, 180),
              1e-6);  // sin(90 deg) = 1: the tilt itself
  const double leak = expected_leak(0.15, 0.2, 3);
  EXPECT_NEAR(m2->details["turn_leak_deg"].get<double>(), leak, 1e-6);
  for (auto [value, truth] :
       {std::pair{*m2->result.misalignment_deg.roll, rig.true_misalignment.roll_deg},
        std::pair{*m2->result.misalignment_deg.pitch, rig.true_misalignment.pitch_deg}})
    EXPECT_LT(std::abs(value - truth), leak + 3e-3);  // + the second-order terms of 0.5 deg
}
