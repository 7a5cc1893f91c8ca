// The safety supervisor against the real simulated table over Modbus (ModbusRateTable ->
// ModbusSimServer -> SimTable): limits, interlock, e-stop, remote and faults refuse motion with
// the reason; faults during a move stop it; the watchdog is armed and fed. The test's thread is
// the daemon's loop: while it does not run the io_context, the loop is stalled, and the
// supervisor's own thread must keep the heartbeat, finish the move, and stop the table once the
// stall outlasts loop_stall while it moves. Without a table (table: none) the supervisor starts
// in its "no table" state: every table command refused with what to do, stops still recorded.
#include <gtest/gtest.h>

#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/io_context.hpp>
#include <future>
#include <thread>

#include "drivers/table/modbus_rate_table.hpp"
#include "drivers/table/table_profile.hpp"
#include "rig/daemon/supervisor.hpp"
#include "sim/table/modbus_sim_server.hpp"
#include "sim/table/sim_table.hpp"

namespace {

using namespace std::chrono;
using rig::Errc;
using rig::daemon::LimitsConfig;
using rig::daemon::Supervisor;
using rig::table::Axis;

class SupervisorTest : public ::testing::Test {
 protected:
  void SetUp() override {
    Supervisor::Options o;
    o.watchdog = milliseconds(500);
    o.heartbeat = milliseconds(100);
    o.poll = poll_;
    o.loop_stall = loop_stall_;
    if (!with_table_) {
      sup_ = std::make_unique<Supervisor>(io_.get_executor(), nullptr, o);
      ASSERT_TRUE(wait([&](auto done) { sup_->start(done); }).ok());
      return;
    }
    server_ = std::make_unique<rig::sim::ModbusSimServer>(
        rig::sim::SimServerConfig{.link = rig::modbus::TcpLink{"127.0.0.1", 0}}, table_, nullptr);
    ASSERT_TRUE(server_->start().ok());
    auto profile =
        rig::table::TableProfile::load(RIG_SOURCE_DIR "/config/tables/generic-3axis.yaml");
    ASSERT_TRUE(profile.ok()) << profile.error().message();
    rig::modbus::ModbusEndpoint ep;
    ep.name = "table";
    ep.link = rig::modbus::TcpLink{"127.0.0.1", server_->port()};
    limits_.axes[1].min_deg = -95;
    limits_.axes[1].max_deg = 95;
    limits_.axes[0].max_rate_dps = 40;
    o.limits = limits_;
    sup_ = std::make_unique<Supervisor>(
        io_.get_executor(), std::make_unique<rig::table::ModbusRateTable>(*profile, ep), o);
    ASSERT_TRUE(wait([&](auto done) { sup_->start(done); }).ok());
  }
  void TearDown() override {
    sup_.reset();
    if (server_) server_->stop();
  }

  // Runs the loop until `start(done)` completed, within 30 s.
  template <class F>
  rig::Result<void> wait(F start, seconds timeout = seconds(30)) {
    std::optional<rig::Result<void>> out;
    start([&](rig::Result<void> r) { out = std::move(r); });
    auto deadline = steady_clock::now() + timeout;
    while (!out && steady_clock::now() < deadline)
      io_.run_for(milliseconds(10));
    if (!out) return rig::Error(Errc::timeout, "no answer");
    return *out;
  }
  // Runs the loop until `cond()` or 10 s.
  template <class C>
  bool until(C cond) {
    auto deadline = steady_clock::now() + seconds(10);
    while (!cond() && steady_clock::now() < deadline)
      io_.run_for(milliseconds(10));
    return cond();
  }
  rig::Result<void> move(rig::math::AxisAngles a, double speed = 20, milliseconds w = seconds(30)) {
    return wait([&](auto done) { sup_->move_axes(a, {speed, 20}, w, done); });
  }
  std::string refusal(const rig::Result<void>& r) {
    EXPECT_FALSE(r.ok());
    if (r.ok()) return "";
    EXPECT_TRUE(r.error() == Errc::unsafe) << r.error().message();
    return r.error().message();
  }

  boost::asio::io_context io_;
  // Keeps run_for() waiting while a job is on the table's worker thread.
  boost::asio::executor_work_guard<boost::asio::io_context::executor_type> guard_ =
      boost::asio::make_work_guard(io_);
  rig::sim::SimTable table_{rig::sim::SimTableConfig{}};
  std::unique_ptr<rig::sim::ModbusSimServer> server_;
  LimitsConfig limits_;
  milliseconds poll_{50};
  milliseconds loop_stall_{10000};
  bool with_table_ = true;
  std::unique_ptr<Supervisor> sup_;
};

// A bench without a table (table: none): the supervisor is given none.
class SupervisorWithoutTableTest : public SupervisorTest {
 protected:
  void SetUp() override {
    with_table_ = false;
    SupervisorTest::SetUp();
  }
};

// The loop may stay silent for only 1 s while the table moves.
class SupervisorShortStallTest : public SupervisorTest {
 protected:
  void SetUp() override {
    loop_stall_ = milliseconds(1000);
    SupervisorTest::SetUp();
  }
};

// The status poll is too slow to matter here: only the commands' own status reads see the table.
class SupervisorSlowPollTest : public SupervisorTest {
 protected:
  void SetUp() override {
    poll_ = seconds(60);
    SupervisorTest::SetUp();
  }
};

TEST_F(SupervisorTest, ArmsTheWatchdogAndKeepsItFed) {
  EXPECT_EQ(table_.snapshot().watchdog_ms, 500);
  ASSERT_TRUE(wait([&](auto d) { sup_->enable_drives(true, d); }).ok());
  // Well past the watchdog period: no watchdog fault, because the heartbeat keeps coming.
  auto end = steady_clock::now() + milliseconds(1500);
  while (steady_clock::now() < end)
    io_.run_for(milliseconds(10));
  EXPECT_FALSE(table_.snapshot().fault);
  EXPECT_TRUE(sup_->motion_allowed()) << sup_->motion_refusal();
}

TEST_F(SupervisorTest, RefusesWithoutDrivesAndOutsideTheSoftLimits) {
  EXPECT_NE(refusal(move({0, 10, 0})).find("drives disabled"), std::string::npos);
  ASSERT_TRUE(wait([&](auto d) { sup_->enable_drives(true, d); }).ok());
  EXPECT_NE(refusal(move({0, 120, 0})).find("middle axis target 120.000 deg is outside its travel"),
            std::string::npos);
  EXPECT_NE(refusal(move({10, 0, 0}, 50)).find("over its limit 40"), std::string::npos);
  EXPECT_NE(refusal(wait([&](auto d) {
              sup_->set_rate(Axis::middle, 5, 5, d);
            })).find("rate mode is only allowed on a continuous axis"),
            std::string::npos);
  // Nothing moved: every axis was checked before any command was sent.
  for (const auto& a : table_.snapshot().axes)
    EXPECT_NEAR(a.position_deg, 0, 1e-9);
  ASSERT_TRUE(move({5, 5, 5}).ok());
  EXPECT_NEAR(table_.snapshot().axes[1].position_deg, 5, 0.01);
}

TEST_F(SupervisorTest, RefusesWithInterlockOpenEstopOrLocal) {
  ASSERT_TRUE(wait([&](auto d) { sup_->enable_drives(true, d); }).ok());
  table_.set_interlock_closed(false);
  EXPECT_NE(refusal(move({10, 0, 0})).find("interlock open"), std::string::npos);
  table_.set_interlock_closed(true);
  table_.set_remote(false);
  EXPECT_NE(refusal(move({10, 0, 0})).find("local mode"), std::string::npos);
  table_.set_remote(true);
  table_.set_estop_pressed(true);
  EXPECT_NE(refusal(move({10, 0, 0})).find("emergency stop"), std::string::npos);
}

TEST_F(SupervisorTest, FaultDuringAMoveStopsItAndRecordsWhy) {
  ASSERT_TRUE(wait([&](auto d) { sup_->enable_drives(true, d); }).ok());
  std::optional<rig::Result<void>> moved;
  sup_->move_axes({0, 0, 170}, {10, 10}, seconds(60), [&](rig::Result<void> r) { moved = r; });
  ASSERT_TRUE(
      until([&] { return table_.snapshot().axes[2].state == rig::table::AxisState::moving; }));
  table_.latch_fault(2, rig::table::FaultCode::drive_fault);
  ASSERT_TRUE(until([&] { return moved.has_value(); }));
  ASSERT_FALSE(moved->ok());
  EXPECT_TRUE(moved->error() == Errc::unsafe);
  EXPECT_NE(moved->error().message().find("drive fault"), std::string::npos)
      << moved->error().message();
  EXPECT_NE(sup_->last_stop_reason().find("drive fault"), std::string::npos);
  EXPECT_TRUE(until([&] { return table_.snapshot().all_stopped; }));
  // Latched: the next move is refused until the fault is reset; then allowed again.
  EXPECT_NE(refusal(move({0, 0, 0})).find("fault latched"), std::string::npos);
  ASSERT_TRUE(wait([&](auto d) { sup_->fault_reset(d); }).ok());
  ASSERT_TRUE(wait([&](auto d) { sup_->enable_drives(true, d); }).ok());
  EXPECT_TRUE(move({0, 0, 0}).ok());
}

// An e-stop latches every axis's fault too; the reason names the e-stop first, whatever the
// poll saw of the axes (their codes and the controller's bits are read in two transactions).
TEST_F(SupervisorTest, AnEstopDuringAMoveIsNamedBeforeTheFaultsItLatched) {
  ASSERT_TRUE(wait([&](auto d) { sup_->enable_drives(true, d); }).ok());
  std::optional<rig::Result<void>> moved;
  sup_->move_axes({0, 0, 170}, {10, 10}, seconds(60), [&](rig::Result<void> r) { moved = r; });
  ASSERT_TRUE(
      until([&] { return table_.snapshot().axes[2].state == rig::table::AxisState::moving; }));
  table_.set_estop_pressed(true);
  ASSERT_TRUE(until([&] { return moved.has_value(); }));
  ASSERT_FALSE(moved->ok());
  EXPECT_EQ(moved->error().message().rfind("emergency stop pressed", 0), 0u)
      << moved->error().message();
  EXPECT_EQ(sup_->last_stop_reason().rfind("emergency stop pressed", 0), 0u)
      << sup_->last_stop_reason();
}

TEST_F(SupervisorSlowPollTest, AFaultARefusedMoveFoundIsActedOnAtOnce) {
  ASSERT_TRUE(wait([&](auto d) { sup_->enable_drives(true, d); }).ok());
  const auto stops = sup_->stop_count();
  table_.latch_fault(0, rig::table::FaultCode::drive_fault);
  EXPECT_NE(refusal(move({10, 0, 0})).find("fault latched"), std::string::npos);
  // Before any poll: the supervisor knows, stopped the table and recorded why.
  EXPECT_NE(sup_->motion_refusal().find("fault latched"), std::string::npos)
      << sup_->motion_refusal();
  EXPECT_GT(sup_->stop_count(), stops);
  EXPECT_NE(sup_->last_stop_reason().find("inner axis: drive fault"), std::string::npos)
      << sup_->last_stop_reason();
}

TEST_F(SupervisorTest, TripStopsAMoveWithTheReason) {
  ASSERT_TRUE(wait([&](auto d) { sup_->enable_drives(true, d); }).ok());
  std::optional<rig::Result<void>> moved;
  sup_->move_axes({90, 0, 0}, {10, 10}, seconds(60), [&](rig::Result<void> r) { moved = r; });
  ASSERT_TRUE(
      until([&] { return table_.snapshot().axes[0].state == rig::table::AxisState::moving; }));
  sup_->trip("INS heartbeat lost during capture x");
  ASSERT_TRUE(until([&] { return moved.has_value(); }));
  EXPECT_NE(moved->error().message().find("INS heartbeat lost"), std::string::npos);
  EXPECT_TRUE(until([&] { return table_.snapshot().all_stopped; }));
  EXPECT_EQ(sup_->last_stop_reason(), "INS heartbeat lost during capture x");
}

TEST_F(SupervisorTest, TheHeartbeatAndAMoveGoOnWhileTheLoopIsHeld) {
  ASSERT_TRUE(wait([&](auto d) { sup_->enable_drives(true, d); }).ok());
  std::optional<rig::Result<void>> moved;
  sup_->move_axes({0, 0, 60}, {30, 30}, seconds(30), [&](rig::Result<void> r) { moved = r; });
  ASSERT_TRUE(
      until([&] { return table_.snapshot().axes[2].state == rig::table::AxisState::moving; }));
  table_.heartbeat_record(true);
  // The loop held for 4 s (the move takes 3 s): nothing of the supervisor may wait for it.
  std::this_thread::sleep_for(seconds(4));
  const auto heartbeat = table_.heartbeat_record();
  const auto s = table_.snapshot();
  EXPECT_GE(heartbeat.writes, 20u);
  EXPECT_LT(heartbeat.worst_gap, milliseconds(250))  // heartbeat 100 ms, watchdog 500 ms
      << duration_cast<milliseconds>(heartbeat.worst_gap).count() << " ms";
  EXPECT_FALSE(s.fault);
  EXPECT_NEAR(s.axes[2].position_deg, 60, 0.01);
  EXPECT_EQ(s.axes[2].state, rig::table::AxisState::in_position);
  // The move's answer waited for the loop, and it is a success.
  EXPECT_FALSE(moved.has_value());
  ASSERT_TRUE(until([&] { return moved.has_value(); }));
  EXPECT_TRUE(moved->ok()) << moved->error().message();
}

TEST_F(SupervisorShortStallTest, ALoopStalledBeyondItsLimitStopsTheMovingTableOnly) {
  ASSERT_TRUE(wait([&](auto d) { sup_->enable_drives(true, d); }).ok());
  // Idle: a stall longer than the limit stops nothing.
  const auto stops = sup_->stop_count();
  std::this_thread::sleep_for(milliseconds(2000));
  io_.run_for(milliseconds(200));
  EXPECT_EQ(sup_->stop_count(), stops);
  // Moving: the supervisor stops the table once the loop has been silent for 1 s.
  std::optional<rig::Result<void>> moved;
  sup_->move_axes({0, 0, 170}, {10, 10}, seconds(60), [&](rig::Result<void> r) { moved = r; });
  ASSERT_TRUE(
      until([&] { return table_.snapshot().axes[2].state == rig::table::AxisState::moving; }));
  const auto stalled = steady_clock::now();
  while (!table_.snapshot().all_stopped && steady_clock::now() - stalled < seconds(5))
    std::this_thread::sleep_for(milliseconds(10));  // the loop stays held meanwhile
  const auto stopped_after = steady_clock::now() - stalled;
  EXPECT_TRUE(table_.snapshot().all_stopped);
  EXPECT_EQ(table_.snapshot().stop_reason, "stop coil");
  EXPECT_GE(stopped_after, milliseconds(900));
  EXPECT_LT(stopped_after, milliseconds(2500));
  EXPECT_FALSE(table_.snapshot().fault);  // the heartbeat went on: no watchdog
  // Once the loop runs again: the move failed with the reason, and motion is allowed again.
  ASSERT_TRUE(until([&] { return moved.has_value(); }));
  ASSERT_FALSE(moved->ok());
  EXPECT_NE(moved->error().message().find("main loop has not answered"), std::string::npos)
      << moved->error().message();
  EXPECT_NE(sup_->last_stop_reason().find("table.loop_stall_ms 1000"), std::string::npos)
      << sup_->last_stop_reason();
  io_.run_for(milliseconds(300));  // a poll sees the loop answer
  EXPECT_TRUE(move({0, 0, 0}).ok());
}

TEST_F(SupervisorTest, EventsReachTheListenersOnTheLoopInOrder) {
  std::vector<std::pair<rig::daemon::SupervisorEvent::Kind, std::thread::id>> seen;
  sup_->add_event_listener([&](const rig::daemon::SupervisorEvent& e) {
    if (e.kind != rig::daemon::SupervisorEvent::Kind::status)
      seen.emplace_back(e.kind, std::this_thread::get_id());
  });
  ASSERT_TRUE(wait([&](auto d) { sup_->enable_drives(true, d); }).ok());
  std::optional<rig::Result<void>> moved;
  std::size_t events_before_answer = 0;
  sup_->move_axes({0, 0, 90}, {10, 10}, seconds(60), [&](rig::Result<void> r) {
    moved = r;
    events_before_answer = seen.size();
  });
  ASSERT_TRUE(
      until([&] { return table_.snapshot().axes[2].state == rig::table::AxisState::moving; }));
  table_.latch_fault(2, rig::table::FaultCode::drive_fault);
  ASSERT_TRUE(until([&] { return moved.has_value(); }));
  io_.run_for(milliseconds(200));
  // The fault was told before the move's answer (a run sees the safety stop first, as it did
  // when everything ran on the loop), then the stop it made; all on this thread.
  ASSERT_GE(events_before_answer, 1u);
  ASSERT_GE(seen.size(), 2u);
  EXPECT_EQ(seen[0].first, rig::daemon::SupervisorEvent::Kind::fault);
  EXPECT_EQ(seen[1].first, rig::daemon::SupervisorEvent::Kind::stop);
  for (const auto& [kind, thread] : seen)
    EXPECT_EQ(thread, std::this_thread::get_id());
}

TEST_F(SupervisorTest, LostModbusLinkIsAStopReason) {
  server_->set_no_reply(true);
  ASSERT_TRUE(until([&] { return !sup_->connected(); }));
  EXPECT_NE(sup_->last_stop_reason().find("lost the Modbus link"), std::string::npos);
  EXPECT_NE(refusal(move({1, 0, 0})).find("not connected"), std::string::npos);
  // The poll goes on: once the controller answers again the link is back.
  server_->set_no_reply(false);
  EXPECT_TRUE(until([&] { return sup_->connected(); }));
}

TEST_F(SupervisorWithoutTableTest, StartsInItsNoTableStateWithNothingToWatch) {
  EXPECT_FALSE(sup_->has_table());
  EXPECT_EQ(sup_->state(), rig::daemon::DeviceState::none);
  EXPECT_STREQ(rig::daemon::to_string(sup_->state()), "none");
  EXPECT_FALSE(sup_->connected());
  EXPECT_EQ(sup_->axis_count(), 0);
  EXPECT_FALSE(sup_->status().has_value()) << "no status is made up";
  EXPECT_FALSE(sup_->motion_allowed());
  EXPECT_NE(sup_->motion_refusal().find("this rig has no table (table: none in its "
                                        "configuration)"),
            std::string::npos)
      << sup_->motion_refusal();
  const auto ready = sup_->table_ready();
  ASSERT_FALSE(ready.ok());
  EXPECT_EQ(ready.error().message(), Supervisor::no_table().message());
}

TEST_F(SupervisorWithoutTableTest, RefusesEveryTableCommandSayingWhatToDo) {
  std::vector<std::string> events;
  sup_->add_event_listener(
      [&](const rig::daemon::SupervisorEvent& e) { events.push_back(e.message); });
  const std::string no_table = Supervisor::no_table().message();
  EXPECT_NE(no_table.find("Procedures on manual fixtures run"), std::string::npos) << no_table;
  EXPECT_EQ(refusal(wait([&](auto d) { sup_->enable_drives(true, d); })), no_table);
  EXPECT_EQ(refusal(wait([&](auto d) { sup_->enable_drives(false, d); })), no_table);
  EXPECT_EQ(refusal(move({10, 0, 0})), no_table);
  EXPECT_EQ(refusal(wait([&](auto d) { sup_->set_rate(Axis::inner, 10, 10, d); })), no_table);
  EXPECT_EQ(refusal(wait([&](auto d) { sup_->hold(std::nullopt, d); })), no_table);
  EXPECT_EQ(refusal(wait([&](auto d) { sup_->hold(Axis::outer, d); })), no_table);
  EXPECT_EQ(refusal(wait([&](auto d) { sup_->fault_reset(d); })), no_table);
  EXPECT_EQ(sup_->stop_count(), 0u) << "a refusal is not a stop";
  io_.run_for(milliseconds(50));
  EXPECT_TRUE(events.empty()) << events.front();
}

TEST_F(SupervisorWithoutTableTest, StopsAndTripsAreRecordedAndCountedForTheRun) {
  std::vector<std::pair<rig::daemon::SupervisorEvent::Kind, std::string>> events;
  sup_->add_event_listener(
      [&](const rig::daemon::SupervisorEvent& e) { events.emplace_back(e.kind, e.message); });
  // A trip (the INS lost during a capture) is what a run's safety gate reads: reason and count.
  sup_->trip("INS heartbeat lost during capture h0");
  ASSERT_TRUE(until([&] { return sup_->stop_count() == 1; }));
  EXPECT_EQ(sup_->last_stop_reason(), "INS heartbeat lost during capture h0");
  // The operator's stop and the end of a run's stop answer ok: there is nothing to stop.
  EXPECT_TRUE(wait([&](auto d) { sup_->stop("procedure.abort by alice", d); }).ok());
  EXPECT_EQ(sup_->stop_count(), 2u);
  EXPECT_EQ(sup_->last_stop_reason(), "procedure.abort by alice");
  ASSERT_TRUE(until([&] { return events.size() == 2; }));
  EXPECT_EQ(events[0].first, rig::daemon::SupervisorEvent::Kind::stop);
  EXPECT_EQ(events[0].second, "stop (no table to stop): INS heartbeat lost during capture h0");
  EXPECT_EQ(events[1].second, "stop (no table to stop): procedure.abort by alice");
  // Shutdown closes nothing and leaves the state none.
  bool closed = false;
  sup_->shutdown("SIGTERM", [&] { closed = true; });
  ASSERT_TRUE(until([&] { return closed; }));
  EXPECT_EQ(sup_->state(), rig::daemon::DeviceState::none);
  EXPECT_EQ(sup_->stop_count(), 2u) << "without a link shutdown commands no stop";
}

}  // namespace

namespace {

using rig::table::AxisState;

// Continuous rotation (a rate-transfer run): set_rate waits until the axis turns at the rate,
// the heartbeat keeps the controller's watchdog fed while it turns, and a stop (what an operator
// abort sends) ends it at once.
TEST_F(SupervisorTest, ARotationWaitsForItsRateKeepsTheWatchdogFedAndAStopEndsIt) {
  ASSERT_TRUE(wait([&](auto d) { sup_->enable_drives(true, d); }).ok());
  ASSERT_TRUE(wait([&](auto d) { sup_->set_rate(Axis::outer, 30, 60, d, seconds(10)); }).ok());
  auto outer = table_.snapshot().axes[2];
  EXPECT_EQ(outer.state, AxisState::rate);
  EXPECT_NEAR(outer.rate_dps, 30, 0.03);
  // Three watchdog periods of turning: no watchdog fault, still at the rate.
  const auto until_t = steady_clock::now() + milliseconds(1500);
  while (steady_clock::now() < until_t)
    io_.run_for(milliseconds(10));
  outer = table_.snapshot().axes[2];
  EXPECT_EQ(outer.fault, rig::table::FaultCode::none);
  EXPECT_EQ(outer.state, AxisState::rate);
  EXPECT_NEAR(outer.rate_dps, 30, 0.03);
  const auto stops = sup_->stop_count();
  ASSERT_TRUE(wait([&](auto d) { sup_->stop("operator abort", d); }).ok());
  EXPECT_GT(sup_->stop_count(), stops);
  EXPECT_EQ(sup_->last_stop_reason(), "operator abort");
  EXPECT_NE(table_.snapshot().axes[2].state, AxisState::rate);
  EXPECT_TRUE(until([&] { return table_.snapshot().all_stopped; }));
}

TEST_F(SupervisorTest, AStopDuringTheSpinUpEndsTheWaitForTheRate) {
  ASSERT_TRUE(wait([&](auto d) { sup_->enable_drives(true, d); }).ok());
  std::optional<rig::Result<void>> at;
  // 3 s to reach 30 deg/s at 10 deg/s^2.
  sup_->set_rate(
      Axis::outer, 30, 10, [&](rig::Result<void> r) { at = r; }, seconds(20));
  ASSERT_TRUE(until([&] { return table_.snapshot().axes[2].rate_dps > 2; }));
  EXPECT_FALSE(at.has_value());
  sup_->stop("operator abort", [](rig::Result<void>) {});
  ASSERT_TRUE(until([&] { return at.has_value(); }));
  ASSERT_FALSE(at->ok());
  EXPECT_TRUE(at->error() == Errc::aborted) << at->error().message();
  EXPECT_NE(at->error().message().find("operator abort"), std::string::npos);
  EXPECT_TRUE(until([&] { return table_.snapshot().all_stopped; }));
}

TEST_F(SupervisorTest, AHoldAfterARotationWaitsUntilTheAxisStands) {
  ASSERT_TRUE(wait([&](auto d) { sup_->enable_drives(true, d); }).ok());
  ASSERT_TRUE(wait([&](auto d) { sup_->set_rate(Axis::outer, -40, 60, d, seconds(10)); }).ok());
  const auto stops = sup_->stop_count();
  ASSERT_TRUE(wait([&](auto d) { sup_->hold(Axis::outer, d, seconds(10)); }).ok());
  const auto outer = table_.snapshot().axes[2];
  EXPECT_EQ(outer.state, AxisState::holding);
  EXPECT_NEAR(outer.rate_dps, 0, 1e-9);
  EXPECT_EQ(sup_->stop_count(), stops);  // a hold is no safety stop
}

TEST_F(SupervisorTest, RateModeIsRefusedOnALimitedAxisAndOverTheAxisLimit) {
  ASSERT_TRUE(wait([&](auto d) { sup_->enable_drives(true, d); }).ok());
  auto limited = wait([&](auto d) { sup_->set_rate(Axis::middle, 10, 20, d, seconds(5)); });
  EXPECT_NE(refusal(limited).find("only allowed on a continuous axis"), std::string::npos);
  auto fast = wait([&](auto d) { sup_->set_rate(Axis::inner, 50, 20, d, seconds(5)); });
  EXPECT_NE(refusal(fast).find("over its limit 40"), std::string::npos) << refusal(fast);
  EXPECT_TRUE(table_.snapshot().all_stopped);
}

}  // namespace
