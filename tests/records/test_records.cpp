// The results database, the same suite on SQLite and on a real PostgreSQL server started here
// (RIG_RECORDS_POSTGRESQL): sessions recorded from their directories with everything a
// certificate needs, once each, newest first, drift flagged beyond its bound, and a database
// that is away loses nothing.
#include <gtest/gtest.h>

#include <chrono>
#include <fstream>
#include <functional>
#include <thread>

#include "pg_server.hpp"
#include "rig/config/config.hpp"
#include "rig/procedure/engine.hpp"
#include "rig/records/store.hpp"
#include "rig/session/recorder.hpp"
#include "rig/session/session.hpp"
#include "tests/session/session_fixtures.hpp"

namespace {
using rig::test::imu_estimates;

namespace fs = std::filesystem;
using nlohmann::json;
using rig::records::Store;
using rig::records::Target;
namespace rp = rig::procedure;
using namespace std::chrono_literals;

struct Measured {
  double roll, pitch, yaw, u;
};

json set(double r, double p, double y) {
  return {{"roll", r}, {"pitch", p}, {"yaw", y}, {"enabled", true}};
}

// A finished session as rigd leaves it: result.json, procedure.yaml, version.txt, manifest.
fs::path make_session(const fs::path& sessions, const std::string& started, std::int64_t serial,
                      Measured m, json as_found, json as_left, json imu_estimates = nullptr) {
  auto t = std::chrono::sys_days(
               std::chrono::year_month_day{std::chrono::year(std::stoi(started.substr(0, 4))),
                                           std::chrono::month(std::stoi(started.substr(5, 2))),
                                           std::chrono::day(std::stoi(started.substr(8, 2)))}) +
           std::chrono::hours(std::stoi(started.substr(11, 2)));
  auto s = rig::daemon::Session::create(sessions, "full-calibration", std::to_string(serial), t);
  EXPECT_TRUE(s.ok());
  json axes = {{"roll", m.roll}, {"pitch", m.pitch}, {"yaw", m.yaw}};
  json sigma = {{"roll", m.u}, {"pitch", m.u}, {"yaw", m.u}};
  json result = {
      {"procedure", "full-calibration"},
      {"outcome", "pass"},
      {"reason", ""},
      {"started", started},
      {"finished", started},
      {"ins", {{"vendor_id", 0x1234}, {"product_code", 7}, {"revision", 3}, {"serial", serial}}},
      {"misalignment_deg", axes},
      {"final", "multi"},
      {"methods",
       {{"multi",
         {{"method", "multi-pose"}, {"misalignment_deg", axes}, {"uncertainty_deg", sigma}}},
        {"level",
         {{"method", "level-reversal"},
          {"misalignment_deg", {{"roll", m.roll}, {"pitch", m.pitch}, {"yaw", nullptr}}},
          {"uncertainty_deg", {{"roll", m.u}, {"pitch", m.u}, {"yaw", nullptr}}}}}}},
      {"uploads", json::array({{{"from", "multi"},
                                {"written", as_left},
                                {"active", as_left},
                                {"crc", "0xdeadbeef"},           // as rigd writes it
                                {"expected_crc", 0xdeadbeefLL},  // as older sessions hold it
                                {"previous", {{"pending", as_found}, {"active", as_found}}},
                                {"stored", true},
                                {"pass", true},
                                {"message", ""}}})},
      {"verify",
       {{"pass", true},
        {"checks",
         json::array({{{"name", "v0"},
                       {"capture", "v0"},
                       {"residual_deg", {{"roll", 0.001}, {"pitch", -0.002}, {"yaw", 0.0}}},
                       {"tolerance_deg", {{"roll", 0.01}, {"pitch", 0.01}, {"yaw", 0.05}}},
                       {"pass", true}}})}}},
      {"rig",
       {{"id", "rig-7"},
        {"reference", {{"model", "AC3350"}, {"serial", "T-42"}, {"calibration_due", "2030-01-31"}}},
        {"reference_override", nullptr}}},
      {"operator", {{"user", "alice"}, {"uid", 1000}, {"client", "client 1 (rigctl)"}}}};
  if (!imu_estimates.is_null()) result["imu_estimates"] = imu_estimates;
  EXPECT_TRUE((*s)->write_json("result.json", result).ok());
  EXPECT_TRUE((*s)->write_file("procedure.yaml", "name: full-calibration\n").ok());
  EXPECT_TRUE((*s)->write_file("version.txt", "1.2.3-test\n").ok());
  EXPECT_TRUE((*s)->finish().ok());
  return (*s)->path();
}

class Records : public ::testing::Test {
 protected:
  void SetUp() override {
    char tmpl[] = "/tmp/rig-records.XXXXXX";
    ASSERT_NE(::mkdtemp(tmpl), nullptr);
    dir_ = tmpl;
#ifdef RIG_RECORDS_POSTGRESQL
    pg_ = std::make_unique<rig::test::PgServer>();
    if (!pg_->available()) GTEST_SKIP() << pg_->why();
    target_ = {Target::Kind::postgresql, pg_->conninfo()};
#else
    target_ = {Target::Kind::sqlite, (dir_ / "results.sqlite").string()};
#endif
  }
  void TearDown() override {
    pg_.reset();
    fs::remove_all(dir_);
  }
  // Makes the database unreachable and back.
  void take_away() {
#ifdef RIG_RECORDS_POSTGRESQL
    pg_->stop();
#else
    saved_ = target_;
    target_ = {Target::Kind::sqlite, (dir_ / "not-yet" / "results.sqlite").string()};
#endif
  }
  void bring_back() {
#ifdef RIG_RECORDS_POSTGRESQL
    ASSERT_TRUE(pg_->start());
#else
    fs::create_directories(dir_ / "not-yet");
#endif
  }
  fs::path dir_;
  Target target_, saved_;
  std::unique_ptr<rig::test::PgServer> pg_;
};

TEST_F(Records, MigrationsAreAppliedOnceAndReopeningKeepsTheSchema) {
  ASSERT_TRUE(Store::open(target_).ok());
  auto again = Store::open(target_);
  ASSERT_TRUE(again.ok()) << again.error().message();
  auto db = rig::records::Database::open(target_);
  ASSERT_TRUE(db.ok());
  auto rows = (*db)->query("SELECT COUNT(*), MAX(version) FROM schema_version");
  ASSERT_TRUE(rows.ok());
  EXPECT_EQ((*rows)[0][0], std::to_string(rig::records::schema_version()));
  EXPECT_EQ((*rows)[0][1], std::to_string(rig::records::schema_version()));
}

TEST_F(Records, ASessionIsRecordedWithEverythingACertificateNeeds) {
  auto path = make_session(dir_ / "sessions", "2026-03-01T10:00:00.000Z", 12345,
                           {0.25, -0.15, 0.5, 0.002}, set(0, 0, 0), set(0.25, -0.15, 0.5));
  auto rec = rig::daemon::load_session_record(path);
  ASSERT_TRUE(rec.ok()) << rec.error().message();
  auto store = Store::open(target_);
  ASSERT_TRUE(store.ok()) << store.error().message();
  ASSERT_TRUE(store->record(*rec).ok());
  auto rows = store->history(12345);
  ASSERT_TRUE(rows.ok()) << rows.error().message();
  ASSERT_EQ(rows->size(), 1u);
  const auto& r = rows->front();
  EXPECT_EQ(r.session_id, path.filename().string());
  EXPECT_EQ(r.ins_serial, 12345);
  EXPECT_EQ(r.ins_vendor, 0x1234);
  EXPECT_EQ(r.ins_product, 7);
  EXPECT_EQ(r.ins_revision, 3);
  EXPECT_EQ(r.rig.id, "rig-7");
  EXPECT_EQ(r.rig.reference_model, "AC3350");
  EXPECT_EQ(r.rig.reference_serial, "T-42");
  EXPECT_EQ(r.rig.calibration_due, "2030-01-31");
  EXPECT_EQ(r.operator_name, "alice");
  EXPECT_EQ(r.software_version, "1.2.3-test");
  EXPECT_EQ(r.procedure_sha256, *rig::daemon::sha256_file(path / "procedure.yaml"));
  EXPECT_EQ(r.manifest_sha256, *rig::daemon::sha256_file(path / "MANIFEST.sha256"));
  EXPECT_EQ(r.outcome, "pass");
  EXPECT_EQ(r.misalignment_deg.roll, 0.25);  // exactly: doubles round-trip
  EXPECT_EQ(r.uncertainty_deg.yaw, 0.002);
  ASSERT_EQ(r.methods.size(), 2u);
  EXPECT_EQ(r.methods[0].name, "level");
  EXPECT_FALSE(r.methods[0].misalignment_deg.yaw.has_value());  // not observable stays empty
  ASSERT_NE(r.as_found(), nullptr);
  EXPECT_EQ(r.as_found()->deg.roll, 0.0);
  ASSERT_NE(r.as_left(), nullptr);
  EXPECT_EQ(r.as_left()->deg.pitch, -0.15);
  EXPECT_EQ(r.as_left_crc(), 0xdeadbeefLL);
  ASSERT_EQ(r.verifications.size(), 1u);
  EXPECT_EQ(r.verifications[0].residual_deg.pitch, -0.002);
  EXPECT_EQ(r.verifications[0].tolerance_deg.yaw, 0.05);
  EXPECT_EQ(r.verify_pass, true);
}

TEST_F(Records, RecordingASessionTwiceKeepsOneRecord) {
  auto path = make_session(dir_ / "sessions", "2026-03-01T10:00:00.000Z", 12345,
                           {0.25, -0.15, 0.5, 0.002}, set(0, 0, 0), set(0.25, -0.15, 0.5));
  auto rec = rig::daemon::load_session_record(path);
  ASSERT_TRUE(rec.ok());
  auto store = Store::open(target_);
  ASSERT_TRUE(store.ok());
  ASSERT_TRUE(store->record(*rec).ok());
  ASSERT_TRUE(store->record(*rec).ok());
  auto rows = store->history(std::nullopt);
  ASSERT_TRUE(rows.ok());
  EXPECT_EQ(rows->size(), 1u);
  EXPECT_EQ(rows->front().uploads.size(), 1u);
}

TEST_F(Records, HistoryIsNewestFirstAndDriftBeyondTheBoundIsFlagged) {
  auto store = Store::open(target_);
  ASSERT_TRUE(store.ok());
  auto sessions = dir_ / "sessions";
  // 1: found zero, left m1. 2: measures m1 again (within noise). 3: the mount moved 0.05 deg.
  std::vector<fs::path> paths = {
      make_session(sessions, "2026-01-01T10:00:00.000Z", 777, {0.2, 0.1, -0.3, 0.002}, set(0, 0, 0),
                   set(0.2, 0.1, -0.3)),
      make_session(sessions, "2026-02-01T10:00:00.000Z", 777, {0.201, 0.099, -0.3, 0.002},
                   set(0.2, 0.1, -0.3), set(0.201, 0.099, -0.3)),
      make_session(sessions, "2026-03-01T10:00:00.000Z", 777, {0.251, 0.099, -0.3, 0.002},
                   set(0.201, 0.099, -0.3), set(0.251, 0.099, -0.3)),
      make_session(sessions, "2026-03-02T10:00:00.000Z", 778, {0, 0, 0, 0.002}, set(0, 0, 0),
                   set(0, 0, 0))};
  for (const auto& p : paths) {
    auto rec = rig::daemon::load_session_record(p);
    ASSERT_TRUE(rec.ok()) << rec.error().message();
    ASSERT_TRUE(store->record(*rec).ok());
  }
  auto rows = store->history(777);
  ASSERT_TRUE(rows.ok());
  ASSERT_EQ(rows->size(), 3u);
  EXPECT_EQ((*rows)[0].session_id, paths[2].filename().string());
  EXPECT_EQ((*rows)[2].session_id, paths[0].filename().string());
  auto drift = rig::records::drift(*rows);
  ASSERT_EQ(drift.size(), 2u);
  EXPECT_FALSE(drift[0].flagged);
  EXPECT_NEAR(*drift[0].drift_deg.roll, 0.001, 1e-12);
  EXPECT_NEAR(*drift[0].bound_deg.roll, 2 * std::sqrt(2) * 0.002, 1e-12);
  EXPECT_TRUE(drift[1].flagged);
  EXPECT_NEAR(*drift[1].drift_deg.roll, 0.05, 1e-12);
  EXPECT_FALSE(drift[1].set_changed);
}

TEST_F(Records, ASessionThatDoesNotMatchItsManifestIsNotRecorded) {
  auto path = make_session(dir_ / "sessions", "2026-03-01T10:00:00.000Z", 12345,
                           {0.25, -0.15, 0.5, 0.002}, set(0, 0, 0), set(0.25, -0.15, 0.5));
  std::ofstream(path / "result.json", std::ios::app) << " ";
  auto rec = rig::daemon::load_session_record(path);
  ASSERT_FALSE(rec.ok());
  EXPECT_NE(rec.error().message().find("manifest"), std::string::npos) << rec.error().message();
}

TEST_F(Records, AnInterruptedSessionIsRecordedAsInterrupted) {
  auto s = rig::daemon::Session::create(dir_ / "sessions", "full-calibration", "12345",
                                        std::chrono::system_clock::now());
  ASSERT_TRUE(s.ok());
  ASSERT_TRUE((*s)->write_file("procedure.yaml", "name: full-calibration\n").ok());
  // What rigd writes at the start of a run (run.json): the rig and operator it started with.
  ASSERT_TRUE(
      (*s)->write_json(
              "run.json",
              {{"procedure", "full-calibration"},
               {"started", "2026-03-01T10:00:00.000Z"},
               {"operator", {{"user", "alice"}, {"uid", 1000}}},
               {"ins", {{"serial", 12345}, {"vendor_id", 0x1234}}},
               {"rig",
                {{"id", "rig-7"},
                 {"reference",
                  {{"model", "AC3350"}, {"serial", "T-42"}, {"calibration_due", "2030-01-31"}}},
                 {"reference_override", nullptr}}}})
          .ok());
  auto path = (*s)->path();
  s->reset();  // the daemon died: the session keeps its `running` marker
  ASSERT_EQ(rig::daemon::mark_interrupted_sessions(dir_ / "sessions").size(), 1u);
  auto rec = rig::daemon::load_session_record(path);
  ASSERT_TRUE(rec.ok()) << rec.error().message();
  EXPECT_EQ(rec->outcome, "interrupted");
  EXPECT_EQ(rec->procedure, "full-calibration");
  EXPECT_EQ(rec->started, "2026-03-01T10:00:00.000Z");
  EXPECT_EQ(rec->rig.id, "rig-7");
  EXPECT_EQ(rec->rig.reference_model, "AC3350");
  EXPECT_EQ(rec->rig.reference_serial, "T-42");
  EXPECT_EQ(rec->rig.calibration_due, "2030-01-31");
  EXPECT_EQ(rec->operator_name, "alice");
  EXPECT_EQ(rec->ins_serial, 12345);
  EXPECT_FALSE(rec->reason.empty());
  auto store = Store::open(target_);
  ASSERT_TRUE(store.ok());
  ASSERT_TRUE(store->record(*rec).ok());
  auto rows = store->history(std::nullopt);
  ASSERT_TRUE(rows.ok());
  ASSERT_EQ(rows->size(), 1u);
  EXPECT_EQ(rows->front().outcome, "interrupted");
}

TEST_F(Records, ARecorderKeepsSessionsQueuedWhileTheDatabaseIsAwayAndRecordsThemOnce) {
  auto sessions = dir_ / "sessions";
  auto a = make_session(sessions, "2026-03-01T10:00:00.000Z", 12345, {0.25, -0.15, 0.5, 0.002},
                        set(0, 0, 0), set(0.25, -0.15, 0.5));
  auto b = make_session(sessions, "2026-03-02T10:00:00.000Z", 12345, {0.25, -0.15, 0.5, 0.002},
                        set(0.25, -0.15, 0.5), set(0.25, -0.15, 0.5));
  take_away();
  {
    rig::daemon::Recorder recorder({.target = target_,
                                    .queue_dir = sessions / ".records-queue",
                                    .retry = std::chrono::milliseconds(100)});
    ASSERT_TRUE(recorder.submit(a).ok());
    std::this_thread::sleep_for(300ms);  // a few attempts against the missing database
    EXPECT_EQ(recorder.queued(), 1u);
    // What `status` says: this database, unreachable with why, one session waiting.
    const json st = recorder.status_json();
    EXPECT_EQ(st["queued"], 1) << st.dump();
    EXPECT_EQ(st["reachable"], false) << st.dump();
    EXPECT_TRUE(st["last_error"].is_string() && !st["last_error"].get<std::string>().empty())
        << st.dump();
    EXPECT_TRUE(st["checked"].is_string()) << st.dump();
#ifdef RIG_RECORDS_POSTGRESQL
    EXPECT_EQ(st["backend"], "postgresql");
#else
    EXPECT_EQ(st["backend"], "sqlite");
    EXPECT_EQ(st["database"], target_.where);
#endif
  }  // rigd stops with the session still queued
  bring_back();
  rig::daemon::Recorder recorder({.target = target_,
                                  .queue_dir = sessions / ".records-queue",
                                  .retry = std::chrono::milliseconds(100)});
  ASSERT_TRUE(recorder.submit(b).ok());
  ASSERT_TRUE(recorder.submit(a).ok());  // submitted again: still one record
  auto deadline = std::chrono::steady_clock::now() + 30s;
  while (recorder.queued() > 0 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(20ms);
  EXPECT_EQ(recorder.queued(), 0u);
  const json st = recorder.status_json();
  EXPECT_EQ(st["queued"], 0) << st.dump();
  EXPECT_EQ(st["reachable"], true) << st.dump();
  EXPECT_TRUE(st["last_error"].is_null()) << st.dump();
  auto store = Store::open(target_);
  ASSERT_TRUE(store.ok()) << store.error().message();
  auto rows = store->history(12345);
  ASSERT_TRUE(rows.ok());
  EXPECT_EQ(rows->size(), 2u);
}

TEST_F(Records, TheImuEstimatesAreRecordedOneRowPerParameterAndReadBack) {
  auto path =
      make_session(dir_ / "sessions", "2026-03-01T10:00:00.000Z", 12345, {0.25, -0.15, 0.5, 0.002},
                   set(0, 0, 0), set(0.25, -0.15, 0.5), imu_estimates(152.125));
  auto rec = rig::daemon::load_session_record(path);
  ASSERT_TRUE(rec.ok()) << rec.error().message();
  auto store = Store::open(target_);
  ASSERT_TRUE(store.ok()) << store.error().message();
  ASSERT_TRUE(store->record(*rec).ok());
  ASSERT_TRUE(store->record(*rec).ok());  // again: replaced, not doubled
  auto db = rig::records::Database::open(target_);
  ASSERT_TRUE(db.ok());
  auto rows = (*db)->query(
      "SELECT sensor, kind, term, parameter, value, unit, sigma, expanded, tolerance, pass "
      "FROM imu_parameters WHERE session_id = ? ORDER BY estimate_seq, seq",
      {path.filename().string()});
  ASSERT_TRUE(rows.ok()) << rows.error().message();
  ASSERT_EQ(rows->size(), 6u);
  using Cells = std::vector<std::optional<std::string>>;
  EXPECT_EQ((*rows)[0],
            (Cells{"accel", "bias", "x", "accel_bias_x", "152.125", "ug", "4.5", "9", "300", "1"}));
  // In result.json's order, which is by name.
  EXPECT_EQ((*rows)[1][1], "nonorthogonality");
  EXPECT_EQ((*rows)[1][2], "zx");
  EXPECT_EQ((*rows)[2][1], "scale_factor");
  EXPECT_EQ((*rows)[2][9], "0");  // failed
  // Not a sensor's parameter, and not judged: no tolerance, no decision.
  EXPECT_EQ((*rows)[4], (Cells{"", "misalignment", "roll", "misalignment_roll", "0.25", "deg",
                               "0.001", "0.002", std::nullopt, std::nullopt}));
  EXPECT_EQ((*rows)[5][1], "scale_factor_asymmetry");

  auto history = store->history(12345);
  ASSERT_TRUE(history.ok()) << history.error().message();
  ASSERT_EQ(history->size(), 1u);
  const auto& imu = history->front().imu_estimates;
  ASSERT_EQ(imu.size(), 2u);
  EXPECT_EQ(imu[0].name, "imu");
  EXPECT_EQ(imu[0].model, "imu-multiposition");
  EXPECT_EQ(imu[0].captures, 3);
  EXPECT_EQ(imu[0].chi2, 41.5);
  EXPECT_EQ(imu[0].dof, 39);
  EXPECT_EQ(imu[0].worst_residual, "p01 specific_force z");
  EXPECT_EQ(imu[0].pass, false);
  ASSERT_EQ(imu[0].parameters.size(), 5u);
  EXPECT_EQ(imu[0].parameters[0].value, 152.125);  // exactly
  EXPECT_EQ(imu[0].parameters[3].parameter, "gyro_bias_z");
  EXPECT_EQ(imu[0].parameters[3].sigma, 0.0005);
  EXPECT_EQ(imu[1].model, "gyro-rate-transfer");
  ASSERT_EQ(imu[1].parameters.size(), 1u);
  EXPECT_FALSE(imu[1].parameters[0].pass.has_value());
  // What `rigctl history --json` prints: the same as read from the session.
  EXPECT_EQ(rig::records::to_json(history->front())["imu_estimates"],
            rig::records::to_json(*rec)["imu_estimates"]);
  EXPECT_EQ(rig::records::to_json(*rec)["imu_estimates"][0]["parameters"][2]["kind"],
            "scale_factor");
}

// The schema of the first release (schema 1), as a rigd of that release left it: its database
// must upgrade in place when a newer rigd or rigctl opens it, its records kept.
TEST_F(Records, ADatabaseOfSchema1IsUpgradedInPlaceWithNothingLost) {
  {
    auto db = rig::records::Database::open(target_);
    ASSERT_TRUE(db.ok()) << db.error().message();
    ASSERT_TRUE((*db)
                    ->exec(R"(CREATE TABLE schema_version (version INTEGER PRIMARY KEY,
           applied TEXT NOT NULL);
         CREATE TABLE sessions (
           session_id TEXT PRIMARY KEY,
           path TEXT NOT NULL,
           ins_serial BIGINT, ins_vendor BIGINT, ins_product BIGINT, ins_revision BIGINT,
           rig_id TEXT NOT NULL,
           reference_model TEXT NOT NULL, reference_serial TEXT NOT NULL,
           reference_calibration_due TEXT NOT NULL, reference_override TEXT NOT NULL,
           procedure TEXT NOT NULL, procedure_sha256 TEXT NOT NULL,
           software_version TEXT NOT NULL, operator TEXT NOT NULL,
           started TEXT NOT NULL, finished TEXT NOT NULL,
           outcome TEXT NOT NULL, reason TEXT NOT NULL,
           final_method TEXT NOT NULL,
           roll_deg DOUBLE PRECISION, pitch_deg DOUBLE PRECISION, yaw_deg DOUBLE PRECISION,
           u_roll_deg DOUBLE PRECISION, u_pitch_deg DOUBLE PRECISION, u_yaw_deg DOUBLE PRECISION,
           verify_pass INTEGER,
           manifest_sha256 TEXT NOT NULL,
           recorded_at TEXT NOT NULL);
         CREATE INDEX sessions_by_serial ON sessions (ins_serial, started);
         CREATE TABLE method_results (
           session_id TEXT NOT NULL REFERENCES sessions (session_id) ON DELETE CASCADE,
           name TEXT NOT NULL, method TEXT NOT NULL,
           roll_deg DOUBLE PRECISION, pitch_deg DOUBLE PRECISION, yaw_deg DOUBLE PRECISION,
           u_roll_deg DOUBLE PRECISION, u_pitch_deg DOUBLE PRECISION, u_yaw_deg DOUBLE PRECISION,
           PRIMARY KEY (session_id, name));
         CREATE TABLE uploads (
           session_id TEXT NOT NULL REFERENCES sessions (session_id) ON DELETE CASCADE,
           seq INTEGER NOT NULL, source TEXT NOT NULL,
           before_roll_deg DOUBLE PRECISION, before_pitch_deg DOUBLE PRECISION,
           before_yaw_deg DOUBLE PRECISION, before_enabled INTEGER,
           written_roll_deg DOUBLE PRECISION, written_pitch_deg DOUBLE PRECISION,
           written_yaw_deg DOUBLE PRECISION, written_enabled INTEGER,
           after_roll_deg DOUBLE PRECISION, after_pitch_deg DOUBLE PRECISION,
           after_yaw_deg DOUBLE PRECISION, after_enabled INTEGER,
           crc BIGINT, expected_crc BIGINT, stored INTEGER NOT NULL, pass INTEGER NOT NULL,
           message TEXT NOT NULL,
           PRIMARY KEY (session_id, seq));
         CREATE TABLE verifications (
           session_id TEXT NOT NULL REFERENCES sessions (session_id) ON DELETE CASCADE,
           seq INTEGER NOT NULL, name TEXT NOT NULL, capture TEXT NOT NULL,
           residual_roll_deg DOUBLE PRECISION, residual_pitch_deg DOUBLE PRECISION,
           residual_yaw_deg DOUBLE PRECISION,
           tolerance_roll_deg DOUBLE PRECISION, tolerance_pitch_deg DOUBLE PRECISION,
           tolerance_yaw_deg DOUBLE PRECISION,
           pass INTEGER NOT NULL,
           PRIMARY KEY (session_id, seq));
         INSERT INTO schema_version VALUES (1, '2026-01-01T00:00:00Z');
         INSERT INTO sessions VALUES ('S1', '/s/S1', 777, 4660, 7, 3, 'rig-7', 'AC3350', 'T-42',
           '2030-01-31', '', 'full-calibration', 'ab', '1.0', 'alice',
           '2026-01-01T10:00:00.000Z', '2026-01-01T11:00:00.000Z', 'pass', '', 'multi',
           0.2, 0.1, -0.3, 0.002, 0.002, 0.002, 1, 'cd', '2026-01-01T11:00:01Z');
         INSERT INTO method_results VALUES ('S1', 'multi', 'multi-pose', 0.2, 0.1, -0.3,
           0.002, 0.002, 0.002);
         INSERT INTO uploads VALUES ('S1', 0, 'multi', 0, 0, 0, 1, 0.2, 0.1, -0.3, 1,
           0.2, 0.1, -0.3, 1, 3735928559, 3735928559, 1, 1, ''))")
                    .ok());
  }
  auto store = Store::open(target_);
  ASSERT_TRUE(store.ok()) << store.error().message();
  auto db = rig::records::Database::open(target_);
  ASSERT_TRUE(db.ok());
  auto versions = (*db)->query("SELECT version FROM schema_version ORDER BY version");
  ASSERT_TRUE(versions.ok());
  ASSERT_EQ(versions->size(), static_cast<std::size_t>(rig::records::schema_version()));
  EXPECT_EQ(rig::records::schema_version(), 2);
  EXPECT_EQ(versions->back()[0], "2");
  // The old record, whole, without estimates of the sensors.
  auto old = store->history(777);
  ASSERT_TRUE(old.ok()) << old.error().message();
  ASSERT_EQ(old->size(), 1u);
  EXPECT_EQ(old->front().session_id, "S1");
  EXPECT_EQ(old->front().operator_name, "alice");
  EXPECT_EQ(old->front().misalignment_deg.yaw, -0.3);
  ASSERT_EQ(old->front().methods.size(), 1u);
  ASSERT_NE(old->front().as_left(), nullptr);
  EXPECT_EQ(old->front().as_left_crc(), 0xdeadbeefLL);
  EXPECT_TRUE(old->front().imu_estimates.empty());
  // And the upgraded database takes a session with estimates next to it.
  auto path =
      make_session(dir_ / "sessions", "2026-03-01T10:00:00.000Z", 777, {0.2, 0.1, -0.3, 0.002},
                   set(0.2, 0.1, -0.3), set(0.2, 0.1, -0.3), imu_estimates(10));
  auto rec = rig::daemon::load_session_record(path);
  ASSERT_TRUE(rec.ok()) << rec.error().message();
  ASSERT_TRUE(store->record(*rec).ok());
  auto both = store->history(777);
  ASSERT_TRUE(both.ok());
  ASSERT_EQ(both->size(), 2u);
  EXPECT_EQ(both->front().imu_estimates.size(), 2u);
  EXPECT_TRUE(both->back().imu_estimates.empty());
}

TEST(RecordsTarget, ThePasswordOfAConnectionStringIsNeverShown) {
  auto shown = [](const std::string& text) { return rig::records::parse_target(text)->shown(); };
  EXPECT_EQ(shown("host=db dbname=rig user=lab password=s3cret"), "host=db dbname=rig user=lab");
  EXPECT_EQ(shown("password='a b\\' c' host=db dbname=rig"), "host=db dbname=rig");
  EXPECT_EQ(shown("host=db password = x dbname=rig"), "host=db dbname=rig");
  EXPECT_EQ(shown("postgresql://lab:s3cret@db:5432/rig"), "postgresql://lab@db:5432/rig");
  EXPECT_EQ(shown("postgres://lab@db/rig"), "postgres://lab@db/rig");
  EXPECT_EQ(shown("/var/lib/rig/sessions/results.sqlite"), "/var/lib/rig/sessions/results.sqlite");
  EXPECT_EQ(rig::records::parse_target("host=db password=x")->describe(), "postgresql host=db");
}

TEST(RecordsConfig, RigAndResultsKeysAreReadAndAnOverdueReferenceRefuses) {
  std::ifstream in(RIG_SOURCE_DIR "/config/rig-sim.yaml");
  std::string text((std::istreambuf_iterator<char>(in)), {});
  auto plain = rig::config::parse_config(text, RIG_SOURCE_DIR "/config/rig-sim.yaml");
  ASSERT_TRUE(plain.ok()) << plain.error().message();
  EXPECT_EQ(plain->results_target().where, (plain->sessions_dir / "results.sqlite").string());
  text +=
      "rig:\n  id: rig-7\n  reference: {model: AC3350, serial: T-42, calibration_due: "
      "2026-06-30}\nresults: {postgresql: \"host=db dbname=rig\"}\n";
  auto cfg = rig::config::parse_config(text, RIG_SOURCE_DIR "/config/rig-sim.yaml");
  ASSERT_TRUE(cfg.ok()) << cfg.error().message();
  EXPECT_EQ(cfg->rig.id, "rig-7");
  EXPECT_EQ(cfg->results_target().kind, Target::Kind::postgresql);
  EXPECT_TRUE(rig::config::reference_in_date(cfg->rig, "2026-06-30").ok());
  auto late = rig::config::reference_in_date(cfg->rig, "2026-07-01");
  ASSERT_FALSE(late.ok());
  EXPECT_NE(late.error().message().find("--override-calibration-due"), std::string::npos);
  auto bad = rig::config::parse_config(
      text + "", RIG_SOURCE_DIR "/config/rig-sim.yaml");  // the same text parses again
  EXPECT_TRUE(bad.ok());
  std::string wrong = text;
  wrong.replace(wrong.find("2026-06-30"), 10, "30.06.2026");
  auto refused = rig::config::parse_config(wrong, RIG_SOURCE_DIR "/config/rig-sim.yaml");
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.error().message().find("calibration_due"), std::string::npos);
}

}  // namespace
