// The loader and validator: what a good procedure becomes, and (the table at the end) one YAML
// fixture per kind of mistake, each asserting file:line and the message a person reads.
#include <gtest/gtest.h>

#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "rig/procedure/procedure.hpp"

namespace rp = rig::procedure;

namespace {

rp::RigLimits sim_limits() {
  rp::RigLimits limits;  // 3 axes, zero survey, continuous inner and outer
  limits.travel[1] = {.min_deg = -95, .max_deg = 95};
  return limits;
}

rp::Validation check(const std::string& text, const rp::Overrides& overrides = {},
                     const rp::RigLimits& limits = sim_limits()) {
  return rp::validate_text(text, "x.yaml", overrides, limits);
}

/// Asserts there is a diagnostic on `line` whose message contains `text`.
::testing::AssertionResult has(const rp::Validation& v, int line, const std::string& text) {
  for (const auto& d : v.diagnostics)
    if (d.file == "x.yaml" && d.line == line && d.message.find(text) != std::string::npos)
      return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure()
         << "no diagnostic at line " << line << " containing '" << text << "'; got:\n"
         << v.message();
}

const char* kGood = R"(name: good
description: a small valid procedure
parameters:
  capture_s: {default: 3, type: number, unit: s, min: 0.5, max: 60}
  headings: {default: [0, 180], type: list}
setup:
  - drives: {on: true}
  - power: {on: true}
  - wait_ins: {until: aligned, timeout_s: 30}
main:
  - repeat:
      over: {heading: "${headings}"}
      steps:
        - move: {pose: {roll: 0, pitch: 0, heading: "${heading}"}, speed_dps: 30}
        - capture: {name: "h${heading}", duration_s: "${capture_s}"}
  - move: {pose: {roll: 180, pitch: 0, heading: 0}}
  - capture: {name: roll180, duration_s: "${capture_s}"}
  - compute: {method: rate-table, name: m1, capture: roll180}
  - compute: {method: level-reversal, name: m2, before: h0, after: h180}
  - upload: {from: m1}
  - report: {compare: [m1, m2], final: m1}
teardown:
  - power: {on: false}
)";

}  // namespace

TEST(ProcedureLoad, GoodProcedureExpandsRepeatsAndSubstitutesParameters) {
  auto v = check(kGood);
  ASSERT_TRUE(v.ok()) << v.message();
  const auto& p = *v.procedure;
  EXPECT_EQ(p.name, "good");
  ASSERT_EQ(p.setup.size(), 3u);
  ASSERT_EQ(p.main.size(), 10u);
  const auto& move = std::get<rp::MoveStep>(p.main[2].action);
  ASSERT_TRUE(move.pose);
  EXPECT_DOUBLE_EQ(move.pose->heading_deg, 180);
  EXPECT_EQ(p.main[2].where.line, 14);  // the line inside the repeat
  EXPECT_EQ(std::get<rp::CaptureStep>(p.main[3].action).options.name, "h180");
  EXPECT_DOUBLE_EQ(std::get<rp::CaptureStep>(p.main[3].action).options.duration.count(), 3);
  EXPECT_EQ(p.main[3].name, "capture h180");
  EXPECT_EQ(p.parameter_values()["capture_s"], 3.0);
}

TEST(ProcedureLoad, OverridesAreTypedByTheDeclaredType) {
  auto v = check(kGood, {{"capture_s", "7.5"}, {"headings", "[0, 90, 180]"}});
  ASSERT_TRUE(v.ok()) << v.message();
  EXPECT_EQ(v.procedure->main.size(), 12u);
  EXPECT_DOUBLE_EQ(std::get<rp::CaptureStep>(v.procedure->main[1].action).options.duration.count(),
                   7.5);
  EXPECT_TRUE(v.procedure->parameters[0].overridden);
}

TEST(ProcedureLoad, EveryStepKindParsesToTheTypeKStepKindsNames) {
  // kStepKinds is the one list of kinds; a step of each kind must come back as that kind.
  static_assert(rp::kStepKindOf<rp::CaptureStep> == "capture");
  static_assert(rp::kStepKindOf<rp::ReportStep> == "report");
  const std::string bodies[] = {"power: {on: true}",
                                "drives: {on: true}",
                                "wait_ins: {until: aligned}",
                                "move: {pose: {roll: 0, pitch: 0, heading: 0}}",
                                "settle: {}",
                                "capture: {name: a, duration_s: 1}",
                                "compute: {method: rate-table, name: c, capture: a}",
                                "estimate: {name: e, captures: [a]}",
                                "upload: {from: c}",
                                "power_cycle: {}",
                                "verify: {name: v, capture: a}",
                                "report: {}",
                                "prompt: {text: turn it}"};
  std::string text = "name: x\nmain:\n";
  for (const auto& b : bodies)
    text += "  - " + b + "\n";
  auto loaded = rp::parse_procedure(text, "x.yaml", {});
  ASSERT_TRUE(loaded.ok()) << loaded.diagnostics.front().message;
  ASSERT_EQ(loaded.procedure.main.size(), rp::kStepKinds.size());
  // A step without a name is named by its reader's label; a reader that gives none, its kind.
  const std::string labels[] = {
      "power on", "drives on",   "wait_ins aligned", "move pose roll 0 pitch 0 heading 0",
      "settle",   "capture a",   "compute c",        "estimate e",
      "upload c", "power_cycle", "verify v",         "report",
      "prompt"};
  for (std::size_t i = 0; i < rp::kStepKinds.size(); ++i) {
    EXPECT_EQ(loaded.procedure.main[i].kind(), rp::kStepKinds[i]);
    EXPECT_EQ(loaded.procedure.main[i].action.index(), i);
    EXPECT_EQ(loaded.procedure.main[i].name, labels[i]);
  }
  auto off = rp::parse_procedure(
      "name: x\nmain:\n  - power: {on: false}\n  - drives: {on: false}\n", "x.yaml", {});
  ASSERT_TRUE(off.ok());
  EXPECT_EQ(off.procedure.main[0].name, "power off");
  EXPECT_EQ(off.procedure.main[1].name, "drives off");
  auto unknown = check("name: x\nmain:\n  - rotate: {by: 90}\n");
  EXPECT_TRUE(has(unknown, 3,
                  "steps: power, drives, wait_ins, move, settle, capture, compute, estimate, "
                  "upload, power_cycle, verify, report, prompt, repeat"));
}

TEST(ProcedureLoad, MissingFile) {
  auto v = rp::validate_file("/nonexistent/p.yaml", {}, sim_limits());
  ASSERT_FALSE(v.ok());
  EXPECT_NE(v.message().find("procedure '/nonexistent/p.yaml': no such file"), std::string::npos)
      << v.message();
  auto p = rp::load_procedure("/nonexistent/p.yaml", {});
  ASSERT_FALSE(p);
  EXPECT_TRUE(p.error() == rig::Errc::not_found);
}

const char* kStations = R"(name: st
parameters:
  capture_s: {default: 2, type: number}
defaults:
  move: {speed_dps: 30}
  settle: {spread_deg: 0.01, window_s: 0.5, timeout_s: 30}
  capture: {duration_s: "${capture_s}", max_spread_deg: 0.04}
setup:
  - drives: {on: true}
main:
  - station: {name: h0, pose: {roll: 0, pitch: 0, heading: 0}}
  - station: {name: s90, axes: {inner: 0, middle: 90, outer: 0}, capture: {duration_s: 5}, move: {speed_dps: 10}}
  - repeat:
      over: [{n: a, heading: 90}, {n: b, heading: 270}]
      steps:
        - station: {name: "l_${n}", pose: {roll: 0, pitch: 0, heading: "${heading}"}}
  - station: {name: here}
  - capture: {name: plain}
)";

TEST(ProcedureLoad, AStationExpandsIntoMoveWaitSettleCaptureOnItsOwnLine) {
  auto v = check(kStations);
  ASSERT_TRUE(v.ok()) << v.message();
  const auto& main = v.procedure->main;
  // 4 stations with a move, one without, one plain capture.
  ASSERT_EQ(main.size(), 4u * 4 + 3 + 1);
  const char* kinds[] = {"move", "wait_ins", "settle", "capture"};
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(main[i].kind(), kinds[i]);
    EXPECT_EQ(main[i].where.line, 11);
  }
  const auto& move = std::get<rp::MoveStep>(main[0].action);
  EXPECT_EQ(move.options.speed_dps, 30.0);  // from defaults
  EXPECT_EQ(std::get<rp::WaitInsStep>(main[1].action).until, rp::InsCondition::aligned);
  const auto& cap = std::get<rp::CaptureStep>(main[3].action);
  EXPECT_EQ(cap.options.name, "h0");
  EXPECT_EQ(cap.options.duration.count(), 2.0);
  EXPECT_EQ(cap.max_spread_deg, 0.04);
  // Overrides on the station win over the defaults.
  EXPECT_EQ(std::get<rp::MoveStep>(main[4].action).options.speed_dps, 10.0);
  EXPECT_EQ(std::get<rp::CaptureStep>(main[7].action).options.duration.count(), 5.0);
  // repeat over a list of records.
  EXPECT_EQ(std::get<rp::CaptureStep>(main[11].action).options.name, "l_a");
  EXPECT_EQ(std::get<rp::MoveStep>(main[12].action).pose->heading_deg, 270.0);
  EXPECT_EQ(std::get<rp::CaptureStep>(main[15].action).options.name, "l_b");
  // A station without a pose captures where the table is.
  EXPECT_EQ(main[16].kind(), "wait_ins");
  EXPECT_EQ(std::get<rp::CaptureStep>(main[18].action).options.name, "here");
  // Defaults apply to plain steps too.
  EXPECT_EQ(std::get<rp::CaptureStep>(main[19].action).options.duration.count(), 2.0);
}

TEST(ProcedureLoad, CaptureUntilPreciseEnough) {
  auto v = check(
      "name: x\nmain:\n"
      "  - capture: {name: a, until_sigma_deg: 0.0002, max_s: 30, min_s: 2}\n"
      "  - capture: {name: b, until_sigma_deg: 0.0002, max_s: 20}\n"
      "  - capture: {name: c, duration_s: 4}\n");
  ASSERT_TRUE(v.ok()) << v.message();
  const auto& a = std::get<rp::CaptureStep>(v.procedure->main[0].action).options;
  EXPECT_EQ(a.until_sigma_deg, 0.0002);
  EXPECT_EQ(a.duration.count(), 30.0);
  EXPECT_EQ(a.min_duration.count(), 2.0);
  const auto& b = std::get<rp::CaptureStep>(v.procedure->main[1].action).options;
  EXPECT_EQ(b.min_duration, rp::kDefaultMinCapture);
  const auto& c = std::get<rp::CaptureStep>(v.procedure->main[2].action).options;
  EXPECT_FALSE(c.until_sigma_deg);
  EXPECT_EQ(c.duration.count(), 4.0);
}

TEST(ProcedureLoad, CaptureUntilFromDefaultsAndStationOverrides) {
  auto v = check(
      "name: x\n"
      "parameters:\n  sigma: {default: 0.0003, type: number, unit: deg}\n"
      "defaults:\n  capture: {until_sigma_deg: \"${sigma}\", max_s: 20, min_s: 1.5}\n"
      "setup:\n  - drives: {on: true}\n"
      "main:\n"
      "  - station: {name: s0, pose: {roll: 0, pitch: 0, heading: 0}}\n"
      "  - station: {name: s1, capture: {duration_s: 4}}\n"
      "  - station: {name: s2, capture: {max_s: 40}}\n"
      "  - capture: {name: s3, until_sigma_deg: 0.001, max_s: 3}\n"
      "  - station: {name: s4, capture: {min_s: 30}}\n");
  EXPECT_TRUE(has(v, 13, "min_s 30 s is above max_s 20 s"));
  ASSERT_EQ(v.diagnostics.size(), 1u) << v.message();
  auto capture = [&](const std::string& name) {
    for (const auto& s : v.procedure->main)
      if (const auto* c = std::get_if<rp::CaptureStep>(&s.action); c && c->options.name == name)
        return c->options;
    ADD_FAILURE() << name;
    return rp::CaptureOptions{};
  };
  EXPECT_EQ(capture("s0").until_sigma_deg, 0.0003);
  EXPECT_EQ(capture("s0").duration.count(), 20.0);
  EXPECT_EQ(capture("s0").min_duration.count(), 1.5);
  // The station's fixed length replaces the defaults' until form, not conflicts with it.
  EXPECT_FALSE(capture("s1").until_sigma_deg);
  EXPECT_EQ(capture("s1").duration.count(), 4.0);
  EXPECT_EQ(capture("s2").until_sigma_deg, 0.0003);
  EXPECT_EQ(capture("s2").duration.count(), 40.0);
  EXPECT_EQ(capture("s3").until_sigma_deg, 0.001);
  EXPECT_EQ(capture("s3").duration.count(), 3.0);
  EXPECT_EQ(capture("s3").min_duration.count(), 1.5);  // min_s from the defaults, same form
}

// Every mistake a person can make in a procedure, as a table: the YAML text (with the --set
// overrides and the rig's limits it is checked against) and the diagnostics it must give, each
// by line and a part of its message. One case per kind of mistake; a case with several mistakes
// also checks that all are reported, not only the first.
namespace {

struct Expected {
  int line;
  std::string text;  ///< a part of the message
};

struct ErrorCase {
  std::string name;  ///< the test's name: letters and digits
  std::string yaml;
  std::vector<Expected> expected;
  std::optional<std::size_t> count = {};  ///< when given: exactly this many diagnostics
  std::vector<std::string> absent = {};   ///< no diagnostic's message contains these
  std::string first = {};                 ///< when given: the first diagnostic, to_string()
  rp::Overrides overrides = {};
  rp::RigLimits limits = sim_limits();
};

rp::RigLimits middle_travel_45() {
  auto limits = sim_limits();
  limits.travel[1] = {.min_deg = -45, .max_deg = 45};
  return limits;
}

rp::RigLimits two_axis_table() {
  auto limits = sim_limits();
  limits.geometry.axes = 2;
  return limits;
}

rp::RigLimits slow_lab_table() {
  auto limits = sim_limits();
  limits.max_speed_dps = 20;
  limits.max_accel_dps2 = 10;
  return limits;
}

const std::vector<ErrorCase>& error_cases() {
  static const std::vector<ErrorCase> cases = {
      {.name = "UnknownOverride",
       .yaml = kGood,
       .expected = {{4, "--set 'captur_s=3': the procedure has no parameter 'captur_s'"}},
       .overrides = {{"captur_s", "3"}}},
      {.name = "OverrideOfTheWrongType",
       .yaml = kGood,
       .expected = {{4,
                     "parameter 'capture_s': --set 'capture_s=long' value 'long' is not a "
                     "number"}},
       .overrides = {{"capture_s", "long"}}},
      {.name = "OverrideOutOfRange",
       .yaml = kGood,
       .expected = {{4, "100 is above max 60"}},
       .overrides = {{"capture_s", "100"}}},
      {.name = "OverrideNotAList",
       .yaml = kGood,
       .expected = {{5, "is not a list"}},
       .overrides = {{"headings", "5"}}},
      {.name = "ABadSetIsReportedOnceAndNotAsAnUndefinedLoopVariable",
       .yaml = kGood,
       .expected = {{4, "--set 'capture_s=abc' value 'abc' is not a number"}},
       .count = 1,
       .absent = {"undefined parameter"},
       .overrides = {{"capture_s", "abc"}}},
      {.name = "OverrideNotUtf8",
       .yaml = kGood,
       .expected = {{0, "not UTF-8"}},  // a --set is on no line of the file
       .overrides = {{"capture_s", "3\xFF"}}},
      {.name = "NotYaml",
       .yaml = "name: x\nmain:\n  - power: {on: true\n",
       .expected = {{4, "not valid YAML"}},  // where the parser found the map unclosed
       .count = 1},
      {.name = "TextNotUtf8",
       .yaml = "name: x\ndescription: a\nmain:\n  - power: {on: true}\n# caf\xE9\n",
       .expected = {{5, "not UTF-8 text (byte 0xE9)"}}},
      {.name = "UnknownStep",
       .yaml = "name: x\nmain:\n  - power: {on: true}\n  - rotate: {by: 90}\n",
       .expected = {{4, "unknown step 'rotate'; steps: power, drives, wait_ins"}}},
      {.name = "UnknownKeysAtEveryLevel",
       .yaml = "name: x\nauthor: me\nmain:\n"
               "  - move: {pose: {roll: 0, pich: 3}}\n"
               "  - capture: {name: a, duration_s: 2, lenght: 4}\n",
       .expected = {{2, "procedure: unknown key 'author'"},
                    {4, "move: pose: unknown key 'pich'; allowed keys: roll, pitch, heading"},
                    {4, "move: the drives are not switched on before this move"},
                    {5, "capture: unknown key 'lenght'"}}},
      {.name = "WrongTypes",
       .yaml = "name: x\nmain:\n"
               "  - power: {on: maybe}\n"
               "  - move: {pose: {roll: fast}}\n"
               "  - capture: {name: [a, b], duration_s: 2}\n"
               "  - settle: {spread_deg: 0.01, window_s: -1}\n",
       .expected = {{3, "power: on: expected true or false, got 'maybe'"},
                    {4, "move: pose: roll: expected a number, got 'fast'"},
                    {5, "capture: name: expected text, got a list"},
                    {6, "settle: window_s must be above 0 s, got -1"}}},
      {.name = "FrozenCheckCanBeTurnedOffButNotNegative",
       .yaml = "name: x\nmain:\n"
               "  - settle: {frozen_after_s: 0, stale_after_s: 1}\n"
               "  - capture: {name: a, duration_s: 2, frozen_after_s: -1}\n",
       .expected = {{4, "capture: frozen_after_s must be 0 s (off) or more, got -1"}},
       .count = 1},
      {.name = "MissingRequiredKeys",
       .yaml = "name: x\nmain:\n"
               "  - capture: {duration_s: 2}\n"
               "  - wait_ins: {timeout_s: 3}\n"
               "  - compute: {method: level-reversal, name: m, before: a}\n",
       .expected = {{3, "capture: missing required key 'name'"},
                    {4, "wait_ins: missing required key 'until'"},
                    {5, "compute level-reversal: missing required key 'after'"}}},
      {.name = "MissingName",
       .yaml = "description: no name\nmain:\n  - power: {on: true}\n",
       .expected = {{1, "procedure: missing required key 'name'"}}},
      {.name = "MissingMain",
       .yaml = "name: x\nsetup:\n  - power: {on: true}\n",
       .expected = {{1, "procedure: 'main' needs at least one step"}}},
      {.name = "UndefinedParameter",
       .yaml = "name: x\nmain:\n  - capture: {name: a, duration_s: \"${capture_time}\"}\n",
       .expected = {{3, "capture: duration_s: undefined parameter '${capture_time}'"}}},
      {.name = "UndefinedParameterInARepeatNamesTheVariablesThere",
       .yaml = "name: x\nsetup:\n  - drives: {on: true}\nmain:\n  - repeat:\n      over: {h: [0]}\n"
               "      steps:\n        - capture: {name: \"c${h}\", duration_s: \"${capture_s}\"}\n",
       .expected = {{8, "undefined parameter '${capture_s}'"},
                    {8, "(parameters: none; repeat variables here: h)"}}},
      {.name = "AParameterWithoutADefaultIsAnErrorOnItsLine",
       .yaml = "name: x\nparameters:\n  capture_s: {type: number}\nmain:\n  - power: {on: true}\n",
       .expected = {{3, "parameter 'capture_s': has no default; give one"}},
       .absent = {"not valid YAML"}},
      {.name = "TwoKindsInOneStepAndBadMethod",
       .yaml = "name: x\nmain:\n"
               "  - power: {on: true}\n    move: {pose: {roll: 0}}\n"
               "  - compute: {method: rate-tabel, name: m, capture: a}\n",
       .expected = {{4, "one step per list item: found both 'power' and 'move'"},
                    {5, "compute: unknown method 'rate-tabel'; methods: rate-table"}}},
      {.name = "PoseOutsidePitchRange",
       .yaml = "name: x\nmain:\n  - move: {pose: {roll: 0, pitch: 120, heading: 0}}\n",
       .expected = {{3, "move: pose: pitch 120 is outside [-90, 90]"}}},
      {.name = "PoseOutsideAxisTravel",
       .yaml = "name: x\nmain:\n  - move: {pose: {roll: 0, pitch: 60, heading: 0}}\n",
       .expected = {{3,
                     "move: pose (roll 0, pitch 60, heading 0) needs the middle axis at 60 deg, "
                     "outside its travel [-45, 45]"}},
       .limits = middle_travel_45()},
      {.name = "UnreachablePoseOnTwoAxisTable",
       .yaml = "name: x\nmain:\n  - move: {pose: {roll: 0, pitch: 90, heading: 0}}\n"
               "  - move: {axes: {inner: 0, middle: 10, outer: 0}}\n",
       .expected = {{3, "move: pose (roll 0, pitch 90, heading 0) is not reachable on this table"},
                    {4, "this is a 2-axis table: it has no middle axis; give middle 0, not 10"}},
       .limits = two_axis_table()},
      {.name = "SpeedOverLimit",
       .yaml = "name: x\nmain:\n  - move: {axes: {inner: 10, outer: 0}, speed_dps: 200}\n",
       .expected = {{3, "move: speed_dps 200 is outside (0, 60], the rig's speed limit"}}},
      {.name = "ASpeedFromAParameterNamesTheSetThatFixesIt",
       .yaml = "name: x\nparameters:\n  speed_dps: {default: 60, type: number}\nsetup:\n"
               "  - drives: {on: true}\nmain:\n"
               "  - move: {axes: {inner: 10, outer: 0}, speed_dps: \"${speed_dps}\", "
               "accel_dps2: 45}\n"
               "  - move: {axes: {inner: 20, outer: 0}}\n",
       .expected = {{7, "speed_dps 60 is outside (0, 20], the rig's speed limit"},
                    {7, "run with --set speed_dps=20"},
                    {7, "accel_dps2 45 is outside (0, 10]"},
                    {7, "give at most 10 here, or leave accel_dps2 out"}},
       .count = 2,  // the move without speeds is fine
       .limits = slow_lab_table()},
      {.name = "ComputeBeforeItsCapture",
       .yaml = "name: x\nmain:\n"
               "  - compute: {method: rate-table, name: m1, capture: roll180}\n"
               "  - capture: {name: roll180, duration_s: 2}\n",
       .expected = {{3,
                     "compute m1: capture 'roll180' is not defined before this step (captures "
                     "so far: none)"}}},
      {.name = "DuplicateCaptureNamesAfterLoopExpansion",
       .yaml = "name: x\nmain:\n  - repeat:\n      over: {heading: [0, 90]}\n      steps:\n"
               "        - move: {pose: {heading: \"${heading}\"}}\n"
               "        - capture: {name: level, duration_s: 2}\n",
       .expected = {{7, "capture level: capture name 'level' is used twice"}}},
      {.name = "UploadFromUnknownOrPartialSource",
       .yaml = "name: x\nmain:\n"
               "  - capture: {name: a, duration_s: 2}\n"
               "  - capture: {name: b, duration_s: 2}\n"
               "  - compute: {method: level-reversal, name: m2, before: a, after: b}\n"
               "  - upload: {from: m2}\n"
               "  - upload: {from: m9}\n"
               "  - report: {compare: [m2, m7], final: m2}\n",
       .expected = {{6,
                     "upload: 'm2' (level-reversal) gives roll and pitch only; it needs all "
                     "three axes"},
                    {7, "upload: 'm9' is not a compute or estimate defined before this step"},
                    {8, "report: compare: 'm7' is not a compute or estimate"},
                    {8, "report: final: 'm2' (level-reversal) gives roll and pitch only"}}},
      {.name = "EstimateAndVerifyReferences",
       .yaml = "name: x\nmain:\n"
               "  - capture: {name: a, duration_s: 2}\n"
               "  - estimate: {name: mp, captures: [a]}\n"
               "  - verify: {name: v1, capture: nowhere, tolerance_deg: {roll: 0.1, pitch: 0.1, "
               "yaw: 0}}\n"
               "  - compute: {method: rate-table, name: mp, capture: a}\n",
       .expected = {{4, "estimate mp: needs at least 2 captures at different poses, got 1"},
                    {5, "verify v1: capture 'nowhere' is not defined before this step"},
                    {5, "verify v1: every tolerance_deg must be above 0"},
                    {6, "compute mp: result name 'mp' is already used"}}},
      {.name = "AllErrorsAreCollectedNotOnlyTheFirst",
       .yaml = "name: x\nmain:\n"
               "  - move: {pose: {roll: 0, pitch: 100, heading: 0}}\n"
               "  - capture: {name: a, duration_s: 2, colour: red}\n"
               "  - compute: {method: rate-table, name: m, capture: b}\n",
       .expected = {{3, "pitch 100 is outside"},
                    {3, "the drives are not switched on"},
                    {4, "unknown key 'colour'"},
                    {5, "capture 'b' is not defined"}},
       .count = 4,
       .first = "x.yaml:3: move: pose: pitch 100 is outside [-90, 90]"},
      {.name = "StationMistakesPointAtTheStationsLine",
       .yaml = "name: x\nsetup:\n  - drives: {on: true}\nmain:\n"
               "  - station: {name: a, pose: {roll: 0, pitch: 120, heading: 0}, capture: "
               "{duration_s: 1}}\n"
               "  - station: {name: a, axes: {inner: 0, middle: 100, outer: 0}, capture: "
               "{duration_s: 1, lenght: 2}}\n"
               "  - station: {pose: {roll: 0, pitch: 0, heading: 0}}\n"
               "defaults:\n  bogus: {x: 1}\n  capture: {name: c}\n",
       .expected = {{5, "pitch 120"},
                    {6, "needs the middle axis at 100 deg, outside its travel"},
                    {6, "capture name 'a' is used twice"},
                    {6, "unknown key 'lenght'"},
                    {7, "station: missing required key 'name'"},
                    {9, "defaults: 'bogus' is not a step kind"},
                    {10, "defaults: capture: a name cannot be a default"}}},
      {.name = "RepeatOverRecordsNeedsMaps",
       .yaml = "name: x\nmain:\n  - repeat:\n      over: [1, 2]\n      steps:\n"
               "        - power: {on: true}\n",
       .expected = {{4, "each record is a map of variables"}}},
      {.name = "CaptureUntilHostileValuesAndCombinations",
       .yaml = "name: x\nmain:\n"
               "  - capture: {name: a, until_sigma_deg: -0.001, max_s: 10}\n"
               "  - capture: {name: b, until_sigma_deg: nan, max_s: 10}\n"
               "  - capture: {name: c, until_sigma_deg: \"NaN\", max_s: 10}\n"
               "  - capture: {name: d, until_sigma_deg: 0.001, max_s: 5, min_s: 10}\n"
               "  - capture: {name: e, until_sigma_deg: 0.001}\n"
               "  - capture: {name: f, duration_s: 3, until_sigma_deg: 0.001, max_s: 10}\n"
               "  - capture: {name: g, duration_s: 3, max_s: 10}\n"
               "  - capture: {name: h, min_s: 1}\n"
               "  - capture: {name: i, until_sigma_deg: 0.001, max_s: -1}\n"
               "  - capture: {name: j, until_sigma_deg: 0.001, max_s: .inf}\n"
               "  - capture: {name: k, until_sigma_deg: 0.001, max_s: 10, min_s: -2}\n"
               "  - capture: {name: l, until_sigma_deg: 0, max_s: 10}\n"
               "  - capture: {name: m, until_sigma_deg: 5, max_s: 10}\n",
       .expected = {{3, "until_sigma_deg must be above 0 and at most 1 deg"},
                    {4, "until_sigma_deg: expected a number"},
                    {5, "until_sigma_deg: expected a number"},
                    {6, "min_s 10 s is above max_s 5 s"},
                    {7, "until_sigma_deg needs max_s"},
                    {8, "give duration_s (a fixed length) or until_sigma_deg"},
                    {9, "max_s applies only with until_sigma_deg"},
                    {10, "min_s applies only with until_sigma_deg"},
                    {10, "missing required key 'duration_s'"},
                    {11, "max_s must be above 0 s, got -1"},
                    {12, "max_s: expected a number"},
                    {13, "min_s must be 0 s (off) or more, got -2"},
                    {14, "until_sigma_deg must be above 0"},
                    {15, "until_sigma_deg must be above 0 and at most 1 deg"}},
       .count = 14},
  };
  return cases;
}

void PrintTo(const ErrorCase& c, std::ostream* os) {
  *os << c.name;
}

class ProcedureError : public ::testing::TestWithParam<ErrorCase> {};

}  // namespace

TEST_P(ProcedureError, IsReportedOnItsLine) {
  const auto& c = GetParam();
  auto v = check(c.yaml, c.overrides, c.limits);
  EXPECT_FALSE(v.ok());
  for (const auto& e : c.expected)
    EXPECT_TRUE(has(v, e.line, e.text));
  if (c.count) {
    EXPECT_EQ(v.diagnostics.size(), *c.count) << v.message();
  }
  for (const auto& text : c.absent)
    EXPECT_EQ(v.message().find(text), std::string::npos) << v.message();
  if (!c.first.empty()) {
    ASSERT_FALSE(v.diagnostics.empty());
    EXPECT_EQ(v.diagnostics[0].to_string(), c.first);
  }
}

INSTANTIATE_TEST_SUITE_P(Cases, ProcedureError, ::testing::ValuesIn(error_cases()),
                         [](const ::testing::TestParamInfo<ErrorCase>& info) {
                           return info.param.name;
                         });
