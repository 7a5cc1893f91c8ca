// The INS state machine (rig/daemon/ins_machine.hpp) on its own: the operator's words for each
// state, what the relay and rigd's own switching change, the heartbeat loss's wording, and the
// waits (condition, NMT start repeated, abort, timeout, a boot-up after a re-power) on a loop
// driven by the test. The INS is a scripted one.
#include <gtest/gtest.h>

#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/io_context.hpp>

#include "rig/daemon/ins_machine.hpp"
#include "scripted_ins.hpp"

namespace {

using namespace std::chrono_literals;
using namespace rig::daemon;
namespace procedure = rig::procedure;

struct Said {
  std::string kind, message;
  Severity severity;
};

class InsMachineTest : public ::testing::Test {
 protected:
  InsMachine& machine() {
    if (!machine_)
      machine_ = std::make_unique<InsMachine>(
          io_, ins_,
          InsMachine::Options{.bus = "can0",
                              .bus_down = [this] { return bus_down_; },
                              .can_check = "that can0 is up",
                              .aborted = [this] { return aborted_; },
                              .event =
                                  [this](const std::string& k, const std::string& m, Severity s) {
                                    said_.push_back({k, m, s});
                                  }});
    return *machine_;
  }
  /// Runs the loop until `done` answered, at most `limit`.
  std::optional<rig::Result<void>> run(std::function<void(InsMachine::Answer)> start,
                                       std::chrono::milliseconds limit = 3s) {
    std::optional<rig::Result<void>> out;
    start([&](rig::Result<void> r) { out = std::move(r); });
    const auto deadline = std::chrono::steady_clock::now() + limit;
    while (!out && std::chrono::steady_clock::now() < deadline)
      io_.run_for(10ms);
    return out;
  }
  rig::ins::AttitudeSample aligned_sample() {
    rig::ins::AttitudeSample s;
    s.time = std::chrono::system_clock::now();
    s.status = rig::ins::status_bit::aligned;
    return s;
  }

  boost::asio::io_context io_;
  // Keeps run_for running when no timer waits (a finished wait leaves none).
  boost::asio::executor_work_guard<boost::asio::io_context::executor_type> guard_ =
      boost::asio::make_work_guard(io_);
  rig::daemon::test::ScriptedIns ins_;
  std::optional<std::string> bus_down_;
  std::optional<std::string> aborted_;
  std::vector<Said> said_;
  std::unique_ptr<InsMachine> machine_;
};

TEST_F(InsMachineTest, StatesInTheOperatorsWords) {
  ins_.node = rig::ins::NodeState::pre_operational;
  EXPECT_EQ(machine().state().word, "pre-operational");
  EXPECT_NE(machine().state().detail.find("rigctl ins start"), std::string::npos);
  ins_.node = rig::ins::NodeState::operational;
  EXPECT_EQ(machine().state().word, "not streaming");
  auto s = aligned_sample();
  s.status = 0;
  ins_.sample = s;
  EXPECT_EQ(machine().state().word, "not aligned");
  ins_.sample = aligned_sample();
  EXPECT_TRUE(machine().state().ready);
  EXPECT_EQ(machine().state().word, "ready");
  ins_.sample->time -= 2s;
  EXPECT_EQ(machine().state().word, "not streaming");
  EXPECT_NE(machine().state().detail.find("s old"), std::string::npos);

  bus_down_ = "";
  EXPECT_EQ(machine().state().word, "silent");
  EXPECT_NE(machine().state().detail.find("can0 is not open (not yet): check that can0 is up"),
            std::string::npos);
  bus_down_ = "connection refused";
  EXPECT_NE(machine().state().detail.find("(connection refused)"), std::string::npos);
}

TEST_F(InsMachineTest, TheRelayKnownOffSaysOffAndRefusesAStart) {
  machine().relay_read({.on = false});
  EXPECT_EQ(machine().state().word, "off");
  EXPECT_EQ(machine().power_json()["on"], false);
  auto r = run([&](auto done) { machine().start(true, procedure::Seconds(1), done); });
  ASSERT_TRUE(r && !*r);
  EXPECT_NE(r->error().message().find("rigctl power on"), std::string::npos);
  EXPECT_TRUE(ins_.nmt_sent.empty());
  // Unreachable: what the relay said no longer counts.
  machine().relay_unreachable();
  ins_.node = rig::ins::NodeState::lost;
  EXPECT_EQ(machine().state().word, "silent");
  EXPECT_NE(machine().state().detail.find("power relay is not reachable"), std::string::npos);
  EXPECT_EQ(machine().power_json()["state"], "inactive");
  EXPECT_FALSE(machine().power_json().contains("on"));
}

TEST_F(InsMachineTest, JustSwitchedOnIsBootingUntilItsBootUp) {
  ins_.node = rig::ins::NodeState::lost;
  machine().switched(true, {.on = true});
  ASSERT_EQ(said_.size(), 1u);
  EXPECT_EQ(said_[0].kind, "power");
  EXPECT_EQ(said_[0].message, "INS power on");
  EXPECT_EQ(machine().state().word, "booting");
  machine().on_event({rig::ins::InsEvent::Kind::boot_up, "boot-up"});
  EXPECT_EQ(machine().boot_ups(), 1u);
  EXPECT_EQ(machine().state().word, "silent");  // booted, and still no heartbeat
}

TEST_F(InsMachineTest, AHeartbeatLossIsExpectedOnlyAfterAPowerOff) {
  machine().on_event({rig::ins::InsEvent::Kind::heartbeat_lost, "no heartbeat for 3 s"});
  ASSERT_EQ(said_.size(), 1u);
  EXPECT_EQ(said_[0].severity, Severity::warn);
  machine().switched(false, {.on = false});
  machine().on_event({rig::ins::InsEvent::Kind::heartbeat_lost, "no heartbeat for 3 s"});
  ASSERT_EQ(said_.size(), 3u);
  EXPECT_EQ(said_[2].severity, Severity::info);
  EXPECT_NE(said_[2].message.find("(expected)"), std::string::npos);
  machine().on_event({rig::ins::InsEvent::Kind::sample_dropped, "dropped"});
  EXPECT_EQ(said_.size(), 3u);  // counted, not said
}

TEST_F(InsMachineTest, WaitStartsAPreOperationalInsAndAnswersOnceAligned) {
  ins_.node = rig::ins::NodeState::pre_operational;
  std::optional<rig::Result<void>> out;
  machine().wait(procedure::InsCondition::aligned, procedure::Seconds(5),
                 [&](rig::Result<void> r) { out = r; });
  io_.run_for(100ms);
  ASSERT_EQ(ins_.nmt_sent.size(), 1u);  // once a second at most
  EXPECT_EQ(ins_.nmt_sent[0], rig::ins::NmtCommand::start);
  ins_.node = rig::ins::NodeState::operational;
  io_.run_for(100ms);
  EXPECT_FALSE(out);  // operational, not aligned yet
  ins_.sample = aligned_sample();
  for (int i = 0; i < 20 && !out; ++i)
    io_.run_for(20ms);
  ASSERT_TRUE(out);
  EXPECT_TRUE(*out);
}

TEST_F(InsMachineTest, WaitEndsWithTheAbortOrTheTimeoutSayingTheNodeState) {
  ins_.node = rig::ins::NodeState::lost;
  auto timed_out = run([&](auto done) {
    machine().wait(procedure::InsCondition::booted, procedure::Seconds(0.2), done);
  });
  ASSERT_TRUE(timed_out && !*timed_out);
  EXPECT_EQ(timed_out->error().code(), rig::Errc::timeout);
  EXPECT_NE(timed_out->error().message().find("not booted within 0 s (node state"),
            std::string::npos);
  aborted_ = "operator abort";
  auto aborted = run([&](auto done) {
    machine().wait(procedure::InsCondition::booted, procedure::Seconds(5), done);
  });
  ASSERT_TRUE(aborted && !*aborted);
  EXPECT_EQ(aborted->error().code(), rig::Errc::aborted);
  EXPECT_EQ(aborted->error().message(), "operator abort");
}

TEST_F(InsMachineTest, StopAnswersOnceThePreOperationalHeartbeatCame) {
  std::optional<rig::Result<void>> out;
  machine().stop([&](rig::Result<void> r) { out = r; });
  ASSERT_EQ(ins_.nmt_sent.size(), 1u);
  EXPECT_EQ(ins_.nmt_sent[0], rig::ins::NmtCommand::pre_operational);
  io_.run_for(60ms);
  EXPECT_FALSE(out);
  ins_.node = rig::ins::NodeState::pre_operational;
  for (int i = 0; i < 10 && !out; ++i)
    io_.run_for(20ms);
  ASSERT_TRUE(out);
  EXPECT_TRUE(*out);
}

TEST_F(InsMachineTest, WaitBootAnswersAtTheNextBootUpOrTimesOut) {
  const auto before = machine().boot_ups();
  std::optional<rig::Result<void>> out;
  machine().wait_boot(before, procedure::Seconds(5), [&](rig::Result<void> r) { out = r; });
  io_.run_for(50ms);
  EXPECT_FALSE(out);
  machine().on_event({rig::ins::InsEvent::Kind::boot_up, "boot-up"});
  for (int i = 0; i < 10 && !out; ++i)
    io_.run_for(20ms);
  ASSERT_TRUE(out);
  EXPECT_TRUE(*out);
  auto late = run(
      [&](auto done) { machine().wait_boot(machine().boot_ups(), procedure::Seconds(0.1), done); });
  ASSERT_TRUE(late && !*late);
  EXPECT_NE(late->error().message().find("no boot-up from the INS within"), std::string::npos);
}

}  // namespace
