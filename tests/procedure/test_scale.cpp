// Long procedures: the step limit (limits.max_steps), names listed in messages capped, and the
// loader, validator and plan at 10,000 stations (correct and complete; their time is a row of
// bench/run_bench.py, never asserted here).
#include <gtest/gtest.h>

#include <string>

#include "rig/procedure/plan.hpp"
#include "rig/procedure/procedure.hpp"

namespace rp = rig::procedure;

namespace {

std::string heading(int i, int n) {
  char text[32];
  std::snprintf(text, sizeof text, "%.6g", i * 360.0 / n);
  return text;
}

/// Method 2 with a repeat over n headings (bench/python/long_procedure.py writes the same): n
/// stations, 4 n + 6 steps. `tail` replaces the compute and report after the sweep.
std::string sweep(int n, const std::string& tail = "") {
  std::string headings;
  for (int i = 0; i < n; ++i)
    headings += (i ? ", " : "") + heading(i, n);
  return "name: sweep\n"
         "defaults:\n"
         "  settle: {spread_deg: 0.01, window_s: 0.5, timeout_s: 30}\n"
         "  capture: {duration_s: 4}\n"
         "setup:\n"
         "  - drives: {on: true}\n"
         "  - power: {on: true}\n"
         "  - wait_ins: {until: booted, timeout_s: 30}\n"
         "main:\n"
         "  - repeat:\n"
         "      over: {heading: [" +
         headings +
         "]}\n"
         "      steps:\n"
         "        - station: {name: \"h${heading}\", pose: {roll: 0, pitch: 0, heading: "
         "\"${heading}\"}}\n" +
         (tail.empty() ? "  - compute: {method: level-reversal, name: m2, before: h0, after: "
                         "h180}\n  - report: {compare: [m2]}\n"
                       : tail) +
         "teardown:\n"
         "  - power: {on: false}\n";
}

rp::RigLimits limits(std::size_t max_steps = rp::kDefaultMaxSteps) {
  rp::RigLimits l;
  l.travel[1] = {.min_deg = -95, .max_deg = 95};
  l.max_steps = max_steps;
  return l;
}

std::size_t steps_of(const rp::Procedure& p) {
  return p.setup.size() + p.main.size() + p.teardown.size();
}

}  // namespace

TEST(StepLimit, AProcedureBeyondTheLimitIsRefusedWithItsCountBeforeItIsExpanded) {
  // 2,500 stations are 10,000 steps, and 6 more: over the default 10,000.
  auto v = rp::validate_text(sweep(2500), "x.yaml", {}, limits());
  ASSERT_FALSE(v.ok());
  ASSERT_EQ(v.diagnostics.size(), 1u) << v.message();
  EXPECT_EQ(v.diagnostics[0].message,
            "procedure has 10,006 steps after expanding repeat and station (a station is a move, "
            "wait_ins, settle and capture), more than limits.max_steps 10,000: split it or raise "
            "the limit (limits.max_steps in the rig's configuration)");
  ASSERT_TRUE(v.procedure);
  EXPECT_EQ(steps_of(*v.procedure), 0u);  // nothing was expanded
}

TEST(StepLimit, TheLimitItselfIsAllowedAndTheConfigurationRaisesIt) {
  // 3 setup steps, 2 stations of 4, one more main step and one teardown step: 13.
  const std::string at_limit = sweep(2, "  - power: {on: false}\n");
  auto v = rp::validate_text(at_limit, "x.yaml", {}, limits(13));
  EXPECT_TRUE(v.ok()) << v.message();
  EXPECT_EQ(steps_of(*v.procedure), 13u);
  v = rp::validate_text(at_limit, "x.yaml", {}, limits(12));
  ASSERT_FALSE(v.ok());
  EXPECT_NE(v.message().find("has 13 steps"), std::string::npos) << v.message();
  EXPECT_NE(v.message().find("more than limits.max_steps 12"), std::string::npos);
  v = rp::validate_text(sweep(2500), "x.yaml", {}, limits(20000));
  EXPECT_TRUE(v.ok()) << v.message();
}

TEST(StepLimit, NestedRepeatsAreCountedWithoutExpandingThem) {
  // 1,000 x 1,000 stations: four million steps, counted from the two lists.
  std::string values;
  for (int i = 0; i < 1000; ++i)
    values += (i ? ", " : "") + std::to_string(i);
  const std::string text = "name: huge\nparameters:\n  many: {default: [" + values +
                           "], type: list}\nsetup:\n  - drives: {on: true}\nmain:\n"
                           "  - repeat:\n      over: {a: \"${many}\"}\n      steps:\n"
                           "        - repeat:\n            over: {b: [" +
                           values +
                           "]}\n            steps:\n"
                           "              - station: {name: \"s${a}-${b}\", pose: {roll: 0, "
                           "pitch: 0, heading: \"${b}\"}}\n";
  auto v = rp::validate_text(text, "x.yaml", {}, limits(rp::kMaxStepsCeiling));
  ASSERT_FALSE(v.ok());
  EXPECT_NE(v.message().find("procedure has 4,000,001 steps"), std::string::npos) << v.message();
  EXPECT_EQ(steps_of(*v.procedure), 0u);
}

TEST(StepLimit, AProcedureBuiltInCodeIsHeldToTheLimitToo) {
  rp::Procedure p;
  p.file = "code";
  rp::Step power;
  power.name = "power on";
  power.action = rp::PowerStep{};
  p.main.resize(11, power);
  auto problems = rp::validate(p, limits(10));
  ASSERT_EQ(problems.size(), 1u);
  EXPECT_NE(problems[0].message.find("has 11 steps"), std::string::npos);
  EXPECT_TRUE(rp::validate(p, limits(11)).empty());
}

TEST(CappedLists, AMissingCaptureListsTheFirstCapturesAndTheCount) {
  auto v = rp::validate_text(
      sweep(250, "  - compute: {method: rate-table, name: m1, capture: roll180}\n"), "x.yaml", {},
      limits());
  ASSERT_FALSE(v.ok());
  ASSERT_EQ(v.diagnostics.size(), 1u);
  EXPECT_EQ(v.diagnostics[0].message,
            "compute m1: capture 'roll180' is not defined before this step (captures so far: h0, "
            "h1.44, h2.88, h4.32, h5.76, h7.2, h8.64, h10.08, h11.52, h12.96, ... (250 in all))");
}

TEST(CappedLists, AMistakeInEveryStepGivesMessagesThatStayShort) {
  // 2,000 computes, each naming a capture that does not exist: 2,000 messages, each of them a
  // line, not a list of every capture so far (which grew with the square of the steps).
  std::string tail =
      "  - repeat:\n      over: {k: [" + std::string("0") +
      [] {
        std::string more;
        for (int i = 1; i < 2000; ++i)
          more += ", " + std::to_string(i);
        return more;
      }() +
      "]}\n      steps:\n"
      "        - compute: {method: rate-table, name: \"m${k}\", capture: \"x${k}\"}\n"
      "  - report: {compare: [m0]}\n";
  auto v = rp::validate_text(sweep(500, tail), "x.yaml", {}, limits());
  ASSERT_FALSE(v.ok());
  EXPECT_EQ(v.diagnostics.size(), 2000u);
  for (const auto& d : v.diagnostics)
    ASSERT_LT(d.message.size(), 250u) << d.message;
}

TEST(CappedLists, AnUndefinedParameterListsTheParametersCapped) {
  std::string parameters;
  for (int i = 0; i < 30; ++i)
    parameters += "  p" + std::to_string(i) + ": {default: 1, type: number}\n";
  auto v = rp::validate_text("name: x\nparameters:\n" + parameters +
                                 "setup:\n  - drives: {on: true}\nmain:\n"
                                 "  - move: {pose: {roll: 0, pitch: 0, heading: \"${q}\"}}\n",
                             "x.yaml", {}, limits());
  ASSERT_FALSE(v.ok());
  EXPECT_NE(v.message().find("(parameters: p0, p1, p10, p11, p12, p13, p14, p15, p16, p17, ... "
                             "(30 in all))"),
            std::string::npos)
      << v.message();
}

TEST(Comparison, AReportComparesAtMostKMaxComparedResults) {
  std::string tail = "  - repeat:\n      over: {k: [0";
  for (int i = 1; i < 65; ++i)
    tail += ", " + std::to_string(i);
  tail +=
      "]}\n      steps:\n"
      "        - compute: {method: level-reversal, name: \"m${k}\", before: h0, after: h180}\n";
  auto v = rp::validate_text(sweep(4, tail + "  - report: {}\n"), "x.yaml", {}, limits());
  ASSERT_FALSE(v.ok());
  EXPECT_NE(v.message().find("report: compares every result so far (no compare list): 65 "
                             "results, more than the 64 a comparison table takes"),
            std::string::npos)
      << v.message();
  v = rp::validate_text(sweep(4, tail), "x.yaml", {}, limits());  // no report step at all
  EXPECT_NE(v.message().find("the run compares every result at its end (it has no report step)"),
            std::string::npos)
      << v.message();
  v = rp::validate_text(sweep(4, tail + "  - report: {compare: [m0, m64]}\n"), "x.yaml", {},
                        limits());
  EXPECT_TRUE(v.ok()) << v.message();
}

TEST(Scale, TenThousandStationsLoadValidateAndPlanCompletely) {
  auto v = rp::validate_text(sweep(10000), "x.yaml", {}, limits(50000));
  ASSERT_TRUE(v.ok()) << v.message();
  const auto& p = *v.procedure;
  ASSERT_EQ(steps_of(p), 40006u);
  // Every station expanded the same way, its keys read from the document each time (a
  // station's merged keys once wrote into the document, so later iterations read it changed).
  for (int i = 0; i < 10000; i += 997) {
    const auto& move = std::get<rp::MoveStep>(p.main[4 * i].action);
    ASSERT_TRUE(move.pose);
    EXPECT_DOUBLE_EQ(move.pose->heading_deg, i * 0.036);
    EXPECT_EQ(std::get<rp::WaitInsStep>(p.main[4 * i + 1].action).until, rp::InsCondition::aligned);
    EXPECT_DOUBLE_EQ(std::get<rp::SettleStep>(p.main[4 * i + 2].action).options.spread_deg, 0.01);
    EXPECT_EQ(std::get<rp::CaptureStep>(p.main[4 * i + 3].action).options.name,
              "h" + heading(i, 10000));
    EXPECT_EQ(p.main[4 * i + 3].where.line, 13);
  }
  rp::PlanOptions o;
  o.limits = limits(50000);
  o.timing.ins_align_s = 2;
  auto plan = rp::plan_procedure(p, o);
  ASSERT_TRUE(plan.ok()) << plan.error().message();
  EXPECT_EQ(plan->steps.size(), 40006u);
  ASSERT_EQ(plan->sigmas.size(), 1u);
  EXPECT_EQ(plan->sigmas[0].result, "m2");
  EXPECT_EQ(plan->poses.size(), 2u);  // h0 and h180, the captures m2 uses
  EXPECT_GT(plan->capture_s, 39999.0);
}

TEST(Scale, AStationOrderSearchBeyondItsBoundKeepsTheOrderAsWritten) {
  rp::PlanOptions o;
  o.limits = limits(20000);
  o.order = true;
  auto v = rp::validate_text(sweep(2001, "  - power: {on: false}\n"), "x.yaml", {}, o.limits);
  ASSERT_TRUE(v.ok()) << v.message();
  auto plan = rp::plan_procedure(*v.procedure, o);
  ASSERT_TRUE(plan.ok()) << plan.error().message();
  ASSERT_EQ(plan->order.size(), 1u);
  EXPECT_EQ(plan->order[0].search,
            "as written: the search takes runs of up to 2000 stations, this one has 2001");
  EXPECT_EQ(plan->order[0].after, plan->order[0].before);
}
