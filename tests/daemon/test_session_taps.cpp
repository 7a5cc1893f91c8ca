// The session taps (rig/daemon/session_taps.hpp) on a real session directory: CAN frames in
// candump format into can.log, the relay's transactions straight into modbus.log, the table's
// queued from another thread (the safety thread's role) and written by drain_table_log, the
// queue's bound, and nothing recorded without a session.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "rig/daemon/session_taps.hpp"

namespace {

namespace fs = std::filesystem;
using rig::daemon::Session;
using rig::daemon::SessionTaps;

std::string read(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::size_t lines(const std::string& text) {
  return static_cast<std::size_t>(std::count(text.begin(), text.end(), '\n'));
}

class SessionTapsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("rig-taps-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    auto s = Session::create(dir_, "taps", "1", std::chrono::system_clock::now());
    ASSERT_TRUE(s) << s.error().message();
    session_ = std::move(*s);
  }
  void TearDown() override {
    session_.reset();
    fs::remove_all(dir_);
  }
  rig::modbus::Transaction transaction(int address) {
    rig::modbus::Transaction t;
    t.started = std::chrono::system_clock::now();
    t.function = 3;
    t.address = address;
    t.count = 1;
    t.values = {7};
    t.ok = true;
    return t;
  }
  std::string log(const char* name) {
    EXPECT_TRUE(session_->sync_logs());
    return read(session_->path() / name);
  }

  fs::path dir_;
  std::shared_ptr<Session> session_;
};

TEST_F(SessionTapsTest, CanFramesGoToTheRecordingsCanLogOnly) {
  SessionTaps taps;
  const auto t = std::chrono::system_clock::time_point(std::chrono::seconds(1700000000));
  taps.can_frame(rig::can::Frame::standard(0x190, {1, 2}), t);  // nothing records yet
  taps.record_into(session_, "can0");
  EXPECT_EQ(taps.recording(), session_);
  taps.can_frame(rig::can::Frame::standard(0x190, {1, 2}), t);
  taps.record_into(nullptr, "");
  taps.can_frame(rig::can::Frame::standard(0x191, {3}), t);
  EXPECT_EQ(taps.recording(), nullptr);
  const auto text = log("can.log");
  EXPECT_EQ(text, "(1700000000.000000) can0 190#0102\n");
}

TEST_F(SessionTapsTest, EventsGoToEventsJsonl) {
  SessionTaps taps;
  taps.event({{"kind", "lost"}, {"message", "before the recording"}});
  taps.record_into(session_, "can0");
  taps.event({{"kind", "ins"}, {"message", "INS power on"}, {"time", "2026-12-25T00:00:00Z"}});
  const auto text = read(session_->path() / "events.jsonl");
  EXPECT_EQ(lines(text), 1u);
  EXPECT_NE(text.find("INS power on"), std::string::npos);
}

TEST_F(SessionTapsTest, TheRelayWritesAtOnceTheTableOnlyThroughTheDrain) {
  SessionTaps taps;
  auto relay = taps.modbus_sink();
  auto table = taps.table_sink();
  table("table", transaction(1));  // before the recording: dropped, not queued
  taps.record_into(session_, "can0");
  relay("relay", transaction(2));
  std::thread safety([&] {
    for (int i = 0; i < 100; ++i)
      table("table", transaction(100 + i));
  });
  safety.join();
  auto text = log("modbus.log");
  EXPECT_EQ(lines(text), 1u);  // the table's lines wait for the loop
  EXPECT_NE(text.find(" relay unit="), std::string::npos);
  taps.drain_table_log();
  text = log("modbus.log");
  EXPECT_EQ(lines(text), 101u);
  EXPECT_EQ(text.find("addr=1 "), std::string::npos);
  EXPECT_NE(text.find(" table unit=0 fc=3 addr=199 count=1 values=[7] ok"), std::string::npos);
}

TEST_F(SessionTapsTest, AFullQueueCountsTheLinesItDrops) {
  SessionTaps taps;
  taps.record_into(session_, "can0");
  auto table = taps.table_sink();
  const std::size_t line = rig::daemon::modbus_log_line("table", transaction(1)).size();
  const std::size_t fit = SessionTaps::kMaxTableBytes / line;
  for (std::size_t i = 0; i < fit + 5; ++i)
    table("table", transaction(1));
  taps.record_into(nullptr, "");  // drains into the session that recorded them
  const auto text = log("modbus.log");
  EXPECT_EQ(lines(text), fit + 1);
  EXPECT_NE(text.find("5 table lines dropped: rigd's loop did not write them in time"),
            std::string::npos);
}

}  // namespace
