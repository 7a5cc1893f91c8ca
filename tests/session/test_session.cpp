// Sessions: atomic files, raw logs, the manifest and its verification, interrupted sessions.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <thread>

#include "rig/session/session.hpp"
#include "tests/base/temp_dir.hpp"

namespace fs = std::filesystem;
using namespace rig::daemon;

namespace {

class SessionTest : public ::testing::Test {
 protected:
  rig::test::TempDir dir_{"rig-session-test"};
};

std::string read(const fs::path& p) {
  std::ifstream in(p);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

TEST_F(SessionTest, Sha256MatchesKnownVectors) {
  std::ofstream(dir_ / "empty").close();
  std::ofstream(dir_ / "abc") << "abc";
  EXPECT_EQ(*sha256_file(dir_ / "empty"),
            "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(*sha256_file(dir_ / "abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
}

TEST_F(SessionTest, AtomicWriteReplacesWholeFileAndLeavesNoTemp) {
  ASSERT_TRUE(write_file_atomic(dir_ / "r.json", "old\n").ok());
  ASSERT_TRUE(write_file_atomic(dir_ / "r.json", "new contents\n").ok());
  EXPECT_EQ(read(dir_ / "r.json"), "new contents\n");
  int files = 0;
  for (auto& e : fs::directory_iterator(dir_))
    files += e.is_regular_file();
  EXPECT_EQ(files, 1);
  // A directory that does not exist: an error, not a half-written file.
  EXPECT_FALSE(write_file_atomic(dir_ / "nope" / "r.json", "x").ok());
}

TEST_F(SessionTest, LifecycleWritesLayoutAndAValidManifest) {
  auto t = std::chrono::system_clock::from_time_t(1765587600);  // 2025-12-13T01:00:00Z
  auto s = Session::create(dir_, "full-calibration", "12345678", t);
  ASSERT_TRUE(s.ok()) << s.error().message();
  auto& session = **s;
  EXPECT_EQ(session.id(), "20251213T010000Z-full-calibration-12345678");
  EXPECT_TRUE(fs::exists(session.path() / "running"));
  auto listed = list_sessions(dir_);
  ASSERT_EQ(listed.size(), 1u);
  EXPECT_EQ(listed[0].outcome, "running");
  EXPECT_EQ(listed[0].procedure, "full-calibration");
  EXPECT_EQ(listed[0].started, "2025-12-13T01:00:00Z");

  ASSERT_TRUE(session.write_file("procedure.yaml", "name: x\n").ok());
  session.log("can.log").append("(1.000000) vcan0 190#01\n");
  session.log("captures/a.csv").append("time,counter\n");
  session.append_event({{"kind", "procedure_started"}});
  ASSERT_TRUE(session.write_json("result.json", {{"outcome", "pass"}}).ok());
  ASSERT_TRUE(session.finish().ok());

  EXPECT_FALSE(fs::exists(session.path() / "running"));
  EXPECT_TRUE(verify_manifest(session.path()).ok());
  std::string manifest = read(session.path() / "MANIFEST.sha256");
  EXPECT_NE(manifest.find("  captures/a.csv\n"), std::string::npos);
  EXPECT_NE(manifest.find("  events.jsonl\n"), std::string::npos);
  EXPECT_EQ(list_sessions(dir_)[0].outcome, "pass");

  // A second session in the same second gets its own directory.
  auto again = Session::create(dir_, "full-calibration", "12345678", t);
  ASSERT_TRUE(again.ok());
  EXPECT_EQ((*again)->id(), "20251213T010000Z-full-calibration-12345678-2");
}

TEST_F(SessionTest, ManifestVerificationFindsChangedMissingAndExtraFiles) {
  auto s = Session::create(dir_, "p", "1", std::chrono::system_clock::now());
  ASSERT_TRUE(s.ok());
  fs::path p = (*s)->path();
  ASSERT_TRUE((*s)->write_file("result.json", "{}\n").ok());
  ASSERT_TRUE((*s)->write_file("report.md", "# r\n").ok());
  ASSERT_TRUE((*s)->finish().ok());
  ASSERT_TRUE(verify_manifest(p).ok());

  std::ofstream(p / "result.json", std::ios::app) << " ";
  auto changed = verify_manifest(p);
  ASSERT_FALSE(changed.ok());
  EXPECT_NE(changed.error().message().find("'result.json': hash differs"), std::string::npos);

  ASSERT_TRUE(write_manifest(p).ok());
  fs::remove(p / "report.md");
  std::ofstream(p / "stray.txt") << "x";
  auto r = verify_manifest(p);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message().find("'report.md': missing"), std::string::npos);
  EXPECT_NE(r.error().message().find("'stray.txt': not in the manifest"), std::string::npos);
}

TEST_F(SessionTest, AbandonedRunningSessionIsMarkedInterruptedNotResumed) {
  auto s = Session::create(dir_, "p", "1", std::chrono::system_clock::now());
  ASSERT_TRUE(s.ok());
  fs::path p = (*s)->path();
  // A live daemon's session (here: our parent's pid) is left alone...
  ASSERT_TRUE(
      write_file_atomic(p / "running", "{\"pid\": " + std::to_string(::getppid()) + "}\n").ok());
  EXPECT_TRUE(mark_interrupted_sessions(dir_).empty());
  // ...one whose process is gone is marked interrupted, with an event and a manifest.
  ASSERT_TRUE(write_file_atomic(p / "running", "{\"pid\": 999999999}\n").ok());
  auto marked = mark_interrupted_sessions(dir_);
  ASSERT_EQ(marked.size(), 1u);
  EXPECT_EQ(marked[0], p);
  EXPECT_FALSE(fs::exists(p / "running"));
  EXPECT_TRUE(fs::exists(p / "interrupted"));
  EXPECT_NE(read(p / "events.jsonl").find("session_interrupted"), std::string::npos);
  EXPECT_TRUE(verify_manifest(p).ok());
  EXPECT_EQ(list_sessions(dir_)[0].outcome, "interrupted");
}

TEST_F(SessionTest, StartLooksOnlyAtTheListOfUnfinishedSessions) {
  // The list: a session is in it from its creation until it is finished.
  auto done = Session::create(dir_, "p", "1", std::chrono::system_clock::now());
  ASSERT_TRUE(done.ok());
  const auto listed = dir_ / ".running" / (*done)->id();
  EXPECT_TRUE(fs::exists(listed));
  ASSERT_TRUE((*done)->finish().ok());
  EXPECT_FALSE(fs::exists(listed));
  // A daemon that died mid-run left its session in the list: marked, and out of the list.
  auto left = Session::create(dir_, "p", "2", std::chrono::system_clock::now());
  ASSERT_TRUE(left.ok());
  ASSERT_TRUE(write_file_atomic((*left)->path() / "running", "{\"pid\": 999999999}\n").ok());
  auto marked = mark_interrupted_sessions(dir_);
  ASSERT_EQ(marked.size(), 1u);
  EXPECT_EQ(marked[0], (*left)->path());
  EXPECT_FALSE(fs::exists(dir_ / ".running" / (*left)->id()));
  // With the list there, a session outside it is not looked at: a start costs what the
  // unfinished sessions do, not what the directory holds.
  fs::create_directories(dir_ / "20260101T000000Z-p-9");
  std::ofstream(dir_ / "20260101T000000Z-p-9" / "running") << "{\"pid\": 999999999}\n";
  EXPECT_TRUE(mark_interrupted_sessions(dir_).empty());
  // An entry of the list that names no session is dropped; one not named like a session is
  // never used as a path.
  std::ofstream(dir_ / ".running" / "20260101T000000Z-gone-1").close();
  std::ofstream(dir_ / ".running" / "not a session").close();
  EXPECT_TRUE(mark_interrupted_sessions(dir_).empty());
  EXPECT_FALSE(fs::exists(dir_ / ".running" / "20260101T000000Z-gone-1"));
  // The session list does not show the list.
  for (const auto& info : list_sessions(dir_))
    EXPECT_NE(info.id, ".running");
}

TEST_F(SessionTest, ADirectoryWithoutTheListIsLookedAtWholeOnce) {
  // Sessions of a rigd before the list existed: every one is looked at, then the list begins.
  fs::create_directories(dir_ / "20260101T000000Z-p-1");
  std::ofstream(dir_ / "20260101T000000Z-p-1" / "running") << "{\"pid\": 999999999}\n";
  fs::create_directories(dir_ / "20260101T000001Z-p-2");
  auto marked = mark_interrupted_sessions(dir_);
  ASSERT_EQ(marked.size(), 1u);
  EXPECT_EQ(marked[0].filename(), "20260101T000000Z-p-1");
  EXPECT_TRUE(fs::is_directory(dir_ / ".running"));
}

}  // namespace

TEST_F(SessionTest, RawLogsAreBufferedAndNothingIsLostAtACleanEnd) {
  auto s = Session::create(dir_, "p", "1", std::chrono::system_clock::now());
  ASSERT_TRUE(s.ok());
  auto& session = **s;
  const fs::path can_log = session.path() / "can.log";
  std::string expected;
  for (int i = 0; i < 10; ++i) {
    const std::string line = "(1.0000" + std::to_string(i) + "0) vcan0 190#01\n";
    session.log("can.log").append(line);
    expected += line;
  }
  EXPECT_LT(fs::file_size(can_log), expected.size()) << "held in memory, not one write per line";
  ASSERT_TRUE(session.log("can.log").flush().ok());
  EXPECT_EQ(read(can_log), expected);

  // 64 KiB pending go to the file without being asked; the rest at the end of the run.
  const std::string line(99, 'x');
  for (int i = 0; i < 1000; ++i) {
    session.log("captures/a.csv").append(line + "\n");
  }
  EXPECT_GE(fs::file_size(session.path() / "captures/a.csv"), 64u * 1024);
  session.append_event({{"kind", "capture_started"}});
  EXPECT_NE(read(session.path() / "events.jsonl").find("capture_started"), std::string::npos)
      << "events are written at once";
  ASSERT_TRUE(session.finish().ok());
  EXPECT_EQ(fs::file_size(session.path() / "captures/a.csv"), 100u * 1000);
  EXPECT_EQ(read(can_log), expected);
  EXPECT_TRUE(verify_manifest(session.path()).ok());
}

TEST_F(SessionTest, AppendLogWritesItsBufferWhenDestroyed) {
  const fs::path p = dir_ / "raw.log";
  {
    auto log = AppendLog::open(p);
    ASSERT_TRUE(log.ok());
    (*log)->append("a\n");
    (*log)->append("b\n");
  }
  EXPECT_EQ(read(p), "a\nb\n");
}

TEST_F(SessionTest, AppendLogWritesTextThatIsASecondOldOnTheNextAppend) {
  const fs::path p = dir_ / "slow.log";
  auto log = AppendLog::open(p);
  ASSERT_TRUE(log.ok());
  (*log)->append("first\n");
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (fs::file_size(p) == 0 && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));  // a 100 Hz writer
    (*log)->append("next\n");
  }
  ASSERT_GT(fs::file_size(p), 0u) << "a slow writer's lines reach the file within about 1 s";
  EXPECT_EQ(read(p).rfind("first\n", 0), 0u);
}

TEST(IsoTime, MillisecondsAndMomentsBefore1970ReadAsTheClockShowsThem) {
  using std::chrono::milliseconds;
  using std::chrono::system_clock;
  EXPECT_EQ(rig::daemon::iso_time(system_clock::time_point(milliseconds(1765586845123))),
            "2025-12-13T00:47:25.123Z");
  EXPECT_EQ(rig::daemon::iso_time(system_clock::time_point(milliseconds(-1))),
            "1969-12-31T23:59:59.999Z");
  EXPECT_EQ(rig::daemon::iso_time(system_clock::time_point(milliseconds(-1000))),
            "1969-12-31T23:59:59.000Z");
}
