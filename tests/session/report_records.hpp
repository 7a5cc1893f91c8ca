#pragma once
// Run records that reach every branch of report.md (rig/daemon/report.hpp): one rich (every
// section, every kind of upload, measurement and limit), one sparse (no INS, a partial
// misalignment, a `best` that found nothing, text that needs escaping), one empty. Their
// reports are pinned by tests/daemon/fixtures/report-*.md.
#include <chrono>
#include <cmath>
#include <limits>

#include "rig/math/attitude.hpp"
#include "rig/procedure/engine.hpp"

namespace rig::testing {

inline procedure::Clock::time_point at_ms(long long ms) {
  return procedure::Clock::time_point(std::chrono::milliseconds(ms));
}

inline procedure::RunRecord rich_record() {
  namespace rp = procedure;
  rp::RunRecord r;
  r.procedure = "full-calibration";
  r.file = "procedures/full-calibration.yaml";
  r.parameters = {{"capture_s", 3.0}, {"label", "a|b"}};
  r.outcome = rp::Outcome::pass;
  r.started = at_ms(1798000000123);
  r.finished = at_ms(1798000612004);
  r.ins = ins::Identity{0x1234, 0xab, 0x10002, 987654};
  r.misalignment_deg = Eigen::Vector3d(0.123456789, -0.05, 0.2);
  r.final_source = "multipose";

  rp::ResultRecord m2;
  m2.name = "m2";
  m2.step_kind = "compute";
  m2.result.method = "level-reversal";
  m2.result.misalignment_deg = {0.1234, -0.0501, std::nullopt};
  m2.result.uncertainty_deg = {0.001, 0.0012, std::nullopt};
  m2.result.raw_deg = {0.12, -0.05, 0.7};
  rp::ResultRecord mp;
  mp.name = "multipose";
  mp.step_kind = "estimate";
  mp.result.method = "multi-pose";
  mp.result.misalignment_deg = {0.123456789, -0.05, 0.2};
  mp.result.uncertainty_deg = {0.0008, 0.0009, 0.004};
  mp.result.raw_deg = {0.123456789, -0.05, 0.2};
  r.results = {m2, mp};

  rp::ComparisonRecord agree{
      "m2", "multipose", {0.0001, -0.0001, std::nullopt}, {0.005, 0.005, std::nullopt}, true};
  rp::ComparisonRecord differ{"m2", "m9", {0.02, 0.0, 0.1}, {0.005, 0.005, 0.01}, false};
  r.comparison = {agree, differ};

  rp::BestChoice best;
  best.chosen = "multipose";
  best.candidates = {{"multipose", 0.0041}};
  best.checks = {agree};
  best.why = "multipose (1-sigma RSS 0.0041 deg | the smallest of 1)";
  r.best = best;

  rp::VerifyRecord v1{"verify-level",      "v_level", {0.001, -0.002, 0.01},
                      {0.025, 0.025, 0.2}, true,      true};
  rp::VerifyRecord v2{"verify-tilt",       "v_tilt", {0.03, 0.0, -0.3},
                      {0.025, 0.025, 0.2}, false,    false};
  r.verifies = {v1, v2};

  rp::UploadRecord neutral;
  neutral.from = "(disable)";
  neutral.written = {0, 0, 0, false};
  neutral.read_back = neutral.written;
  neutral.active = neutral.written;
  neutral.stored_crc = 0x0badf00d;
  neutral.expected_crc = 0x0badf00d;
  neutral.stored = true;
  neutral.pass = true;
  rp::UploadRecord given;
  given.from = "(set)";
  given.written = {0.5, 0.25, -0.125, true};
  given.expected_crc = 0x12;
  given.previous_pending = ins::ParameterSet{0.1, 0.2, 0.3, true};
  given.message = "the INS did not answer the store | timed out\nafter 2 s";
  rp::UploadRecord calibrated;
  calibrated.from = "multipose";
  calibrated.written = {0.123457, -0.05, 0.2, true};
  calibrated.read_back = calibrated.written;
  calibrated.active = calibrated.written;
  calibrated.stored_crc = 0xdeadbeef;
  calibrated.expected_crc = 0xdeadbeef;
  calibrated.previous_pending = ins::ParameterSet{0.5, 0.25, -0.125, true};
  calibrated.previous_active = ins::ParameterSet{0, 0, 0, false};
  calibrated.stored = true;
  calibrated.pass = true;
  r.uploads = {neutral, given, calibrated};

  auto step = [](rp::Phase phase, std::size_t index, std::string name, int line,
                 rp::StepOutcome outcome, std::string message) {
    rp::StepRecord s;
    s.phase = phase;
    s.index = index;
    s.kind = name;
    s.name = std::move(name);
    s.where.line = line;
    s.outcome = outcome;
    s.message = std::move(message);
    return s;
  };
  auto capture = step(rp::Phase::main, 3, "h|180", 21, rp::StepOutcome::fail,
                      "spread 0.003 deg | over\nthe limit");
  capture.kind = "capture";
  capture.measurements = {rp::Measurement::at_most("spread_deg", 0.003, 0.05, "deg"),
                          rp::Measurement::count_at_least("samples", 400, 1),
                          rp::Measurement::within("tilt", 0.5, -1, 1, "deg"),
                          rp::Measurement::equals("crc", 3735928559u, 3735928559u),
                          rp::Measurement::equals("state", "aligned", "aligned")};
  rp::Measurement low_only{"rate", 12.5, "deg/s", 10.0, std::nullopt, nullptr, true};
  rp::Measurement unbounded{"gap",   0.25, "s", 0.0, std::numeric_limits<double>::infinity(),
                            nullptr, false};
  rp::Measurement flag{"settled", true, "", std::nullopt, std::nullopt, nullptr, true};
  capture.measurements.push_back(low_only);
  capture.measurements.push_back(unbounded);
  capture.measurements.push_back(flag);
  r.steps = {
      step(rp::Phase::setup, 0, "power", 7, rp::StepOutcome::pass, ""), capture,
      step(rp::Phase::teardown, 1, "stop", 40, rp::StepOutcome::skipped, "an earlier step failed")};

  rp::CaptureResult c;
  c.name = "h0";
  c.mean = Eigen::Quaterniond(Eigen::AngleAxisd(0.01, Eigen::Vector3d::UnitX()));
  c.spread_deg = 0.0031;
  c.samples = 400;
  c.lost = 2;
  c.compensated = true;
  c.pose = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  rp::CaptureResult c2 = c;
  c2.name = "h180";
  c2.compensated = false;
  c2.lost = 0;
  c2.pose = Eigen::AngleAxisd(-M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  r.captures = {c, c2};

  rp::PromptRecord turn;
  turn.step = "main/2";
  turn.name = "turn-180";
  turn.text = "Turn the INS by hand | 180 deg\nabout its base";
  turn.picture = "turn.png";
  turn.answer = {"p-1",
                 true,
                 "done, cable re-routed",
                 "alice",
                 "unix",
                 at_ms(1798000100000),
                 at_ms(1798000160250)};
  rp::PromptRecord check;
  check.step = "main/5";
  check.name = "prompt";
  check.text = "Check the fixture";
  check.answer = {
      "p-2", false, "", "bob", "tcp 10.0.0.5", at_ms(1798000300000), at_ms(1798000301000)};
  r.prompts = {turn, check};
  return r;
}

inline procedure::RunRecord sparse_record() {
  namespace rp = procedure;
  rp::RunRecord r;
  r.procedure = "method2-level-reversal";
  r.file = "method2|x.yaml";
  r.outcome = rp::Outcome::aborted;
  r.reason = "the operator aborted | at\nthe prompt";
  r.started = at_ms(1798000000000);
  r.partial_misalignment_deg = math::AxisValues{0.1, -0.2, std::nullopt};
  r.final_source = "m2";
  rp::BestChoice best;
  best.why = "no result gives all three axes with an uncertainty | none\nsecond line";
  r.best = best;
  return r;
}

}  // namespace rig::testing
