// Paging through a sessions directory: sessions.list's order, `before` and `limit`, hostile
// values, and an index that reads a session again only when its directory changed.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "rig/session/session.hpp"
#include "tests/base/temp_dir.hpp"

namespace fs = std::filesystem;
using namespace rig::daemon;

namespace {

class SessionIndexTest : public ::testing::Test {
 protected:
  /// A finished session (result.json with `outcome`) named like rigd names them.
  std::string add(int n, const std::string& outcome = "pass") {
    char id[64];
    std::snprintf(id, sizeof id, "2026%04dT000000Z-full-calibration-%d", 1000 + n, n);
    fs::create_directories(dir_ / id);
    write_result(id, outcome);
    return id;
  }
  void write_result(const std::string& id, const std::string& outcome) {
    std::ofstream(dir_ / id / "result.json")
        << R"({"procedure": "full-calibration", "outcome": ")" << outcome << "\"}\n";
  }
  /// Sets a directory's mtime back to one time a minute ago, as if it had not changed since.
  void age(const fs::path& p) { fs::last_write_time(p, aged_); }
  const fs::file_time_type aged_ = fs::file_time_type::clock::now() - std::chrono::minutes(1);

  std::vector<std::string> ids(const SessionPage& page) {
    std::vector<std::string> out;
    for (const auto& s : page.sessions)
      out.push_back(s.id);
    return out;
  }

  rig::test::TempDir dir_{"rig-session-index-test"};
};

TEST_F(SessionIndexTest, APageIsTheLatestSessionsOldestFirst) {
  std::vector<std::string> all;
  for (int n = 0; n < 120; ++n)
    all.push_back(add(n));
  SessionIndex index(dir_);
  auto page = index.page(50, "");
  EXPECT_EQ(page.total, 120u);
  EXPECT_EQ(page.older, 70u);
  EXPECT_EQ(ids(page), std::vector<std::string>(all.begin() + 70, all.end()));
  EXPECT_EQ(page.next_before, all[70]);
  EXPECT_EQ(page.sessions.front().outcome, "pass");
  EXPECT_EQ(page.sessions.front().procedure, "full-calibration");
  EXPECT_EQ(page.sessions.front().started, "2026-10-70T00:00:00Z");
  // Page by page to the oldest: every session once, in order.
  std::vector<std::string> seen = ids(page);
  while (!page.next_before.empty()) {
    page = index.page(50, page.next_before);
    auto more = ids(page);
    seen.insert(seen.begin(), more.begin(), more.end());
  }
  EXPECT_EQ(seen, all);
  EXPECT_EQ(page.older, 0u);
}

TEST_F(SessionIndexTest, BeforeNeedNotNameAnExistingSession) {
  auto a = add(1), b = add(2), c = add(3);
  SessionIndex index(dir_);
  EXPECT_EQ(ids(index.page(10, c)), (std::vector<std::string>{a, b}));
  // Between b and c (c's id with a later suffix sorts after c: "...-3-2" > "...-3").
  EXPECT_EQ(ids(index.page(10, c + "-2")), (std::vector<std::string>{a, b, c}));
  EXPECT_TRUE(index.page(10, "20000101T000000Z-x-1").sessions.empty());
  EXPECT_EQ(index.page(10, "20000101T000000Z-x-1").total, 3u);
  EXPECT_EQ(ids(index.page(1, "")), (std::vector<std::string>{c}));
}

TEST_F(SessionIndexTest, OnlySessionDirectoriesAreListed) {
  auto a = add(1);
  fs::create_directories(dir_ / ".records-queue");
  std::ofstream(dir_ / "results.sqlite") << "x";
  std::ofstream(dir_ / "20260101T000000Z-a-file-1") << "not a directory";
  fs::create_directories(dir_ / "not-a-session");
  // A symlink named like a session, to a directory outside: not listed, nothing of it read.
  fs::create_directories(dir_.string() + "-outside");
  std::ofstream(dir_.string() + "-outside/result.json") << R"({"outcome": "pass"})";
  fs::create_directory_symlink(dir_.string() + "-outside", dir_ / "20261213T004725Z-evil-1");
  SessionIndex index(dir_);
  EXPECT_EQ(ids(index.page(50, "")), (std::vector<std::string>{a}));
  EXPECT_EQ(index.size(), 1u);
  EXPECT_FALSE(index.find("not-a-session"));
  EXPECT_FALSE(index.find("../etc"));
  ASSERT_TRUE(index.find(a));
  EXPECT_EQ(index.find(a)->outcome, "pass");
  EXPECT_FALSE(index.find("20261213T004725Z-evil-1"));
  fs::remove_all(dir_.string() + "-outside");
}

TEST_F(SessionIndexTest, NewAndRemovedSessionsShowAtTheNextPage) {
  auto a = add(1);
  age(dir_);
  SessionIndex index(dir_);
  EXPECT_EQ(index.page(50, "").total, 1u);
  auto b = add(2);  // the directory's mtime changes
  EXPECT_EQ(ids(index.page(50, "")), (std::vector<std::string>{a, b}));
  fs::remove_all(dir_ / a);
  EXPECT_EQ(ids(index.page(50, "")), (std::vector<std::string>{b}));
  EXPECT_FALSE(index.find(a));
}

TEST_F(SessionIndexTest, ASessionIsReadAgainOnlyWhenItsDirectoryChanged) {
  auto a = add(1, "running-soon");
  fs::create_directories(dir_ / a / "captures");
  std::ofstream(dir_ / a / "running") << "{}";
  age(dir_ / a);
  age(dir_);
  SessionIndex index(dir_);
  EXPECT_EQ(index.page(50, "").sessions[0].outcome, "running");
  // A file rewritten in place leaves the directory's mtime alone: the index keeps what it read
  // (it does not open the session's files again for every page).
  fs::remove(dir_ / a / "running");
  age(dir_ / a);
  write_result(a, "fail");
  EXPECT_EQ(index.page(50, "").sessions[0].outcome, "running");
  // A run ends as rigd ends it: the marker goes and result.json is renamed into place, and the
  // directory's mtime changes with them.
  fs::remove(dir_ / a / "result.json");
  ASSERT_TRUE(write_file_atomic(dir_ / a / "result.json", "{\"outcome\": \"pass\"}\n").ok());
  EXPECT_EQ(index.page(50, "").sessions[0].outcome, "pass");
  EXPECT_EQ(index.find(a)->outcome, "pass");
}

TEST_F(SessionIndexTest, AFreshMtimeIsNotTrusted) {
  // Changed within the file system's clock tick of the last read: read again every time until
  // the mtime is old enough to show any later change.
  auto a = add(1);
  SessionIndex index(dir_);
  EXPECT_EQ(index.page(50, "").sessions[0].outcome, "pass");
  write_result(a, "aborted");  // in place, in the same second: the mtime may not move
  EXPECT_EQ(index.page(50, "").sessions[0].outcome, "aborted");
}

TEST_F(SessionIndexTest, AMissingDirectoryIsAnEmptyList) {
  SessionIndex index(dir_ / "absent");
  auto page = index.page(50, "");
  EXPECT_TRUE(page.sessions.empty());
  EXPECT_EQ(page.total, 0u);
  EXPECT_TRUE(page.next_before.empty());
  fs::create_directories(dir_ / "absent");
  std::ofstream(dir_ / "absent" / "x");
  fs::create_directories(dir_ / "absent" / "20260101T000000Z-x-1");
  EXPECT_EQ(index.page(50, "").total, 1u);
}

TEST(SessionPageRequest, LimitAndBeforeAreCheckedAsHostileInput) {
  auto plain = session_page_request(nlohmann::json::object());
  ASSERT_TRUE(plain.ok());
  EXPECT_EQ(plain->limit, 50u);
  EXPECT_EQ(plain->before, "");
  auto asked = session_page_request({{"limit", 1000}, {"before", "20261213T004725Z-x-1"}});
  ASSERT_TRUE(asked.ok());
  EXPECT_EQ(asked->limit, 1000u);
  EXPECT_EQ(asked->before, "20261213T004725Z-x-1");
  for (const auto& bad : {nlohmann::json{{"limit", 0}}, nlohmann::json{{"limit", 1001}},
                          nlohmann::json{{"limit", -1}}, nlohmann::json{{"limit", 2.5}},
                          nlohmann::json{{"limit", "50"}}, nlohmann::json{{"limit", 1e300}},
                          nlohmann::json{{"before", "../etc"}}, nlohmann::json{{"before", ""}},
                          nlohmann::json{{"before", std::string(300, 'a')}},
                          nlohmann::json{{"before", "2026\nx"}}, nlohmann::json{{"before", 5}}})
    EXPECT_FALSE(session_page_request(bad).ok()) << bad.dump();
  auto why = session_page_request({{"before", "../etc"}});
  EXPECT_NE(why.error().message().find("parameter 'before': '../etc' is not a session id"),
            std::string::npos)
      << why.error().message();
}

TEST(SessionPageJson, SaysWhatIsOlderAndHowToAskForIt) {
  SessionPage page;
  page.total = 3;
  page.older = 1;
  page.next_before = "20260102T000000Z-x-2";
  SessionInfo info;
  info.id = "20260102T000000Z-x-2";
  info.path = "/s/20260102T000000Z-x-2";
  info.outcome = "pass";
  page.sessions = {info};
  auto j = to_json(page);
  EXPECT_EQ(j["total"], 3);
  EXPECT_EQ(j["older"], 1);
  EXPECT_EQ(j["more"], true);
  EXPECT_EQ(j["next_before"], "20260102T000000Z-x-2");
  EXPECT_EQ(j["sessions"][0]["path"], "/s/20260102T000000Z-x-2");
  page.next_before.clear();
  page.older = 0;
  EXPECT_TRUE(to_json(page)["next_before"].is_null());
  EXPECT_EQ(to_json(page)["more"], false);
}

}  // namespace
