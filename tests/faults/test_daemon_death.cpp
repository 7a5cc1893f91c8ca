// rigd killed with SIGKILL mid-move: the table's watchdog stops the table within its period; the
// next rigd marks the unfinished session interrupted and never moves the table by itself, and
// records it in the results database (SQLite) with the rig, reference equipment and operator the
// run started with (run.json), as `rigctl history --reindex` does from the directory.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>

#include <cstdlib>
#include <fstream>
#include <thread>

#include "rig/session/recorder.hpp"
#include "rig/session/session.hpp"
#include "rig/records/store.hpp"
#include "rig_harness.hpp"

namespace {

using namespace std::chrono;
using rig::e2e::json;
using rig::e2e::RigHarness;
namespace fs = std::filesystem;

const std::string kLongMove = R"(name: death
setup:
  - drives: {on: true}
  - power: {on: true}
  - wait_ins: {until: booted, timeout_s: 20}
main:
  - move: {pose: {roll: 180, pitch: 0, heading: 0}, speed_dps: 10, accel_dps2: 20}
  - capture: {name: c0, duration_s: 1}
teardown:
  - power: {on: false}
)";

TEST(DaemonDeath, KillMidMoveWatchdogStopsTableAndRestartMarksInterrupted) {
  RigHarness rig(
      "rig:\n  id: rig-death\n  reference: {model: AC3350, serial: T-99, calibration_due: "
      "2099-12-31}\n");
  ASSERT_TRUE(rig.ok()) << rig.failure();
  ASSERT_TRUE(rig.api().call("subscribe", {{"streams", {"progress"}}}).ok());
  auto run = rig.api().call("procedure.run", {{"path", rig.write_procedure("d.yaml", kLongMove)}});
  ASSERT_TRUE(run.ok()) << run.error().message();
  fs::path session = run->value("path", "");
  ASSERT_FALSE(session.empty()) << run->dump();
  ASSERT_TRUE(rig.wait_progress("move pose", seconds(60)));
  auto deadline = steady_clock::now() + seconds(10);
  json state;
  while (steady_clock::now() < deadline) {
    state = rig.sim({{"cmd", "state"}});
    if (state["table"].value("moving", false)) break;
    std::this_thread::sleep_for(milliseconds(5));  // poll period
  }
  ASSERT_TRUE(state["table"].value("moving", false)) << state.dump();
  const int watchdog_ms = state["table"].value("watchdog_ms", 0);
  ASSERT_GT(watchdog_ms, 0);

  auto killed_at = steady_clock::now();
  EXPECT_EQ(rig.stop_rigd(SIGKILL), 128 + SIGKILL);

  // The watchdog stops the table: a controlled stop "watchdog expired" that began no later than
  // watchdog_ms after the kill (the last heartbeat came before it), every axis latched fault 5.
  deadline = steady_clock::now() + milliseconds(watchdog_ms) + seconds(5);
  while (steady_clock::now() < deadline) {
    state = rig.sim({{"cmd", "state"}});
    if (state["table"].value("stop_reason", "") == "watchdog expired") break;
    std::this_thread::sleep_for(milliseconds(10));  // poll period
  }
  auto t = state["table"];
  ASSERT_EQ(t.value("stop_reason", ""), "watchdog expired") << state.dump();
  double stop_after_kill_ms =
      duration<double, std::milli>(steady_clock::now() - killed_at).count() -
      1000 * t["stop_ago_s"].get<double>();
  EXPECT_LE(stop_after_kill_ms, watchdog_ms + 100) << state.dump();
  for (const auto& a : t["axes"])
    EXPECT_EQ(a.value("fault", 0), 5) << a.dump();
  ASSERT_TRUE(rig.wait_table_stopped(seconds(20)));
  std::cout << "[ measured ] watchdog stop began " << stop_after_kill_ms
            << " ms after SIGKILL (watchdog " << watchdog_ms << " ms)\n";
  EXPECT_TRUE(fs::exists(session / "running"));

  // The next rigd: the session is interrupted, with its manifest; the table is not moved.
  auto positions = [&] {
    std::vector<double> p;
    // Held in a local: a range-for over an element of the temporary would not keep it alive.
    const json now = rig.sim({{"cmd", "state"}});
    for (const auto& a : now["table"]["axes"])
      p.push_back(a.value("position_deg", 0.0));
    return p;
  };
  auto before = positions();
  ASSERT_TRUE(rig.start_rigd()) << rig.failure();
  EXPECT_TRUE(fs::exists(session / "interrupted"));
  EXPECT_FALSE(fs::exists(session / "running"));
  auto manifest = rig::daemon::verify_manifest(session);
  EXPECT_TRUE(manifest.ok()) << manifest.error().message();
  std::ifstream events(session / "events.jsonl");
  std::string text((std::istreambuf_iterator<char>(events)), {});
  EXPECT_NE(text.find("session_interrupted"), std::string::npos) << text;
  auto list = rig.api().call("sessions.list");
  ASSERT_TRUE(list.ok());
  EXPECT_NE(list->dump().find("interrupted"), std::string::npos) << list->dump();
  // What sessions lists, sessions show shows; replay says why there is nothing to recompute.
  auto shown = rig.api().call("sessions.show", {{"id", session.filename().string()}});
  ASSERT_TRUE(shown.ok()) << shown.error().message();
  EXPECT_EQ(shown->value("outcome", ""), "interrupted") << shown->dump();
  EXPECT_TRUE((*shown)["interrupted"].is_object()) << shown->dump();
  const fs::path replay_err = rig.dir() / "replay.err";
  const int replay = std::system((std::string(RIGCTL_BIN) + " replay " + session.string() +
                                  " > /dev/null 2> " + replay_err.string())
                                     .c_str());
  EXPECT_EQ(WEXITSTATUS(replay), 2);
  std::ifstream err(replay_err);
  std::string said((std::istreambuf_iterator<char>(err)), {});
  EXPECT_NE(said.find("did not finish (interrupted: "), std::string::npos) << said;
  EXPECT_NE(said.find("no result.json to recompute"), std::string::npos) << said;

  // Recorded from the session alone: the rig and its reference equipment from run.json.
  const auto id = session.filename().string();
  auto queued = rig.sessions() / ".records-queue" / id;
  for (auto until = steady_clock::now() + seconds(20);
       fs::exists(queued) && steady_clock::now() < until;)
    std::this_thread::sleep_for(milliseconds(20));  // the recorder's queue
  EXPECT_FALSE(fs::exists(queued));
  auto store = rig::records::Store::open(
      {rig::records::Target::Kind::sqlite, (rig.sessions() / "results.sqlite").string()});
  ASSERT_TRUE(store.ok()) << store.error().message();
  auto rows = store->history(std::nullopt);
  ASSERT_TRUE(rows.ok()) << rows.error().message();
  ASSERT_EQ(rows->size(), 1u);
  const auto& rec = rows->front();
  EXPECT_EQ(rec.session_id, id);
  EXPECT_EQ(rec.outcome, "interrupted");
  EXPECT_EQ(rec.procedure, "death");
  EXPECT_EQ(rec.rig.id, "rig-death");
  EXPECT_EQ(rec.rig.reference_model, "AC3350");
  EXPECT_EQ(rec.rig.reference_serial, "T-99");
  EXPECT_EQ(rec.rig.calibration_due, "2099-12-31");
  EXPECT_FALSE(rec.operator_name.empty());
  EXPECT_NE(rec.started.find('T'), std::string::npos) << rec.started;
  auto again = rig::daemon::load_session_record(session);  // what --reindex records
  ASSERT_TRUE(again.ok()) << again.error().message();
  EXPECT_EQ(rig::records::to_json(*again), rig::records::to_json(rec));

  // Never resumed: over a few watchdog periods no procedure runs, the table stays where it
  // stopped, still latched (nobody reset its faults), no axis was commanded.
  auto status = rig.api().call("procedure.status");
  ASSERT_TRUE(status.ok());
  EXPECT_FALSE(status->value("running", true)) << status->dump();
  auto quiet_until = steady_clock::now() + milliseconds(3 * watchdog_ms);
  json last;
  while (steady_clock::now() < quiet_until) {
    last = rig.sim({{"cmd", "state"}});
    ASSERT_FALSE(last["table"].value("moving", true)) << last.dump();
    std::this_thread::sleep_for(milliseconds(50));  // poll period
  }
  EXPECT_EQ(positions(), before);
  // (The new rigd may command a stop when it connects: harmless, and no motion.)
  EXPECT_NE(last["table"].value("stop_reason", ""), "") << last.dump();
  for (const auto& a : last["table"]["axes"])
    EXPECT_EQ(a.value("fault", 0), 5) << "faults were reset: " << a.dump();
}

}  // namespace
