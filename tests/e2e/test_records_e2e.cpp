// End to end with the results database: full calibrations on rig-sim are recorded by rigd and
// appear in `rigctl history 12345` with as-found and as-left, and the second one's drift shows;
// on SQLite (rigd's default file) and on a real PostgreSQL server started here, which is killed
// during a run and loses nothing.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <fstream>
#include <thread>

#include "pg_server.hpp"
#include "rig/base/json_input.hpp"
#include "rig/session/session.hpp"
#include "rig_harness.hpp"

namespace {

using namespace std::chrono;
using rig::e2e::json;
using rig::e2e::RigHarness;
namespace fs = std::filesystem;

// rigctl's exit code and stdout.
std::pair<int, std::string> rigctl(const RigHarness& rig, const std::string& args) {
  const fs::path out = rig.dir() / "rigctl.out";
  int rc = std::system((std::string(RIGCTL_BIN) + " " + args + " >" + out.string() + " 2>" +
                        (rig.dir() / "rigctl.err").string())
                           .c_str());
  std::ifstream in(out);
  return {WEXITSTATUS(rc), std::string((std::istreambuf_iterator<char>(in)), {})};
}

json run_full_calibration(RigHarness& rig) {
  auto run = rig.api().call("procedure.run",
                            {{"path", RIG_SOURCE_DIR "/procedures/full-calibration.yaml"}});
  EXPECT_TRUE(run.ok()) << (run.ok() ? "" : run.error().message());
  auto end = rig.wait_procedure_end(seconds(300));
  EXPECT_TRUE(end.has_value());
  EXPECT_EQ(end.value_or(json::object()).value("outcome", ""), "pass");
  return end.value_or(json::object());
}

// `rigctl history 12345 --json` once it holds `count` records (rigd records them on its own
// thread), else what it last held.
json history_with(const RigHarness& rig, const std::string& db, std::size_t count) {
  json rows;
  auto deadline = steady_clock::now() + seconds(60);
  do {
    auto [rc, out] = rigctl(rig, "history 12345 --json --db '" + db + "'");
    if (rc == 0) {
      auto doc = rig::json_input::parse(out, "rigctl history");
      if (doc && doc->is_array()) rows = *doc;
      if (rows.size() >= count) return rows;
    }
    std::this_thread::sleep_for(milliseconds(200));
  } while (steady_clock::now() < deadline);
  return rows;
}

void expect_calibration_record(const json& r, const json& end) {
  EXPECT_EQ(r["session"], end["session"]);
  EXPECT_EQ(r["ins"]["serial"], 12345);
  EXPECT_EQ(r["outcome"], "pass");
  EXPECT_EQ(r["rig"]["id"], "sim-rig");
  EXPECT_EQ(r["rig"]["reference"]["serial"], "SIM-0001");
  EXPECT_FALSE(r["operator"].get<std::string>().empty());
  EXPECT_EQ(r["procedure_sha256"].get<std::string>().size(), 64u);
  ASSERT_TRUE(r["as_found"].is_object()) << r.dump();
  ASSERT_TRUE(r["as_left"].is_object()) << r.dump();
  EXPECT_TRUE(r["as_left_crc"].is_number());
  // What was left is what was measured (the upload writes the result).
  for (const char* axis : {"roll", "pitch", "yaw"}) {
    EXPECT_NEAR(r["as_left"][axis].get<double>(), r["misalignment_deg"][axis].get<double>(), 1e-5);
    EXPECT_GT(r["uncertainty_deg"][axis].get<double>(), 0);
  }
  EXPECT_FALSE(r["verifications"].empty());
}

void expect_drift(const RigHarness& rig, const std::string& db, const json& second_end) {
  auto [rc, out] = rigctl(rig, "history 12345 --drift --json --db '" + db + "'");
  EXPECT_EQ(rc, 0) << out;  // the simulated mount did not move: nothing flagged
  auto drift = rig::json_input::parse(out, "rigctl history --drift");
  ASSERT_TRUE(drift && drift->is_array() && drift->size() == 1u) << out;
  const json& d = (*drift)[0];
  EXPECT_EQ(d["session"], second_end["session"]);
  for (const char* axis : {"roll", "pitch", "yaw"}) {
    EXPECT_NEAR(
        d["drift_deg"][axis].get<double>(),
        d["measured_deg"][axis].get<double>() - d["previous_as_left_deg"][axis].get<double>(),
        1e-12);
    EXPECT_GT(d["bound_deg"][axis].get<double>(), 0);
  }
  auto [text_rc, text] = rigctl(rig, "history 12345 --drift --db '" + db + "'");
  EXPECT_NE(text.find("ok"), std::string::npos) << text;
}

const std::string kRig = R"(rig:
  id: sim-rig
  reference: {model: rig-sim table, serial: SIM-0001, calibration_due: 2099-12-31}
)";

#ifndef RIG_RECORDS_POSTGRESQL
TEST(RecordsEndToEnd, CalibrationsOnTheSimulatorAppearInHistoryWithTheirDrift) {
  RigHarness rig(kRig);
  ASSERT_TRUE(rig.ok()) << rig.failure();
  const std::string db = (rig.sessions() / "results.sqlite").string();  // rigd's default
  auto first = run_full_calibration(rig);
  auto second = run_full_calibration(rig);
  auto rows = history_with(rig, db, 2);
  ASSERT_EQ(rows.size(), 2u) << rows.dump();
  expect_calibration_record(rows[0], second);  // newest first
  expect_calibration_record(rows[1], first);
  // The second found what the first left.
  EXPECT_EQ(rows[0]["as_found"], rows[1]["as_left"]);
  expect_drift(rig, db, second);
  auto [rc, table] = rigctl(rig, "history 12345 --db '" + db + "'");
  EXPECT_EQ(rc, 0);
  EXPECT_NE(table.find(second["session"].get<std::string>().substr(0, 4)), std::string::npos);
  EXPECT_NE(table.find("sim-rig"), std::string::npos) << table;

  // Rebuilt from the session directories alone, it holds the same records.
  const std::string rebuilt = (rig.dir() / "rebuilt.sqlite").string();
  auto [reindex_rc, reindex_out] =
      rigctl(rig, "history --reindex " + rig.sessions().string() + " --db " + rebuilt);
  EXPECT_EQ(reindex_rc, 0) << reindex_out;
  auto again = history_with(rig, rebuilt, 2);
  ASSERT_EQ(again.size(), 2u);
  EXPECT_EQ(again[0]["as_left"], rows[0]["as_left"]);
  EXPECT_EQ(again[1]["manifest_sha256"], rows[1]["manifest_sha256"]);
}

TEST(RecordsEndToEnd, AReferencePastItsDueDateRefusesARunUnlessOverridden) {
  RigHarness rig(R"(rig:
  id: sim-rig
  reference: {model: rig-sim table, serial: SIM-0001, calibration_due: 2020-01-31}
)");
  ASSERT_TRUE(rig.ok()) << rig.failure();
  const std::string procedure = rig.write_procedure("short.yaml", R"(name: short
setup:
  - drives: {on: true}
main:
  - move: {pose: {roll: 0, pitch: 0, heading: 0}}
)");
  auto refused = rig.api().call("procedure.run", {{"path", procedure}});
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.error().message().find("2020-01-31"), std::string::npos)
      << refused.error().message();
  EXPECT_TRUE(rig::daemon::list_sessions(rig.sessions()).empty()) << "a session was started";
  auto run = rig.api().call(
      "procedure.run", {{"path", procedure}, {"override_calibration_due", "supervised by Bob"}});
  ASSERT_TRUE(run.ok()) << run.error().message();
  auto end = rig.wait_procedure_end(seconds(120));
  ASSERT_TRUE(end.has_value());
  auto result = rig::json_input::read_file(
      fs::path((*end)["path"].get<std::string>()) / "result.json", rig::file_kind::session_file);
  ASSERT_TRUE(result.ok());
  EXPECT_EQ((*result)["rig"]["reference_override"], "supervised by Bob");
  auto [rc, out] =
      rigctl(rig, "history --json --db " + (rig.sessions() / "results.sqlite").string());
  for (auto deadline = steady_clock::now() + seconds(30);
       out.find("supervised by Bob") == std::string::npos && steady_clock::now() < deadline;) {
    std::this_thread::sleep_for(milliseconds(200));
    out = rigctl(rig, "history --json --db " + (rig.sessions() / "results.sqlite").string()).second;
  }
  EXPECT_NE(out.find("supervised by Bob"), std::string::npos) << out;
}

#else
TEST(RecordsEndToEndPostgresql, KillingTheDatabaseMidRunLosesNothing) {
  rig::test::PgServer pg;
  if (!pg.available()) GTEST_SKIP() << pg.why();
  RigHarness rig(kRig + "results: {postgresql: \"" + pg.conninfo() + "\"}\n");
  ASSERT_TRUE(rig.ok()) << rig.failure();
  const std::string db = pg.conninfo();
  auto first = run_full_calibration(rig);
  ASSERT_EQ(history_with(rig, db, 1).size(), 1u);

  auto sub = rig.api().call("subscribe", {{"streams", {"progress"}}});
  ASSERT_TRUE(sub.ok());
  auto run = rig.api().call("procedure.run",
                            {{"path", RIG_SOURCE_DIR "/procedures/full-calibration.yaml"}});
  ASSERT_TRUE(run.ok()) << run.error().message();
  ASSERT_TRUE(rig.wait_progress("capture", seconds(120)));
  pg.stop();  // the database dies mid-run
  auto second = rig.wait_procedure_end(seconds(300));
  ASSERT_TRUE(second.has_value());
  EXPECT_EQ(second->value("outcome", ""), "pass");
  // Kept and queued while the database is away.
  auto queued = rig.sessions() / ".records-queue" / (*second)["session"].get<std::string>();
  for (auto deadline = steady_clock::now() + seconds(10);
       !fs::exists(queued) && steady_clock::now() < deadline;)
    std::this_thread::sleep_for(milliseconds(50));
  EXPECT_TRUE(fs::exists(queued));
  // `status` says so: the database, unreachable with why, one session queued.
  auto results_status = [&](bool reachable) {
    json r;
    for (auto deadline = steady_clock::now() + seconds(30); steady_clock::now() < deadline;) {
      auto st = rig.api().call("status");
      if (st.ok()) r = (*st)["results"];
      if (r.is_object() && r["reachable"] == reachable) break;
      std::this_thread::sleep_for(milliseconds(100));  // the recorder retries every 2 s
    }
    return r;
  };
  const json away = results_status(false);
  EXPECT_EQ(away["reachable"], false) << away.dump();
  EXPECT_EQ(away["backend"], "postgresql") << away.dump();
  EXPECT_EQ(away["queued"], 1) << away.dump();
  EXPECT_TRUE(away["last_error"].is_string()) << away.dump();
  EXPECT_NE(rigctl(rig, "history 12345 --db '" + db + "'").first, 0);
  ASSERT_TRUE(pg.start());
  auto rows = history_with(rig, db, 2);
  ASSERT_EQ(rows.size(), 2u) << rows.dump();
  expect_calibration_record(rows[0], *second);
  expect_calibration_record(rows[1], first);
  EXPECT_FALSE(fs::exists(queued));
  const json back = results_status(true);
  EXPECT_EQ(back["reachable"], true) << back.dump();
  EXPECT_EQ(back["queued"], 0) << back.dump();
  EXPECT_TRUE(back["last_error"].is_null()) << back.dump();
  expect_drift(rig, db, *second);
}
#endif

}  // namespace
