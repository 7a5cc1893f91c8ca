// The engine against a rig modelled from the math (fake_rig.hpp): the calibration recovers the
// configured truth, every upload failure fails the run with its reason, an abort runs teardown
// and stops the table, verification catches a missing upload.
#include <gtest/gtest.h>

#include <algorithm>

#include "fake_rig.hpp"
#include "rig/procedure/engine.hpp"

namespace rp = rig::procedure;
using rp::testing::FakeRig;

namespace {

const std::string kCalibration = R"(name: engine-test
parameters:
  capture_s: {default: 3, type: number, unit: s}
setup:
  - drives: {on: true}
  - power: {on: true}
  - wait_ins: {until: aligned, timeout_s: 10}
main:
  - move: {pose: {roll: 180, pitch: 0, heading: 0}, speed_dps: 30}
  - settle: {spread_deg: 0.01, window_s: 1, timeout_s: 10}
  - capture: {name: roll180, duration_s: "${capture_s}"}
  - compute: {method: rate-table, name: m1, capture: roll180}
  - move: {pose: {roll: 0, pitch: 0, heading: 0}}
  - capture: {name: h0, duration_s: "${capture_s}"}
  - move: {pose: {roll: 0, pitch: 0, heading: 180}}
  - capture: {name: h180, duration_s: "${capture_s}"}
  - compute: {method: level-reversal, name: m2, before: h0, after: h180}
  - move: {axes: {inner: 0, middle: 90, outer: 0}}
  - capture: {name: s0, duration_s: "${capture_s}"}
  - move: {axes: {inner: 0, middle: 90, outer: 180}}
  - capture: {name: s180, duration_s: "${capture_s}"}
  - compute: {method: standing-reversal, name: m3, before: s0, after: s180, x_up: true}
  - move: {axes: {inner: 180, middle: 0, outer: 0}}
  - capture: {name: r180, duration_s: "${capture_s}"}
  - compute: {method: roll-reversal, name: m4, before: h0, after: r180}
  - upload: {from: m1}
  - wait_ins: {until: aligned, timeout_s: 10}
  - move: {pose: {roll: 0, pitch: 0, heading: 90}}
  - capture: {name: v_level, duration_s: "${capture_s}"}
  - verify: {name: level, capture: v_level}
  - move: {pose: {roll: 180, pitch: 0, heading: 0}}
  - capture: {name: v_roll180, duration_s: "${capture_s}"}
  - verify: {name: roll180, capture: v_roll180}
  - report: {compare: [m1, m2, m3, m4], final: m1}
teardown:
  - move: {axes: {inner: 0, middle: 0, outer: 0}}
  - power: {on: false}
)";

rp::Procedure load(const std::string& text) {
  rp::RigLimits limits;
  auto v = rp::validate_text(text, "engine-test.yaml", {}, limits);
  EXPECT_TRUE(v.ok()) << v.message();
  return *v.procedure;
}

std::string without_upload() {
  std::string text = kCalibration;
  const std::string line = "  - upload: {from: m1}\n";
  text.erase(text.find(line), line.size());
  return text;
}

// kCalibration with its roll180 capture written as `line`.
std::string with_roll180_capture(const std::string& line) {
  std::string text = kCalibration;
  const std::string from = "  - capture: {name: roll180, duration_s: \"${capture_s}\"}";
  text.replace(text.find(from), from.size(), line);
  return text;
}

const rp::StepRecord* step_named(const rp::RunRecord& r, const std::string& name) {
  for (const auto& s : r.steps)
    if (s.name == name) return &s;
  return nullptr;
}

bool teardown_ran(const FakeRig& rig) {
  return std::find(rig.calls.begin(), rig.calls.end(), "power off") != rig.calls.end();
}

}  // namespace

TEST(Engine, FullCalibrationRecoversTheTruth) {
  FakeRig rig;
  const auto procedure = load(kCalibration);
  const auto record = rp::run_procedure(procedure, rig, {});
  ASSERT_EQ(record.outcome, rp::Outcome::pass) << record.reason;
  EXPECT_TRUE(record.reason.empty());
  ASSERT_TRUE(record.misalignment_deg);
  EXPECT_EQ(record.final_source, "m1");
  EXPECT_NEAR((*record.misalignment_deg)[0], 0.12, 1e-9);
  EXPECT_NEAR((*record.misalignment_deg)[1], -0.05, 1e-9);
  EXPECT_NEAR((*record.misalignment_deg)[2], 0.2, 1e-9);

  // The reversal methods agree to second order, in the canonical sign.
  const auto& m2 = record.result("m2")->result.misalignment_deg;
  EXPECT_NEAR(*m2.roll, 0.12, 1e-3);
  EXPECT_NEAR(*m2.pitch, -0.05, 1e-3);
  EXPECT_FALSE(m2.yaw);
  EXPECT_NEAR(*record.result("m3")->result.misalignment_deg.yaw, 0.2, 1e-3);
  EXPECT_NEAR(*record.result("m4")->result.misalignment_deg.pitch, -0.05, 1e-3);
  EXPECT_NEAR(*record.result("m4")->result.misalignment_deg.yaw, 0.2, 1e-3);
  ASSERT_EQ(record.comparison.size(), 6u);
  for (const auto& c : record.comparison)
    EXPECT_TRUE(c.agree) << c.a << " vs " << c.b;

  ASSERT_EQ(record.uploads.size(), 1u);
  const auto& up = record.uploads[0];
  EXPECT_TRUE(up.pass) << up.message;
  EXPECT_TRUE(up.stored);
  EXPECT_EQ(up.written, (rig::ins::ParameterSet{0.12, -0.05, 0.2, true}));
  EXPECT_EQ(*up.stored_crc, up.expected_crc);
  EXPECT_EQ(up.expected_crc, rig::ins::expected_crc(up.written));
  EXPECT_EQ(*up.previous_active, rig::ins::ParameterSet{});

  ASSERT_EQ(record.verifies.size(), 2u);
  for (const auto& v : record.verifies) {
    EXPECT_TRUE(v.pass);
    EXPECT_TRUE(v.compensated);
    EXPECT_LT(v.residual_deg.cwiseAbs().maxCoeff(), 1e-5);
  }
  ASSERT_TRUE(record.ins);
  EXPECT_EQ(record.ins->serial, 987654u);
  EXPECT_TRUE(record.stop_table_called);
  EXPECT_EQ(rig.calls.back(), "stop_table");
  for (const auto& s : record.steps)
    EXPECT_EQ(s.outcome, rp::StepOutcome::pass) << s.name;

  const auto* capture = step_named(record, "capture roll180");
  ASSERT_NE(capture, nullptr);
  ASSERT_EQ(capture->measurements.size(), 3u);
  EXPECT_EQ(capture->measurements[2].name, "spread_deg");
  EXPECT_EQ(capture->measurements[2].high, 0.05);
}

TEST(Engine, ResultJsonCarriesTheRun) {
  FakeRig rig;
  const auto record = rp::run_procedure(load(kCalibration), rig, {});
  const auto j = rp::to_result_json(record);
  EXPECT_EQ(j["procedure"], "engine-test");
  EXPECT_EQ(j["outcome"], "pass");
  EXPECT_EQ(j["ins"]["serial"], 987654);
  EXPECT_NEAR(j["misalignment_deg"]["yaw"].get<double>(), 0.2, 1e-9);
  EXPECT_TRUE(j["methods"]["m2"]["misalignment_deg"]["yaw"].is_null());
  EXPECT_NEAR(j["methods"]["m2"]["raw_deg"]["roll"].get<double>(), -0.12, 1e-3);
  EXPECT_TRUE(j["methods"]["m1"]["uncertainty_deg"]["roll"].is_number());
  EXPECT_EQ(j["comparison_deg"].size(), 6u);
  EXPECT_EQ(j["upload"]["crc"], j["upload"]["expected_crc"]);
  EXPECT_FALSE(j["upload"]["previous"]["active"].is_null());
  EXPECT_TRUE(j["verify"]["pass"].get<bool>());
  EXPECT_EQ(j["verify"]["checks"].size(), 2u);
  EXPECT_EQ(j["steps"].size(), record.steps.size());
  EXPECT_EQ(j["captures"].size(), 8u);
  EXPECT_EQ(j["parameters"]["capture_s"], 3.0);
  EXPECT_EQ(j["started"].get<std::string>().back(), 'Z');
}

TEST(Engine, RecomputeFromCapturesGivesTheSameResults) {
  FakeRig rig;
  const auto procedure = load(kCalibration);
  const auto record = rp::run_procedure(procedure, rig, {});
  std::map<std::string, rp::CaptureResult> captures;
  for (const auto& c : record.captures) {
    // Through JSON and back, like a replay reading a session.
    auto again = rp::capture_from_json(rp::to_json(c));
    ASSERT_TRUE(again) << again.error().message();
    captures[c.name] = *again;
  }
  auto recomputed = rp::recompute_results(procedure, captures);
  ASSERT_TRUE(recomputed) << recomputed.error().message();
  const auto recorded = rp::to_result_json(record);
  for (const char* key : {"methods", "comparison_deg", "misalignment_deg", "final"})
    EXPECT_EQ((*recomputed)[key].dump(), recorded[key].dump()) << key;
  EXPECT_NEAR((*recomputed)["verify"]["residual_deg"]["roll"].get<double>(),
              recorded["verify"]["residual_deg"]["roll"].get<double>(), 1e-12);

  EXPECT_TRUE((*recomputed)["stopped_before_capture"].is_null());
  // A run that ended before a capture (aborted, failed): recomputed as far as it got.
  captures.erase("h180");
  auto shorter = rp::recompute_results(procedure, captures);
  ASSERT_TRUE(shorter) << shorter.error().message();
  EXPECT_EQ((*shorter)["stopped_before_capture"], "h180");
}

// Method 4 learns from its captures whether the INS aligned once for both readings: then only
// the averaging noise and the drift between them remain (default spec: 0.002 deg over 1000
// samples, 0.01 deg/h, 0.002 deg/sqrt(h)); a power cycle between them (a new alignment) keeps
// the model of two alignments.
TEST(Engine, RollReversalKnowsWhetherItsReadingsShareAnAlignment) {
  FakeRig rig;
  const auto record = rp::run_procedure(load(kCalibration), rig, {});
  ASSERT_EQ(record.outcome, rp::Outcome::pass) << record.reason;
  const auto* h0 = record.capture("h0");
  const auto* r180 = record.capture("r180");
  ASSERT_TRUE(h0 && r180);
  EXPECT_EQ(h0->alignment, 1u);
  EXPECT_EQ(r180->alignment, 1u);
  EXPECT_EQ(record.capture("v_level")->alignment, 2u);  // after the upload's re-power
  const auto* m4 = record.result("m4");
  ASSERT_NE(m4, nullptr);
  auto mid = [](const rp::CaptureResult& c) { return c.started + (c.finished - c.started) / 2; };
  const double apart = std::chrono::duration<double>(mid(*r180) - mid(*h0)).count();
  EXPECT_GT(apart, 10);  // moves, settles, captures on the fake rig's clock
  ASSERT_TRUE(m4->details.contains("alignment")) << m4->details.dump();
  EXPECT_EQ(m4->details["alignment"]["same"], true);
  EXPECT_NEAR(m4->details["alignment"]["seconds_apart"].get<double>(), apart, 1e-6);
  const double hours = apart / 3600;
  const double n = 0.002 / std::sqrt(1000.0);
  const double drift2 = std::pow(0.01 * hours, 2) + std::pow(0.002, 2) * hours;
  const double expected = std::sqrt(n * n / 2 + drift2 / 4);
  EXPECT_NEAR(*m4->result.uncertainty_deg.yaw, expected, 1e-9);
  EXPECT_NEAR(*m4->result.uncertainty_deg.pitch, expected, 1e-9);

  std::string text = kCalibration;
  const std::string at = "  - capture: {name: r180,";
  text.insert(text.find(at), "  - power_cycle: {off_s: 1}\n  - wait_ins: {until: aligned}\n");
  FakeRig repowered;
  const auto again = rp::run_procedure(load(text), repowered, {});
  ASSERT_EQ(again.outcome, rp::Outcome::pass) << again.reason;
  EXPECT_EQ(again.capture("r180")->alignment, 2u);
  const auto* m4b = again.result("m4");
  ASSERT_NE(m4b, nullptr);
  EXPECT_FALSE(m4b->details.contains("alignment"));
  EXPECT_GT(*m4b->result.uncertainty_deg.yaw, 0.03);  // the heading bias of two gyrocompassings
}

// The capture's alignment in its record: a count, or null when not known; read back from a
// session as outside input (absent and null: not known; anything else but an integer >= 0 is
// refused with the key's name).
TEST(Record, CaptureAlignmentRoundTripsAndIsCheckedWhenReadBack) {
  FakeRig rig;
  const auto record = rp::run_procedure(load(kCalibration), rig, {});
  ASSERT_FALSE(record.captures.empty());
  rp::CaptureResult c = record.captures.front();
  c.alignment = 7;
  auto j = rp::to_json(c);
  EXPECT_EQ(j["alignment"], 7);
  auto back = rp::capture_from_json(j);
  ASSERT_TRUE(back) << back.error().message();
  EXPECT_EQ(back->alignment, 7u);
  EXPECT_EQ(rp::to_json(*back), j);
  c.alignment = 0;
  j = rp::to_json(c);
  EXPECT_TRUE(j["alignment"].is_null());
  back = rp::capture_from_json(j);
  ASSERT_TRUE(back) << back.error().message();
  EXPECT_EQ(back->alignment, 0u);
  j.erase("alignment");  // a session recorded before alignments were counted
  back = rp::capture_from_json(j);
  ASSERT_TRUE(back) << back.error().message();
  EXPECT_EQ(back->alignment, 0u);
  for (const nlohmann::json& bad :
       {nlohmann::json("1"), nlohmann::json(-1), nlohmann::json(1.5), nlohmann::json(1e30),
        nlohmann::json(true), nlohmann::json::array({1}), nlohmann::json::object()}) {
    j["alignment"] = bad;
    auto refused = rp::capture_from_json(j);
    ASSERT_FALSE(refused) << bad.dump();
    EXPECT_NE(refused.error().message().find("alignment"), std::string::npos)
        << refused.error().message();
  }
}

// A capture on a rig without a table (table: none) has no table axes: null in its record, read
// back as none; axes given are read back as given, and a half-filled object is refused.
TEST(Record, CaptureWithoutTableAxesRoundTripsAsNull) {
  FakeRig rig;
  const auto record = rp::run_procedure(load(kCalibration), rig, {});
  ASSERT_FALSE(record.captures.empty());
  rp::CaptureResult c = record.captures.front();
  ASSERT_TRUE(c.axes.has_value()) << "the fake rig has a table";
  auto j = rp::to_json(c);
  EXPECT_TRUE(j["axes_deg"].is_object());
  auto back = rp::capture_from_json(j);
  ASSERT_TRUE(back) << back.error().message();
  ASSERT_TRUE(back->axes.has_value());
  EXPECT_DOUBLE_EQ(back->axes->outer_deg, c.axes->outer_deg);
  c.axes.reset();
  j = rp::to_json(c);
  EXPECT_TRUE(j["axes_deg"].is_null()) << j.dump();
  back = rp::capture_from_json(j);
  ASSERT_TRUE(back) << back.error().message();
  EXPECT_FALSE(back->axes.has_value());
  EXPECT_EQ(rp::to_json(*back), j);
  j["axes_deg"] = {{"inner", 0}, {"outer", 0}};
  const auto refused = rp::capture_from_json(j);
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.error().message().find("middle"), std::string::npos)
      << refused.error().message();
}

TEST(Engine, ActiveSetMismatchAfterRepowerFailsAndNothingPasses) {
  FakeRig rig;
  rig.corrupt_active_deg = 1e-3;
  const auto record = rp::run_procedure(load(kCalibration), rig, {});
  EXPECT_EQ(record.outcome, rp::Outcome::fail);
  EXPECT_NE(record.reason.find("main/18 upload m1: after the re-power the active set"),
            std::string::npos)
      << record.reason;
  ASSERT_EQ(record.uploads.size(), 1u);
  EXPECT_FALSE(record.uploads[0].pass);
  EXPECT_TRUE(record.verifies.empty());
  EXPECT_EQ(step_named(record, "verify level")->outcome, rp::StepOutcome::skipped);
  EXPECT_TRUE(teardown_ran(rig));
  EXPECT_EQ(rig.calls.back(), "stop_table");
  const auto j = rp::to_result_json(record);
  EXPECT_EQ(j["outcome"], "fail");
  EXPECT_FALSE(j["upload"]["pass"].get<bool>());
  EXPECT_TRUE(j["verify"].is_null());
}

TEST(Engine, CrcMismatchFails) {
  FakeRig rig;
  rig.corrupt_crc = true;
  const auto record = rp::run_procedure(load(kCalibration), rig, {});
  EXPECT_EQ(record.outcome, rp::Outcome::fail);
  EXPECT_NE(record.reason.find("stored CRC"), std::string::npos) << record.reason;
  EXPECT_FALSE(record.uploads[0].pass);
}

TEST(Engine, ReadBackMismatchStoresNothing) {
  FakeRig rig;
  rig.corrupt_read_back_deg = 2e-6;
  const auto record = rp::run_procedure(load(kCalibration), rig, {});
  EXPECT_EQ(record.outcome, rp::Outcome::fail);
  EXPECT_NE(record.reason.find("differs from written"), std::string::npos) << record.reason;
  EXPECT_NE(record.reason.find("nothing was stored"), std::string::npos);
  EXPECT_EQ(rig.stores, 0);
  EXPECT_FALSE(record.uploads[0].stored);
}

TEST(Engine, StoreFailureFails) {
  FakeRig rig;
  rig.fail_store = true;
  const auto record = rp::run_procedure(load(kCalibration), rig, {});
  EXPECT_EQ(record.outcome, rp::Outcome::fail);
  EXPECT_NE(record.reason.find("storing the parameters: SDO abort 0x08000020"), std::string::npos)
      << record.reason;
  EXPECT_FALSE(record.uploads[0].pass);
  EXPECT_TRUE(record.verifies.empty());
  EXPECT_EQ(rig.calls.back(), "stop_table");
}

namespace {

// The calibration on a rig whose INS is off by `misalignment`: the run fails, nothing written.
rp::RunRecord run_refused(const rig::math::Euler& misalignment) {
  FakeRig rig;
  rig.true_misalignment = misalignment;
  auto record = rp::run_procedure(load(kCalibration), rig, {});
  EXPECT_EQ(record.outcome, rp::Outcome::fail);
  EXPECT_EQ(rig.writes, 0);
  return record;
}

}  // namespace

TEST(Engine, MisalignmentOverTheLimitIsNotWritten) {
  const auto record = run_refused({1.5, 0, 0});
  // The compute already flags it (its measurement: the limit widened by the result's 2 sigma),
  // and stops the run before the upload.
  EXPECT_NE(record.reason.find("compute m1: roll_deg 1.5 deg is outside [-1.0"), std::string::npos)
      << record.reason;
}

// A result just over the limit, but inside it within its own 2 sigma, does not fail its compute;
// the upload's own check is the limit itself, so nothing is written.
TEST(Engine, AComputeJustOverTheLimitPassesTheUploadDoesNot) {
  const auto record = run_refused({1.004, 0, 0});
  EXPECT_EQ(record.reason.find("compute"), std::string::npos) << record.reason;
  EXPECT_NE(record.reason.find("upload m1: nothing written: roll misalignment 1.004 deg exceeds"),
            std::string::npos)
      << record.reason;
  for (const auto& step : record.steps) {
    if (step.kind == "compute") {
      EXPECT_EQ(step.outcome, rp::StepOutcome::pass) << step.name;
    }
  }
}

TEST(Engine, AbortMidRunRunsTeardownAndStopsTheTable) {
  FakeRig rig;
  rig.abort_on_capture = "h180";
  const auto record = rp::run_procedure(load(kCalibration), rig, {});
  EXPECT_EQ(record.outcome, rp::Outcome::aborted);
  EXPECT_NE(record.reason.find("aborted by the operator"), std::string::npos) << record.reason;
  EXPECT_EQ(step_named(record, "capture h180")->outcome, rp::StepOutcome::aborted);
  EXPECT_EQ(step_named(record, "compute m2")->outcome, rp::StepOutcome::skipped);
  EXPECT_EQ(step_named(record, "upload m1")->outcome, rp::StepOutcome::skipped);
  EXPECT_EQ(rig.writes, 0);
  EXPECT_TRUE(teardown_ran(rig));
  EXPECT_EQ(rig.stop_table_calls, 1);
  EXPECT_EQ(rig.calls.back(), "stop_table");
  EXPECT_EQ(rp::to_result_json(record)["outcome"], "aborted");
}

TEST(Engine, VerificationFailsWhenTheUploadIsSkipped) {
  FakeRig rig;
  const auto record = rp::run_procedure(load(without_upload()), rig, {});
  EXPECT_EQ(record.outcome, rp::Outcome::fail);
  ASSERT_EQ(record.verifies.size(), 1u);  // stop_on_failure: the second verify is skipped
  EXPECT_FALSE(record.verifies[0].pass);
  EXPECT_FALSE(record.verifies[0].compensated);
  EXPECT_NEAR(record.verifies[0].residual_deg.norm(), 0.24, 0.01);  // the whole misalignment
  EXPECT_NE(record.reason.find("verify level: capture 'v_level' was not compensated"),
            std::string::npos)
      << record.reason;
}

TEST(Engine, StopOnFailureFalseKeepsGoing) {
  FakeRig rig;
  std::string text = without_upload();
  text.replace(text.find("name: engine-test\n"), 18, "name: engine-test\nstop_on_failure: false\n");
  const auto record = rp::run_procedure(load(text), rig, {});
  EXPECT_EQ(record.outcome, rp::Outcome::fail);
  EXPECT_EQ(record.verifies.size(), 2u);
  EXPECT_EQ(step_named(record, "report")->outcome, rp::StepOutcome::pass);
}

TEST(Engine, MeasurementOutOfLimitsFailsTheStep) {
  FakeRig rig;
  const std::string text =
      with_roll180_capture("  - capture: {name: roll180, duration_s: 2, max_spread_deg: 0.001}");
  const auto record = rp::run_procedure(load(text), rig, {});
  EXPECT_EQ(record.outcome, rp::Outcome::fail);
  EXPECT_NE(record.reason.find("capture roll180: spread_deg 0.002 deg is above the limit 0.001"),
            std::string::npos)
      << record.reason;
  EXPECT_EQ(step_named(record, "compute m1")->outcome, rp::StepOutcome::skipped);
}

TEST(Engine, RigErrorIsAnErrorWithItsReason) {
  FakeRig rig;
  std::string text = kCalibration;
  text.replace(text.find("  - power: {on: true}\n"), 22, "");
  const auto record = rp::run_procedure(load(text), rig, {});
  EXPECT_EQ(record.outcome, rp::Outcome::error);
  EXPECT_EQ(record.reason, "setup/2 wait_ins aligned: the INS did not boot: it has no power");
  EXPECT_EQ(rig.calls.back(), "stop_table");
}

TEST(Engine, CompensatedCapturesAreRefusedByComputeAndDisableMakesThemRaw) {
  const rig::ins::ParameterSet old_set{0.3, 0.1, -0.2, true};
  FakeRig compensated;
  compensated.stored = old_set;
  auto record = rp::run_procedure(load(kCalibration), compensated, {});
  EXPECT_EQ(record.outcome, rp::Outcome::fail);
  EXPECT_NE(record.reason.find("compute m1: capture roll180 uncompensated false differs from the "
                               "expected true"),
            std::string::npos)
      << record.reason;

  std::string text = kCalibration;
  const std::string after = "  - wait_ins: {until: aligned, timeout_s: 10}\nmain:\n";
  text.replace(
      text.find(after), after.size(),
      "  - wait_ins: {until: aligned, timeout_s: 10}\n  - upload: {disable: true}\nmain:\n");
  FakeRig rig;
  rig.stored = old_set;
  record = rp::run_procedure(load(text), rig, {});
  ASSERT_EQ(record.outcome, rp::Outcome::pass) << record.reason;
  ASSERT_EQ(record.uploads.size(), 2u);
  EXPECT_EQ(record.uploads[0].from, "(disable)");
  EXPECT_EQ(record.uploads[0].written, rig::ins::ParameterSet{});
  EXPECT_EQ(*record.uploads[0].previous_active, old_set);
  EXPECT_NEAR((*record.misalignment_deg)[2], 0.2, 1e-9);
  EXPECT_EQ(rp::to_result_json(record)["upload"]["from"], "m1");
}

TEST(Engine, UploadOfAnExplicitSetGoesThroughTheSameSequenceAndCannotBeCutShort) {
  const std::string text = R"(name: restore
setup:
  - power: {on: true}
main:
  - upload: {from: "session S", set: {roll: 0.1234564, pitch: -0.2, yaw: 0.3, enabled: true}}
)";
  auto p = rp::parse_procedure(text, "restore.yaml", {});
  ASSERT_TRUE(p.ok()) << rp::to_string(p.diagnostics);
  EXPECT_TRUE(rp::validate(p.procedure, {}).empty());
  FakeRig rig;
  auto record = rp::run_procedure(p.procedure, rig, {});
  EXPECT_EQ(record.outcome, rp::Outcome::pass) << record.reason;
  ASSERT_EQ(record.uploads.size(), 1u);
  const auto& up = record.uploads[0];
  EXPECT_EQ(up.from, "session S");
  EXPECT_TRUE(up.pass);
  EXPECT_DOUBLE_EQ(up.written.roll_deg, 0.123456);  // the wire's resolution
  EXPECT_DOUBLE_EQ(rig.active.yaw_deg, 0.3);
  // Write, store and re-power ran with aborts held off.
  ASSERT_EQ(rig.interruptible_at.size(), 3u);
  for (bool interruptible : rig.interruptible_at)
    EXPECT_FALSE(interruptible);
  EXPECT_TRUE(rig.interruptible());
}

TEST(Engine, AnExplicitSetOverTheLimitIsRefusedByTheValidatorAndNotWritten) {
  const std::string text = R"(name: restore
main:
  - upload: {set: {roll: 4, pitch: -4, yaw: 4.5}}
)";
  auto p = rp::parse_procedure(text, "restore.yaml", {});
  ASSERT_TRUE(p.ok()) << rp::to_string(p.diagnostics);
  auto problems = rp::validate(p.procedure, {});
  ASSERT_FALSE(problems.empty());
  EXPECT_NE(problems[0].message.find("beyond the misalignment limit of 1 deg"), std::string::npos)
      << problems[0].message;
  // And should it run anyway, the upload's own range check refuses it before any write.
  FakeRig rig;
  rig.powered = true;
  auto record = rp::run_procedure(p.procedure, rig, {});
  EXPECT_EQ(record.outcome, rp::Outcome::fail);
  EXPECT_EQ(rig.writes, 0);
}

TEST(Engine, MovesNeedTheDrivesSwitchedOn) {
  auto p = rp::parse_procedure("name: x\nmain:\n  - move: {axes: {inner: 10, outer: 0}}\n",
                               "x.yaml", {});
  ASSERT_TRUE(p.ok()) << rp::to_string(p.diagnostics);
  auto problems = rp::validate(p.procedure, {});
  ASSERT_EQ(problems.size(), 1u);
  EXPECT_NE(problems[0].message.find("add '- drives: {on: true}'"), std::string::npos)
      << problems[0].message;
  auto with = rp::parse_procedure(
      "name: x\nsetup:\n  - drives: {on: true}\nmain:\n  - move: {axes: {inner: 10, outer: 0}}\n",
      "x.yaml", {});
  ASSERT_TRUE(with.ok());
  EXPECT_TRUE(rp::validate(with.procedure, {}).empty());
  FakeRig rig;
  auto record = rp::run_procedure(with.procedure, rig, {});
  EXPECT_EQ(record.outcome, rp::Outcome::pass) << record.reason;
  EXPECT_EQ(rig.calls.front(), "drives on");
}

// Until precise enough: the fake INS (std 0.002 deg on yaw, variance factor 4 from correlation)
// reaches 0.0002 deg after 400 samples, 4 s; the record keeps the sigma and the length.
TEST(Engine, CaptureUntilPreciseEnoughEndsWhenTheMeanIsKnownWellEnough) {
  FakeRig rig;
  const std::string text = with_roll180_capture(
      "  - capture: {name: roll180, until_sigma_deg: 0.0002, max_s: 30, min_s: 1}");
  const auto record = rp::run_procedure(load(text), rig, {});
  ASSERT_EQ(record.outcome, rp::Outcome::pass) << record.reason;
  const auto* c = record.capture("roll180");
  ASSERT_NE(c, nullptr);
  EXPECT_EQ(c->samples, 400u);
  ASSERT_TRUE(c->mean_sigma_deg);
  EXPECT_LE(c->mean_sigma_deg->maxCoeff(), 0.0002);
  const auto* step = step_named(record, "capture roll180");
  ASSERT_NE(step, nullptr);
  EXPECT_EQ(step->outcome, rp::StepOutcome::pass);
  std::vector<std::string> names;
  for (const auto& m : step->measurements)
    names.push_back(m.name);
  EXPECT_EQ(names, (std::vector<std::string>{"samples", "lost_fraction", "spread_deg",
                                             "mean_sigma_roll_deg", "mean_sigma_pitch_deg",
                                             "mean_sigma_yaw_deg", "duration_s"}));
  // The capture summary carries sigma and length, in result.json as in the API and the session.
  const auto j = rp::to_json(*c);
  EXPECT_NEAR(j["mean_sigma_deg"]["yaw"].get<double>(), 0.0002, 1e-12);
  EXPECT_NEAR(j["duration_s"].get<double>(), 4.0, 1e-6);
  EXPECT_EQ(j["samples"], 400);
  auto again = rp::capture_from_json(j);
  ASSERT_TRUE(again) << again.error().message();
  EXPECT_EQ(rp::to_json(*again), j);
  // A fixed-length capture records its sigma too.
  const auto* fixed = record.capture("h0");
  ASSERT_TRUE(fixed && fixed->mean_sigma_deg);
  EXPECT_NEAR(fixed->mean_sigma_deg->z(), 0.002 * std::sqrt(4.0 / 300), 1e-12);
}

TEST(Engine, CaptureUntilPreciseEnoughFailsAtMaxWithTheSigmaItReached) {
  FakeRig rig;
  rig.correlation_factor = 100;  // a vibrating rig: the mean converges 5x slower
  const std::string text =
      with_roll180_capture("  - capture: {name: roll180, until_sigma_deg: 0.0002, max_s: 5}");
  const auto record = rp::run_procedure(load(text), rig, {});
  EXPECT_EQ(record.outcome, rp::Outcome::fail);
  const auto* step = step_named(record, "capture roll180");
  ASSERT_NE(step, nullptr);
  EXPECT_EQ(step->outcome, rp::StepOutcome::fail);
  // 500 samples: yaw 0.002 * sqrt(100 / 500) = 0.000894, roll and pitch half that.
  EXPECT_NE(step->message.find("capture roll180: the standard error of the mean reached roll "
                               "0.000447 / pitch 0.000447 / yaw 0.000894 deg in 5 s (500 "
                               "samples), not until_sigma_deg 0.0002 on every axis; raise max_s, "
                               "or check the rig for vibration"),
            std::string::npos)
      << step->message;
  EXPECT_NE(record.reason.find("raise max_s"), std::string::npos) << record.reason;
  // The capture is kept (its sigma is in the record) and nothing is computed from it.
  ASSERT_NE(record.capture("roll180"), nullptr);
  EXPECT_EQ(step_named(record, "compute m1")->outcome, rp::StepOutcome::skipped);
}
