// End to end on rig-sim: a procedure's prompt step. The run waits; a second client (rigctl
// confirm) answers with a note and the run passes with the answer in the session; a stale
// prompt id is refused; a prompt nobody answers ends the run as an error naming it; an abort
// during a prompt aborts the run cleanly, with the table stopped and the prompt closed.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <fstream>
#include <iterator>
#include <thread>

#include "rig/api/rpc.hpp"
#include "rig/session/session.hpp"
#include "rig_harness.hpp"

namespace {

using namespace std::chrono;
using namespace rig::e2e;  // RigHarness, json, fs, read_json

std::string by_hand(double timeout_s) {
  return "name: e2e-prompt\n"
         "setup:\n"
         "  - drives: {on: true}\n"
         "  - power: {on: true}\n"
         "main:\n"
         "  - wait_ins: {until: booted, timeout_s: 30}\n"
         "  - name: turn-180\n"
         "    prompt: {text: \"Turn the INS 180 deg on the plate\", timeout_s: " +
         std::to_string(timeout_s) +
         ", expected_s: 1}\n"
         "teardown:\n"
         "  - power: {on: false}\n";
}

json start(RigHarness& rig, const std::string& text) {
  auto run = rig.api().call("procedure.run", {{"path", rig.write_procedure("p.yaml", text)}});
  EXPECT_TRUE(run.ok()) << (run.ok() ? "" : run.error().message());
  return run.ok() ? *run : json();
}

/// procedure.prompt until it shows an open prompt (null after `timeout`).
json wait_prompt(RigHarness& rig, seconds timeout) {
  const auto until = steady_clock::now() + timeout;
  while (steady_clock::now() < until) {
    auto p = rig.api().call("procedure.prompt", json::object());
    if (p.ok() && !p->is_null()) return *p;
    std::this_thread::sleep_for(100ms);
  }
  return nullptr;
}

/// A rigctl command on the harness's rigd: its exit code and what it printed.
std::pair<int, std::string> rigctl(RigHarness& rig, const std::string& args) {
  const fs::path out = rig.dir() / "rigctl.out";
  const int rc =
      std::system(("timeout 60 " + std::string(RIGCTL_BIN) + " --socket " +
                   (rig.dir() / "rigd.sock").string() + " " + args + " >" + out.string() + " 2>&1")
                      .c_str());
  std::ifstream in(out);
  return {WEXITSTATUS(rc), std::string((std::istreambuf_iterator<char>(in)), {})};
}

}  // namespace

TEST(PromptEndToEnd, ASecondClientConfirmsWithANoteAndTheSessionRecordsIt) {
  RigHarness rig;
  ASSERT_TRUE(rig.ok()) << rig.failure();
  auto run = start(rig, by_hand(120));
  const json open = wait_prompt(rig, seconds(60));
  ASSERT_FALSE(open.is_null());
  EXPECT_EQ(open.value("step", ""), "main/2");
  EXPECT_EQ(open.value("name", ""), "turn-180");
  EXPECT_EQ(open.value("text", ""), "Turn the INS 180 deg on the plate");
  EXPECT_DOUBLE_EQ(open.value("timeout_s", 0.0), 120);
  EXPECT_TRUE(open["picture"].is_null());

  auto [shown_rc, shown] = rigctl(rig, "prompt");
  EXPECT_EQ(shown_rc, 0) << shown;
  EXPECT_NE(shown.find("prompt main/2 turn-180"), std::string::npos) << shown;

  auto stale = rig.api().call("procedure.answer", {{"prompt_id", "p0-1"}, {"answer", "confirm"}});
  ASSERT_FALSE(stale.ok());
  EXPECT_NE(stale.error().message().find("prompt 'p0-1' is not the open one"), std::string::npos)
      << stale.error().message();

  auto [rc, said] = rigctl(rig, "confirm --note \"turned against the stop\"");
  EXPECT_EQ(rc, 0) << said;
  EXPECT_NE(said.find("confirmed main/2 turn-180"), std::string::npos) << said;

  auto end = rig.wait_procedure_end(seconds(60));
  ASSERT_TRUE(end.has_value());
  EXPECT_EQ(end->value("outcome", ""), "pass") << end->dump();
  const fs::path session = run.value("path", "");
  auto result = read_json(session / "result.json");
  ASSERT_TRUE(result.contains("prompts")) << result.dump();
  const auto& a = result["prompts"][0];
  EXPECT_EQ(a.value("prompt_id", ""), open.value("prompt_id", ""));
  EXPECT_EQ(a.value("answer", ""), "confirm");
  EXPECT_EQ(a.value("note", ""), "turned against the stop");
  EXPECT_EQ(a.value("via", ""), "unix");
  EXPECT_NE(a.value("by", "").find("pid"), std::string::npos) << a.dump();
  EXPECT_EQ(a.value("step", ""), "main/2");
  EXPECT_TRUE(rig::daemon::verify_manifest(session).ok());
  std::ifstream events(session / "events.jsonl");
  bool recorded = false;
  for (std::string line; std::getline(events, line);) {
    auto e = json::parse(line, nullptr, false);
    if (e.is_object() && e.value("kind", "") == "prompt_answered")
      recorded =
          e.value("note", "") == "turned against the stop" && e.value("answer", "") == "confirm";
  }
  EXPECT_TRUE(recorded) << "no prompt_answered event with the note in events.jsonl";
  // The certificate rigd wrote shows who confirmed, with the note.
  std::ifstream page(session / "report.html");
  const std::string html{std::istreambuf_iterator<char>(page), {}};
  EXPECT_NE(html.find("id=\"operator-answers\""), std::string::npos);
  EXPECT_NE(html.find("turned against the stop"), std::string::npos);
  auto after = rig.api().call("procedure.prompt", json::object());
  ASSERT_TRUE(after.ok());
  EXPECT_TRUE(after->is_null());
}

TEST(PromptEndToEnd, APromptNobodyAnswersEndsTheRunAsAnErrorNamingIt) {
  RigHarness rig;
  ASSERT_TRUE(rig.ok()) << rig.failure();
  auto run = start(rig, by_hand(2));
  ASSERT_FALSE(wait_prompt(rig, seconds(60)).is_null());
  auto end = rig.wait_procedure_end(seconds(60));
  ASSERT_TRUE(end.has_value());
  EXPECT_EQ(end->value("outcome", ""), "error") << end->dump();
  EXPECT_NE(
      end->value("reason", "").find("prompt 'turn-180' at main/2 was not answered within 2 s"),
      std::string::npos)
      << end->dump();
  auto result = read_json(fs::path(run.value("path", "")) / "result.json");
  EXPECT_EQ(result.value("outcome", ""), "error");
  EXPECT_FALSE(result.contains("prompts"));
}

TEST(PromptEndToEnd, AbortDuringAPromptAbortsTheRunCleanly) {
  RigHarness rig;
  ASSERT_TRUE(rig.ok()) << rig.failure();
  auto run = start(rig, by_hand(600));
  const json open = wait_prompt(rig, seconds(60));
  ASSERT_FALSE(open.is_null());
  const auto asked = steady_clock::now();
  auto abort = rig.api().call("procedure.abort", json::object());
  ASSERT_TRUE(abort.ok()) << abort.error().message();
  auto end = rig.wait_procedure_end(seconds(60));
  ASSERT_TRUE(end.has_value());
  EXPECT_LT(steady_clock::now() - asked, seconds(20)) << "the abort waited for the prompt";
  EXPECT_EQ(end->value("outcome", ""), "aborted") << end->dump();
  EXPECT_TRUE(rig.wait_table_stopped(seconds(20)));
  const fs::path session = run.value("path", "");
  EXPECT_TRUE(rig::daemon::verify_manifest(session).ok());
  EXPECT_FALSE(fs::exists(session / "running"));
  auto after = rig.api().call("procedure.prompt", json::object());
  ASSERT_TRUE(after.ok());
  EXPECT_TRUE(after->is_null());
  auto late = rig.api().call("procedure.answer",
                             {{"prompt_id", open.value("prompt_id", "")}, {"answer", "confirm"}});
  ASSERT_FALSE(late.ok());
  EXPECT_NE(late.error().message().find("no prompt is open"), std::string::npos)
      << late.error().message();
}
