// The prompt step: how it is written (text, picture beside the procedure, timeout_s,
// expected_s), how the plan counts it (operator time, apart from the machine's), and how the
// engine runs it against a rig whose operator confirms, aborts or never answers.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>

#include "fake_rig.hpp"
#include "rig/procedure/engine.hpp"
#include "rig/procedure/plan.hpp"
#include "rig/procedure/procedure.hpp"

namespace rp = rig::procedure;
namespace fs = std::filesystem;

namespace {

/// A directory with a procedure file (written by `write`) and whatever pictures a test puts.
struct ProcedureDir {
  fs::path dir;
  ProcedureDir() {
    dir = fs::temp_directory_path() /
          ("rig-prompt-test-" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
           "-" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir);
    fs::create_directories(dir / "sub");
  }
  ~ProcedureDir() { fs::remove_all(dir); }
  fs::path write(const std::string& name, const std::string& bytes) const {
    std::ofstream(dir / name, std::ios::binary) << bytes;
    return dir / name;
  }
};

const std::string kPng("\x89PNG\r\n\x1a\n\0\0\0\rIHDR", 16);

std::string procedure(const std::string& prompt_body) {
  return "name: by-hand\nmain:\n  - name: turn-180\n    prompt: " + prompt_body + "\n";
}

::testing::AssertionResult has(const rp::Loaded& loaded, int line, const std::string& text) {
  for (const auto& d : loaded.diagnostics)
    if (d.line == line && d.message.find(text) != std::string::npos)
      return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure()
         << "no diagnostic at line " << line << " containing '" << text << "'; got:\n"
         << rp::to_string(loaded.diagnostics);
}

rp::Loaded load_in(const ProcedureDir& d, const std::string& text) {
  const auto file = d.write("by-hand.yaml", text);
  return rp::parse_procedure(text, file.string(), {});
}

}  // namespace

TEST(PromptStep, LoadsTextPictureTimeoutAndExpectedTime) {
  ProcedureDir d;
  d.write("plate.png", kPng);
  auto loaded = load_in(d, procedure("{text: \"Turn the INS 180 deg on the plate\", picture: "
                                     "plate.png, timeout_s: 900, expected_s: 45}"));
  ASSERT_TRUE(loaded.ok()) << rp::to_string(loaded.diagnostics);
  ASSERT_EQ(loaded.procedure.main.size(), 1u);
  const auto& step = loaded.procedure.main[0];
  EXPECT_EQ(step.name, "turn-180");
  EXPECT_EQ(step.kind(), "prompt");
  const auto& p = std::get<rp::PromptStep>(step.action);
  EXPECT_EQ(p.text, "Turn the INS 180 deg on the plate");
  EXPECT_EQ(p.picture, "plate.png");
  EXPECT_EQ(fs::path(p.picture_path), fs::canonical(d.dir / "plate.png"));
  EXPECT_DOUBLE_EQ(p.timeout.count(), 900);
  ASSERT_TRUE(p.expected.has_value());
  EXPECT_DOUBLE_EQ(p.expected->count(), 45);
}

TEST(PromptStep, DefaultsAreTenMinutesAndNoPicture) {
  auto loaded = rp::parse_procedure(procedure("{text: turn it}"), "x.yaml", {});
  ASSERT_TRUE(loaded.ok()) << rp::to_string(loaded.diagnostics);
  const auto& p = std::get<rp::PromptStep>(loaded.procedure.main[0].action);
  EXPECT_DOUBLE_EQ(p.timeout.count(), rp::kDefaultPromptTimeout.count());
  EXPECT_DOUBLE_EQ(p.timeout.count(), 600);
  EXPECT_FALSE(p.expected.has_value());
  EXPECT_TRUE(p.picture.empty());
  EXPECT_TRUE(p.picture_path.empty());
}

TEST(PromptStep, RefusesMissingTextBadTimesAndUnknownKeys) {
  EXPECT_TRUE(has(rp::parse_procedure(procedure("{timeout_s: 60}"), "x.yaml", {}), 4,
                  "prompt: missing required key 'text'"));
  EXPECT_TRUE(has(rp::parse_procedure(procedure("{text: t, timeout_s: 0}"), "x.yaml", {}), 4,
                  "prompt: timeout_s must be above 0 s, got 0"));
  EXPECT_TRUE(has(rp::parse_procedure(procedure("{text: t, timeout_s: soon}"), "x.yaml", {}), 4,
                  "prompt: timeout_s: expected a number"));
  EXPECT_TRUE(has(rp::parse_procedure(procedure("{text: t, timeout_s: 100000}"), "x.yaml", {}), 4,
                  "timeout_s 100000 s is more than 86400 s"));
  EXPECT_TRUE(
      has(rp::parse_procedure(procedure("{text: t, timeout_s: 60, expected_s: 120}"), "x.yaml", {}),
          4, "expected_s 120 s is more than its timeout_s 60 s"));
  EXPECT_TRUE(
      has(rp::parse_procedure(procedure("{text: t, timout_s: 60}"), "x.yaml", {}), 4, "timout_s"));
  EXPECT_TRUE(
      has(rp::parse_procedure(procedure("{text: " + std::string(2001, 'a') + "}"), "x.yaml", {}), 4,
          "text is 2001 bytes, more than 2000"));
}

TEST(PromptStep, ThePictureStaysInTheProcedureDirectoryAndIsAnImage) {
  ProcedureDir d;
  d.write("notes.png", "this is text, not a picture");
  d.write("sub/inner.png", kPng);
  const auto outside = fs::temp_directory_path() / "rig-prompt-test-outside.png";
  std::ofstream(outside, std::ios::binary) << kPng;
  fs::create_symlink(outside, d.dir / "link.png");

  EXPECT_TRUE(load_in(d, procedure("{text: t, picture: sub/inner.png}")).ok());
  EXPECT_TRUE(has(load_in(d, procedure("{text: t, picture: ../rig-prompt-test-outside.png}")), 4,
                  "is outside the procedure's directory"));
  EXPECT_TRUE(has(load_in(d, procedure("{text: t, picture: " + outside.string() + "}")), 4,
                  "is outside the procedure's directory"));
  EXPECT_TRUE(has(load_in(d, procedure("{text: t, picture: link.png}")), 4,
                  "is outside the procedure's directory"));
  EXPECT_TRUE(
      has(load_in(d, procedure("{text: t, picture: missing.png}")), 4, "does not exist in"));
  EXPECT_TRUE(
      has(load_in(d, procedure("{text: t, picture: notes.png}")), 4, "is not a PNG or JPEG image"));
  EXPECT_TRUE(has(load_in(d, procedure("{text: t, picture: sub}")), 4, "not a regular file"));
  fs::remove(outside);
}

TEST(PromptStep, ThePlanCountsOperatorTimeApartFromTheMachines) {
  rp::PlanOptions o;
  o.timing.ins_boot_s = 0.5;
  o.timing.ins_align_s = 2;
  auto v = rp::validate_text(
      "name: by-hand\nmain:\n"
      "  - {name: turn-180, prompt: {text: turn it, expected_s: 45}}\n"
      "  - capture: {name: a, duration_s: 5}\n"
      "  - prompt: {text: turn it back}\n",
      "x.yaml", {}, o.limits);
  ASSERT_TRUE(v.ok()) << v.message();
  o.sigmas = false;
  auto plan = rp::plan_procedure(*v.procedure, o);
  ASSERT_TRUE(plan.ok()) << plan.error().message();
  EXPECT_EQ(plan->prompts, 2u);
  EXPECT_DOUBLE_EQ(plan->operator_s, 45 + rp::kDefaultPromptExpected.count());
  EXPECT_DOUBLE_EQ(plan->machine_s, 5);
  EXPECT_DOUBLE_EQ(plan->total_s, plan->machine_s + plan->operator_s);
  EXPECT_EQ(plan->steps[0].detail, "operator, expected 45 s");
  EXPECT_EQ(plan->steps[2].detail, "operator, assumed 60 s (the step gives no expected_s)");
  const auto j = rp::to_json(*plan);
  EXPECT_DOUBLE_EQ(j["operator_s"].get<double>(), 105);
  EXPECT_DOUBLE_EQ(j["machine_s"].get<double>(), 5);
  EXPECT_DOUBLE_EQ(j["by_kind"]["operator_s"].get<double>(), 105);
  EXPECT_NE(rp::to_text(*plan).find("machine 5.0 s, operator 105.0 s (2 prompts"),
            std::string::npos)
      << rp::to_text(*plan);
}

namespace {
const char* kByHand = R"(name: by-hand
setup:
  - drives: {on: true}
  - power: {on: true}
  - wait_ins: {until: aligned}
main:
  - capture: {name: a, duration_s: 2}
  - name: turn-180
    prompt: {text: "Turn the INS 180 deg", timeout_s: 300}
  - capture: {name: b, duration_s: 2}
teardown:
  - drives: {on: false}
)";

rp::Procedure by_hand() {
  auto v = rp::validate_text(kByHand, "by-hand.yaml", {}, {});
  EXPECT_TRUE(v.ok()) << v.message();
  return v.procedure ? *v.procedure : rp::Procedure{};
}
}  // namespace

TEST(PromptStep, AConfirmedPromptLetsTheRunGoOnAndIsRecorded) {
  rp::testing::FakeRig rig;
  const auto record = rp::run_procedure(by_hand(), rig, {});
  EXPECT_EQ(record.outcome, rp::Outcome::pass) << record.reason;
  ASSERT_EQ(rig.prompts_shown.size(), 1u);
  EXPECT_EQ(rig.prompts_shown[0].step, "main/2");
  EXPECT_EQ(rig.prompts_shown[0].name, "turn-180");
  EXPECT_DOUBLE_EQ(rig.prompts_shown[0].timeout.count(), 300);
  ASSERT_EQ(record.prompts.size(), 1u);
  EXPECT_TRUE(record.prompts[0].answer.confirmed);
  const auto j = rp::to_result_json(record);
  ASSERT_TRUE(j.contains("prompts"));
  EXPECT_EQ(j["prompts"][0]["answer"], "confirm");
  EXPECT_EQ(j["prompts"][0]["note"], "by the test");
  EXPECT_EQ(j["prompts"][0]["by"], "uid 1000");
  EXPECT_EQ(j["prompts"][0]["via"], "unix");
  EXPECT_EQ(j["prompts"][0]["step"], "main/2");
  EXPECT_EQ(record.captures.size(), 2u);
}

namespace {

// The by-hand run with turn-180 answered `answer`: it ends `outcome` saying `reason`, after the
// one capture before the prompt.
rp::RunRecord run_answered(rp::testing::FakeRig& rig, const std::string& answer,
                           rp::Outcome outcome, const std::string& reason) {
  rig.prompt_answers["turn-180"] = answer;
  auto record = rp::run_procedure(by_hand(), rig, {});
  EXPECT_EQ(record.outcome, outcome);
  EXPECT_NE(record.reason.find(reason), std::string::npos) << record.reason;
  EXPECT_EQ(record.captures.size(), 1u);
  return record;
}

}  // namespace

TEST(PromptStep, AnAbortAnswerAbortsTheRunAndTeardownRuns) {
  rp::testing::FakeRig rig;
  const auto record =
      run_answered(rig, "abort", rp::Outcome::aborted,
                   "turn-180: the operator aborted the run at this prompt (uid 1000)");
  EXPECT_NE(std::find(rig.calls.begin(), rig.calls.end(), "drives off"), rig.calls.end());
  EXPECT_TRUE(record.stop_table_called);
  EXPECT_EQ(rp::to_result_json(record)["prompts"][0]["answer"], "abort");
}

TEST(PromptStep, ATimedOutPromptEndsTheRunAsAnErrorNamingTheStep) {
  rp::testing::FakeRig rig;
  const auto record = run_answered(rig, "timeout", rp::Outcome::error,
                                   "prompt 'turn-180' at main/2 was not answered within 300 s");
  EXPECT_FALSE(rp::to_result_json(record).contains("prompts"));
}

TEST(PromptStep, ARunWithoutPromptsKeepsResultJsonAsItWas) {
  rp::testing::FakeRig rig;
  auto v = rp::validate_text("name: x\nmain:\n  - power: {on: true}\n", "x.yaml", {}, {});
  ASSERT_TRUE(v.ok()) << v.message();
  EXPECT_FALSE(rp::to_result_json(rp::run_procedure(*v.procedure, rig, {})).contains("prompts"));
}
