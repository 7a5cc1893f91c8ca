// The results database, the same suite on SQLite and on a real PostgreSQL server started here
// (RIG_RECORDS_POSTGRESQL): sessions recorded from their directories with everything a
// certificate needs, once each, newest first, drift flagged beyond its bound, and a database
// that is away loses nothing.
#include <gtest/gtest.h>

#include <chrono>
#include <fstream>
#include <thread>

#include "pg_server.hpp"
#include "rig/config/config.hpp"
#include "rig/daemon/recorder.hpp"
#include "rig/daemon/session.hpp"
#include "rig/records/store.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using rig::records::Store;
using rig::records::Target;
using namespace std::chrono_literals;

struct Measured {
  double roll, pitch, yaw, u;
};

json set(double r, double p, double y) {
  return {{"roll", r}, {"pitch", p}, {"yaw", y}, {"enabled", true}};
}

// A finished session as rigd leaves it: result.json, procedure.yaml, version.txt, manifest.
fs::path make_session(const fs::path& sessions, const std::string& started, std::int64_t serial,
                      Measured m, json as_found, json as_left) {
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
