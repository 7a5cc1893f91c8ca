// The plan: the motion-time model, the predicted sigmas against what a run reports, what each
// pose contributes, the station order, and hostile input.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "fake_rig.hpp"
#include "rig/procedure/engine.hpp"
#include "rig/procedure/plan.hpp"

namespace rp = rig::procedure;

namespace {

rp::PlanOptions sim_options() {
  rp::PlanOptions o;
  o.limits.travel[1] = {.min_deg = -100, .max_deg = 100};
  o.limits.max_speed_dps = 60;
  o.limits.max_accel_dps2 = 60;
  o.limits.move_speed_dps = 60;
  o.limits.move_accel_dps2 = 60;
  o.timing.ins_boot_s = 0.5;
  o.timing.ins_align_s = 2;
  o.timing.in_position_s = 0.1;
  return o;
}

std::string path(const std::string& name) {
  return std::string(RIG_SOURCE_DIR) + "/procedures/" + name;
}

rp::Procedure load(const std::string& text, const rp::PlanOptions& o) {
  auto v = rp::validate_text(text, "plan.yaml", {}, o.limits);
  EXPECT_TRUE(v.ok()) << v.message();
  return v.procedure ? *v.procedure : rp::Procedure{};
}

const rp::PredictedSigma* sigma(const rp::Plan& plan, const std::string& name) {
  for (const auto& s : plan.sigmas)
    if (s.result == name) return &s;
  return nullptr;
}

const rp::PoseContribution* pose(const rp::Plan& plan, const std::string& capture) {
  for (const auto& p : plan.poses)
    if (p.capture == capture) return &p;
  return nullptr;
}

}  // namespace

TEST(PlanMotion, TrapezoidAndTriangleFigures) {
  EXPECT_DOUBLE_EQ(rp::move_time_s(180, 60, 60), 4.0);  // 3 s cruise + 2 x 0.5 s ramps
  EXPECT_DOUBLE_EQ(rp::move_time_s(60, 60, 60), 2.0);   // just reaches 60 deg/s
  EXPECT_NEAR(rp::move_time_s(30, 60, 60), 2 * std::sqrt(0.5), 1e-12);  // triangular
  EXPECT_DOUBLE_EQ(rp::move_time_s(90, 30, 60), 3.5);                   // 90/30 + 30/60
  EXPECT_DOUBLE_EQ(rp::move_time_s(-90, 30, 60), 3.5);
  EXPECT_EQ(rp::move_time_s(0, 60, 60), 0);
  EXPECT_TRUE(std::isinf(rp::move_time_s(10, 0, 60)));
}

TEST(PlanMotion, ContinuousAxesTakeTheShortWay) {
  EXPECT_DOUBLE_EQ(rp::axis_travel_deg(170, -170, true), 20);
  EXPECT_DOUBLE_EQ(rp::axis_travel_deg(170, -170, false), 340);
  EXPECT_DOUBLE_EQ(rp::axis_travel_deg(0, 270, true), 90);
  EXPECT_DOUBLE_EQ(rp::axis_travel_deg(-90, 90, false), 180);
}

TEST(PlanMotion, TimelineOfBootMoveAlignSettleCapture) {
  auto o = sim_options();
  const auto p = load(
      "name: t\nmain:\n"
      "  - drives: {on: true}\n"
      "  - power: {on: true}\n"
      "  - wait_ins: {until: booted, timeout_s: 30}\n"
      "  - move: {pose: {roll: 0, pitch: 0, heading: 90}, speed_dps: 30, accel_dps2: 60}\n"
      "  - wait_ins: {until: aligned, timeout_s: 30}\n"
      "  - settle: {spread_deg: 0.01, window_s: 1, timeout_s: 30}\n"
      "  - capture: {name: a, duration_s: 5}\n"
      "  - move: {axes: {inner: 180, middle: -90, outer: 90}}\n"
      "  - settle: {spread_deg: 0.01, window_s: 1, timeout_s: 30}\n"
      "  - capture: {name: b, duration_s: 5}\n",
      o);
  auto plan = rp::plan_procedure(p, o);
  ASSERT_TRUE(plan) << plan.error().message();
  ASSERT_EQ(plan->steps.size(), 10u);
  EXPECT_NEAR(plan->steps[2].duration_s, 0.5, 1e-9);  // boot
  EXPECT_NEAR(plan->steps[3].duration_s, 3.6, 1e-9);  // 3.5 s profile + 0.1 s in position
  // It moved before it had aligned: the alignment starts again when the motion ends (0.5 + 3.5).
  EXPECT_NEAR(plan->steps[4].duration_s, 6.0 - 4.1, 1e-9);
  EXPECT_NEAR(plan->steps[5].duration_s, 1.0, 1e-9);
  EXPECT_NEAR(plan->steps[6].duration_s, 5.0, 1e-9);
  // Aligned INS: a move does not restart it. Inner 180 and middle 90 at 60/60: 4 s and 2.5 s.
  EXPECT_NEAR(plan->steps[7].duration_s, 4.1, 1e-9);
  EXPECT_NE(plan->steps[7].detail.find("inner 180.0 deg"), std::string::npos)
      << plan->steps[7].detail;
  EXPECT_NEAR(plan->total_s, 0.5 + 3.6 + 1.9 + 1 + 5 + 4.1 + 1 + 5, 1e-9);
  EXPECT_NEAR(plan->move_s, 7.7, 1e-9);
  EXPECT_NEAR(plan->capture_s, 10, 1e-9);
}

TEST(PlanMotion, UploadRepowersAndTheNextCaptureWaitsForTheAlignment) {
  auto o = sim_options();
  auto planned = rp::plan_file(path("full-calibration.yaml"), {}, o);
  ASSERT_TRUE(planned.plan) << rp::to_string(planned.diagnostics);
  const auto& steps = planned.plan->steps;
  auto find = [&](const std::string& name) {
    for (const auto& s : steps)
      if (s.name == name) return s;
    ADD_FAILURE() << name;
    return rp::PlannedStep{};
  };
  EXPECT_NEAR(find("upload best").duration_s, 1 + 0.5, 1e-9);  // off_s 1 + boot
  EXPECT_NEAR(find("wait_ins aligned (station verify_roll180)").duration_s, 2, 1e-9);
  // Eight stations, two verifications, 3 s captures.
  EXPECT_NEAR(planned.plan->capture_s, 30, 1e-9);
  EXPECT_GT(planned.plan->total_s, 60);
  EXPECT_LT(planned.plan->total_s, 80);
}

// The predicted sigmas are what the run reports for the same poses (the a-priori model), method
// 4's too: the fake rig's clock and alignments follow the plan's model, and with one alignment
// for both readings its pitch and yaw terms are equal, so the roll of its first reading that
// mixes them does not matter.
// The timeline alone (a run's time left) is the same timeline, without the predictions.
TEST(PlanMotion, TheTimelineAloneIsTheSameTimeline) {
  auto o = sim_options();
  auto full = rp::plan_file(path("full-calibration.yaml"), {}, o);
  o.sigmas = false;
  auto timeline = rp::plan_file(path("full-calibration.yaml"), {}, o);
  ASSERT_TRUE(full.plan && timeline.plan);
  EXPECT_EQ(timeline.plan->total_s, full.plan->total_s);
  ASSERT_EQ(timeline.plan->steps.size(), full.plan->steps.size());
  for (std::size_t i = 0; i < full.plan->steps.size(); ++i)
    EXPECT_EQ(timeline.plan->steps[i].start_s, full.plan->steps[i].start_s) << i;
  EXPECT_FALSE(full.plan->sigmas.empty());
  EXPECT_TRUE(timeline.plan->sigmas.empty());
  EXPECT_TRUE(timeline.plan->poses.empty());
}

TEST(PlanSigma, EqualsWhatARunOnTheSamePosesReports) {
  auto o = sim_options();
  auto planned = rp::plan_file(path("full-calibration.yaml"), {}, o);
  ASSERT_TRUE(planned.plan) << rp::to_string(planned.diagnostics);
  auto v = rp::validate_file(path("full-calibration.yaml"), {}, o.limits);
  ASSERT_TRUE(v.ok()) << v.message();
  rp::testing::FakeRig rig;
  // Small: method 2's second-order term grows with the angles it measures.
  rig.true_misalignment = {0.01, -0.02, 0.03};
  rp::RunOptions run;
  run.sensor = o.sensor;
  const auto record = rp::run_procedure(*v.procedure, rig, run);
  ASSERT_EQ(record.outcome, rp::Outcome::pass) << record.reason;
  std::size_t compared = 0;
  for (const auto& r : record.results) {
    const auto* s = sigma(*planned.plan, r.name);
    ASSERT_NE(s, nullptr) << r.name;
    const auto& u = r.result.uncertainty_deg;
    for (auto [reported, predicted] :
         {std::pair{u.roll, s->sigma_deg.roll}, std::pair{u.pitch, s->sigma_deg.pitch},
          std::pair{u.yaw, s->sigma_deg.yaw}}) {
      ASSERT_EQ(reported.has_value(), predicted.has_value()) << r.name;
      if (!reported) continue;
      EXPECT_NEAR(*predicted / *reported, 1.0, 0.02) << r.name;
      ++compared;
    }
  }
  EXPECT_EQ(compared, 3u + 2 + 1 + 2 + 3);  // m1, m2, m3, m4, multipose
  EXPECT_EQ(planned.plan->best, "multipose");
  const auto* m4 = sigma(*planned.plan, "m4");
  ASSERT_NE(m4, nullptr);
  EXPECT_LT(*m4->sigma_deg.yaw, 0.001);  // one alignment: no gyrocompass error
}

// The plan gives its captures the alignments the run would have: a power cycle between method
// 4's readings means two alignments, and the conservative model.
TEST(PlanSigma, APowerCycleBetweenTheRollReversalsReadingsKeepsTheConservativeModel) {
  auto o = sim_options();
  auto text = [](const std::string& between) {
    return "name: t\nmain:\n"
           "  - drives: {on: true}\n"
           "  - power: {on: true}\n"
           "  - wait_ins: {until: aligned, timeout_s: 30}\n"
           "  - capture: {name: a, duration_s: 3}\n"
           "  - move: {axes: {inner: 180, middle: 0, outer: 0}}\n" +
           between +
           "  - wait_ins: {until: aligned, timeout_s: 30}\n"
           "  - capture: {name: b, duration_s: 3}\n"
           "  - compute: {method: roll-reversal, name: m4, before: a, after: b}\n";
  };
  auto one = rp::plan_procedure(load(text(""), o), o);
  auto two = rp::plan_procedure(load(text("  - power_cycle: {off_s: 1}\n"), o), o);
  ASSERT_TRUE(one && two);
  const auto* s1 = sigma(*one, "m4");
  const auto* s2 = sigma(*two, "m4");
  ASSERT_TRUE(s1 && s2);
  // One alignment: 3 s captures (the spec's 10 s: N = 1000) 4.1 + 3 s apart (mid to mid).
  const double n = 0.002 / std::sqrt(1000.0), hours = 7.1 / 3600;
  const double drift2 = std::pow(0.01 * hours, 2) + std::pow(0.002, 2) * hours;
  EXPECT_NEAR(*s1->sigma_deg.yaw, std::sqrt(n * n / 2 + drift2 / 4), 1e-9);
  EXPECT_GT(*s2->sigma_deg.yaw, 0.03);
  EXPECT_GT(*s2->sigma_deg.pitch, *s1->sigma_deg.pitch);
}

TEST(PlanPoses, DroppingRoll180LosesMethod1AndRaisesTheEstimate) {
  auto planned = rp::plan_file(path("full-calibration.yaml"), {}, sim_options());
  ASSERT_TRUE(planned.plan) << rp::to_string(planned.diagnostics);
  const auto* p = pose(*planned.plan, "roll180");
  ASSERT_NE(p, nullptr);
  int m1_lost = 0, multipose_up = 0;
  for (const auto& c : p->changes) {
    if (c.result == "m1") {
      EXPECT_TRUE(c.result_lost);
      ++m1_lost;
    }
    if (c.result == "multipose" && c.without_deg && *c.without_deg > 1.05 * c.sigma_deg)
      ++multipose_up;
  }
  EXPECT_EQ(m1_lost, 3);
  EXPECT_GE(multipose_up, 1);
  // A pose no result uses is not listed; the verification captures are not used.
  EXPECT_EQ(pose(*planned.plan, "verify_roll180"), nullptr);
}

TEST(PlanPoses, WithoutTheOppositePoseTheLevelAxesAreUnobservable) {
  auto o = sim_options();
  const auto p = load(
      "name: t\ndefaults:\n  capture: {duration_s: 2}\nmain:\n"
      "  - drives: {on: true}\n"
      "  - power: {on: true}\n"
      "  - station: {name: h0, pose: {roll: 0, pitch: 0, heading: 0}}\n"
      "  - station: {name: h180, pose: {roll: 0, pitch: 0, heading: 180}}\n"
      "  - station: {name: roll180, pose: {roll: 180, pitch: 0, heading: 0}}\n"
      "  - station: {name: roll_p90, pose: {roll: 90, pitch: 0, heading: 0}}\n"
      "  - estimate: {name: e, captures: [h0, h180, roll180, roll_p90]}\n",
      o);
  auto plan = rp::plan_procedure(p, o);
  ASSERT_TRUE(plan) << plan.error().message();
  const auto* s = sigma(*plan, "e");
  ASSERT_NE(s, nullptr);
  ASSERT_TRUE(s->sigma_deg.roll && s->sigma_deg.pitch);
  const auto* drop = pose(*plan, "roll180");
  ASSERT_NE(drop, nullptr);
  bool roll_lost = false;
  for (const auto& c : drop->changes)
    if (c.result == "e" && c.axis == "roll") roll_lost = !c.result_lost && !c.without_deg;
  EXPECT_TRUE(roll_lost) << rp::to_text(*plan);
  // Without the level pose at heading 0 the pitch is known 10x worse.
  const auto* h0 = pose(*plan, "h0");
  ASSERT_NE(h0, nullptr);
  bool pitch_up = false;
  for (const auto& c : h0->changes)
    if (c.result == "e" && c.axis == "pitch")
      pitch_up = c.without_deg && *c.without_deg > 10 * c.sigma_deg;
  EXPECT_TRUE(pitch_up) << rp::to_text(*plan);
  EXPECT_NE(rp::to_text(*plan).find("unobservable"), std::string::npos);
}

TEST(PlanOrder, ABadOrderIsImprovedAndTheSavingPrinted) {
  auto o = sim_options();
  o.order = true;
  const auto p = load(
      "name: t\ndefaults:\n  capture: {duration_s: 2}\nmain:\n"
      "  - drives: {on: true}\n"
      "  - power: {on: true}\n"
      "  - station: {name: a0, pose: {roll: 0, pitch: 0, heading: 0}}\n"
      "  - station: {name: a180, pose: {roll: 0, pitch: 0, heading: 180}}\n"
      "  - station: {name: a10, pose: {roll: 0, pitch: 0, heading: 10}}\n"
      "  - station: {name: a170, pose: {roll: 0, pitch: 0, heading: 170}}\n"
      "  - station: {name: a20, pose: {roll: 0, pitch: 0, heading: 20}}\n"
      "  - compute: {method: level-reversal, name: m2, before: a0, after: a180}\n"
      "  - estimate: {name: e, captures: [a0, a10, a20, a170, a180]}\n",
      o);
  auto plan = rp::plan_procedure(p, o);
  ASSERT_TRUE(plan) << plan.error().message();
  ASSERT_EQ(plan->order.size(), 1u);
  const auto& s = plan->order[0];
  EXPECT_EQ(s.before, (std::vector<std::string>{"a0", "a180", "a10", "a170", "a20"}));
  EXPECT_EQ(s.after, (std::vector<std::string>{"a0", "a10", "a20", "a170", "a180"}));
  EXPECT_EQ(s.search, "all 120 orders");
  // 180 + 170 + 160 + 150 deg against 10 + 10 + 150 + 10 deg at 60/60.
  EXPECT_NEAR(s.travel_before_s, 4 + (170 / 60.0 + 1) + (160 / 60.0 + 1) + (150 / 60.0 + 1), 1e-9);
  EXPECT_NEAR(s.travel_after_s, 3 * 2 * std::sqrt(10 / 60.0) + (150 / 60.0 + 1), 1e-9);
  EXPECT_GT(s.saving_s(), 5);
  EXPECT_NEAR(plan->total_s - plan->ordered_total_s, s.saving_s(), 1e-9);
  EXPECT_NE(rp::to_text(*plan).find("saving"), std::string::npos);
}

TEST(PlanOrder, ManyStationsUseNearestNeighbourAndTwoOpt) {
  auto o = sim_options();
  o.order = true;
  std::string text =
      "name: t\ndefaults:\n  capture: {duration_s: 2}\nmain:\n  - drives: {on: true}\n  - power: "
      "{on: true}\n";
  const int headings[] = {0, 200, 20, 220, 40, 240, 60, 260, 80, 280};
  for (int h : headings)
    text += "  - station: {name: h" + std::to_string(h) +
            ", pose: {roll: 0, pitch: 0, heading: " + std::to_string(h) + "}}\n";
  auto plan = rp::plan_procedure(load(text, o), o);
  ASSERT_TRUE(plan) << plan.error().message();
  ASSERT_EQ(plan->order.size(), 1u);
  EXPECT_EQ(plan->order[0].search, "nearest neighbour + 2-opt");
  EXPECT_GT(plan->order[0].saving_s(), 5);
  EXPECT_EQ(plan->order[0].after.size(), 10u);
}

TEST(PlanOrder, TheStationACaptureWithoutAMoveNeedsStaysLast) {
  auto o = sim_options();
  o.order = true;
  auto planned = rp::plan_file(path("full-calibration.yaml"), {}, o);
  ASSERT_TRUE(planned.plan) << rp::to_string(planned.diagnostics);
  ASSERT_FALSE(planned.plan->order.empty());
  const auto& s = planned.plan->order[0];
  ASSERT_EQ(s.after.size(), 8u);
  EXPECT_EQ(s.after.back(), "roll180");  // verify_roll180 captures there without a move
  EXPECT_GE(s.saving_s(), -1e-9);
}

TEST(PlanHostile, AnInvalidProcedureGivesTheValidatorsErrors) {
  const auto dir = std::filesystem::path(::testing::TempDir());
  const auto file = (dir / "plan_bad.yaml").string();
  {
    std::ofstream out(file);
    out << "name: bad\nmain:\n  - drives: {on: true}\n  - move: {pose: {roll: 0, pitch: 120, "
           "heading: 0}}\n  - compute: {method: rate-table, name: m1, capture: nope}\n";
  }
  auto planned = rp::plan_file(file, {}, sim_options());
  EXPECT_FALSE(planned.plan);
  ASSERT_FALSE(planned.diagnostics.empty());
  bool line4 = false;
  for (const auto& d : planned.diagnostics)
    line4 = line4 || (d.line == 4 && d.file == file);
  EXPECT_TRUE(line4) << rp::to_string(planned.diagnostics);
  auto missing = rp::plan_file((dir / "no-such.yaml").string(), {}, sim_options());
  EXPECT_FALSE(missing.plan);
  EXPECT_FALSE(missing.diagnostics.empty());
  for (const char* junk : {"", "[", "name: x\nmain: 3\n", "\x01\x02: [}"}) {
    std::ofstream(file) << junk;
    auto p = rp::plan_file(file, {}, sim_options());
    EXPECT_FALSE(p.plan) << junk;
    EXPECT_FALSE(p.diagnostics.empty()) << junk;
  }
}

TEST(PlanShipped, EveryShippedProcedurePlans) {
  for (const auto& entry :
       std::filesystem::directory_iterator(std::string(RIG_SOURCE_DIR) + "/procedures")) {
    if (entry.path().extension() != ".yaml") continue;
    SCOPED_TRACE(entry.path().string());
    auto o = sim_options();
    o.order = true;
    auto planned = rp::plan_file(entry.path().string(), {}, o);
    ASSERT_TRUE(planned.plan) << rp::to_string(planned.diagnostics);
    EXPECT_GT(planned.plan->total_s, 5);
    EXPECT_TRUE(planned.plan->notes.empty()) << planned.plan->notes.front();
    EXPECT_LE(planned.plan->ordered_total_s, planned.plan->total_s + 1e-9);
    EXPECT_FALSE(rp::to_json(*planned.plan).dump().empty());
  }
}

// A station on a manual fixture: the table holds nothing, so the plan predicts the fixture's
// flatness and re-seat terms where a station on the table has the table's pose terms, as the run
// reports (docs/methods.md, "Methods 2-4 by hand").
TEST(PlanSigma, AStationOnAFixtureTakesTheFixturesTermsNotTheTables) {
  auto o = sim_options();
  o.sensor.table_pose_sigma_deg = 0.05;  // would dominate, were it counted
  o.limits.fixtures = std::map<std::string, rp::FixtureSpec>{
      {"surface-plate", {.kind = "manual", .flatness_sigma_deg = 0.004, .reseat_sigma_deg = 0.003}},
      {"airframe", {.kind = "manual", .flatness_sigma_deg = 0.002, .reseat_sigma_deg = 0.001}}};
  const auto u = rig::math::reading_uncertainty(o.sensor);
  const double level2 =
      u.level_bias_deg * u.level_bias_deg + u.level_noise_deg * u.level_noise_deg / 2;
  // Independently: half of each reading's variance, (flatness^2 + reseat^2) / 2.
  const double plate2 = (0.004 * 0.004 + 0.003 * 0.003) / 2;
  for (const char* name : {"method2-surface-plate.yaml", "method3-standing-reversal-by-hand.yaml",
                           "method4-airframe.yaml"}) {
    auto planned = rp::plan_file(path(name), {}, o);
    ASSERT_TRUE(planned.plan) << name << ": " << rp::to_string(planned.diagnostics);
    ASSERT_EQ(planned.plan->sigmas.size(), 1u) << name;
    const auto& s = planned.plan->sigmas[0].sigma_deg;
    if (std::string(name).find("method2") == 0) {
      EXPECT_NEAR(*s.roll, std::sqrt(level2 + plate2), 1e-9);
      EXPECT_NEAR(*s.pitch, std::sqrt(level2 + plate2), 1e-9);
    } else if (std::string(name).find("method3") == 0) {
      EXPECT_NEAR(*s.yaw, std::sqrt(level2 + plate2), 1e-9);
    } else {
      // One alignment for both readings: the INS's terms are tiny, the airframe's set it.
      EXPECT_NEAR(*s.pitch, std::sqrt((0.002 * 0.002 + 0.001 * 0.001) / 2), 2e-4);
      EXPECT_NEAR(*s.yaw, std::sqrt((0.002 * 0.002 + 0.001 * 0.001) / 2), 2e-4);
      EXPECT_LT(*s.yaw, 0.01);
    }
  }
}
