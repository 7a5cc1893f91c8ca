// report.md from its template (rig/session/report_markdown.hpp): pinned byte for byte against
// the reports the hand-written renderer gave (tests/session/fixtures/report-*.md), the operator
// answers section the certificate's model gives, and the shipped procedures' reports on a rig
// modelled from the math.
#include <gtest/gtest.h>

#include <filesystem>

#include "fake_rig.hpp"
#include "report_records.hpp"
#include "rig/base/text_file.hpp"
#include "rig/procedure/engine.hpp"
#include "rig/session/report_markdown.hpp"

namespace rp = rig::procedure;
namespace rd = rig::daemon;

namespace {

std::string fixture(const std::string& name) {
  auto text = rig::read_text_file(std::string(RIG_SOURCE_DIR) + "/tests/session/fixtures/" + name,
                                  rig::file_kind::session_file);
  EXPECT_TRUE(text) << text.error().message();
  return text ? *text : "";
}

std::string report(const rp::RunRecord& record) {
  auto md = rd::report_markdown(record);
  EXPECT_TRUE(md) << md.error().message();
  return md ? *md : "";
}

rp::RunRecord shipped_run(const std::string& name) {
  rp::RigLimits limits;  // the simulator's rig: 3 axes, perfect survey
  limits.travel[1] = {.min_deg = -100, .max_deg = 100};
  limits.max_speed_dps = 60;
  limits.max_accel_dps2 = 60;
  auto v = rp::validate_file(std::string(RIG_SOURCE_DIR) + "/procedures/" + name, {}, limits);
  EXPECT_TRUE(v.ok()) << v.message();
  rp::testing::FakeRig rig;
  rig.true_misalignment = {-0.3, 0.25, -0.4};
  if (!v.ok()) return {};
  return rp::run_procedure(*v.procedure, rig, {});
}

}  // namespace

// The reports of runs without a prompt are those the renderer before the template wrote.
TEST(ReportMarkdown, RunsWithoutPromptsRenderAsBefore) {
  auto rich = rig::testing::rich_record();
  rich.prompts.clear();
  EXPECT_EQ(report(rich), fixture("report-rich-no-prompts.md"));
  EXPECT_EQ(report(rig::testing::sparse_record()), fixture("report-sparse.md"));
  EXPECT_EQ(report(rp::RunRecord{}), fixture("report-empty.md"));
}

// The answers come between the steps and the captures, one row per prompt, as the
// certificate's "Operator answers" sheet has them; the rest of the report is unchanged.
TEST(ReportMarkdown, OperatorAnswersFollowTheSteps) {
  const std::string md = report(rig::testing::rich_record());
  EXPECT_EQ(md, fixture("report-rich.md"));
  const auto at = md.find("\n## Operator answers\n");
  ASSERT_NE(at, std::string::npos) << md;
  EXPECT_LT(md.find("\n## Steps\n"), at);
  EXPECT_GT(md.find("\n## Captures\n"), at);
  EXPECT_NE(md.find("| main/2 turn-180 | Turn the INS by hand \\| 180 deg about its base "
                    "(picture: turn.png) | confirmed | done, cable re-routed | alice (unix) | "
                    "2026-12-23T04:29:20.250Z |"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("| main/5 prompt | Check the fixture | aborted | — | bob (tcp 10.0.0.5) | "
                    "2026-12-23T04:31:41.000Z |"),
            std::string::npos)
      << md;
  std::string without = md;
  const auto end = without.find("\n## Captures\n");
  without.erase(at, end - at);
  EXPECT_EQ(without, fixture("report-rich-no-prompts.md"));
}

TEST(ReportMarkdown, ShippedFullCalibrationHeadsEachUpload) {
  const auto record = shipped_run("full-calibration.yaml");
  ASSERT_EQ(record.outcome, rp::Outcome::pass) << record.reason;
  const std::string md = report(record);
  for (const char* text : {"# Calibration report: full-calibration", "**PASS**", "## Methods",
                           "## Comparison", "## Verification", "## Upload", "## Steps",
                           "spread_deg", "### Upload 1 of 2: compensation disabled (neutral set)",
                           "### Upload 2 of 2: from multipose"})
    EXPECT_NE(md.find(text), std::string::npos) << text << "\n" << md;
  EXPECT_EQ(md.find("## Operator answers"), std::string::npos) << md;
}

// Method 2 gives roll and pitch: the header says yaw is not observable by it.
TEST(ReportMarkdown, LevelReversalNamesTheAxisItCannotSee) {
  const auto record = shipped_run("method2-level-reversal.yaml");
  ASSERT_EQ(record.outcome, rp::Outcome::pass) << record.reason;
  const std::string md = report(record);
  EXPECT_EQ(md.find("not determined"), std::string::npos) << md;
  EXPECT_NE(md.find("yaw not observable by it"), std::string::npos) << md;
  EXPECT_NE(md.find("| m2 | level-reversal |"), std::string::npos) << md;
  // A capture's sample count reads as a count, not "400.000000 <= inf".
  EXPECT_EQ(md.find("inf"), std::string::npos) << md;
  EXPECT_NE(md.find(" >= 1 ok"), std::string::npos) << md;
}
