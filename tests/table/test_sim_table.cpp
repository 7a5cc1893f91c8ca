// The simulated controller's physics and rules, on a manual clock (no sleeps).
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include "rig/base/yaml_input.hpp"
#include "rig/math/attitude.hpp"
#include "sim/table/sim_relay.hpp"
#include "sim/table/sim_table.hpp"

using namespace std::chrono_literals;
using rig::sim::CommandBlock;
using rig::sim::ManualClock;
using rig::sim::SimTable;
using rig::table::AxisState;
using rig::table::FaultCode;
using rig::table::RejectCode;

namespace {

rig::sim::SimTableConfig config() {
  rig::sim::SimTableConfig c;
  c.settle_time = 20ms;
  return c;
}

CommandBlock position(double target, double speed = 30, double accel = 60) {
  return {.mode = 1, .target_deg = target, .rate_dps = speed, .accel_dps2 = accel};
}
CommandBlock rate(double r, double accel = 100) {
  return {.mode = 2, .target_deg = 0, .rate_dps = r, .accel_dps2 = accel};
}

class SimTableTest : public ::testing::Test {
 protected:
  ManualClock clock;
  SimTable table{config(), clock};
  void run(std::chrono::milliseconds d, std::chrono::milliseconds step = 10ms) {
    for (auto t = 0ms; t < d; t += step) {
      clock.advance(step);
      table.snapshot();
    }
  }
};

}  // namespace

TEST_F(SimTableTest, TrapezoidalMoveSettlesInPosition) {
  table.write_drives_enable(true);
  ASSERT_EQ(table.write_command(0, position(90), 1), RejectCode::accepted);
  double peak = 0;
  for (int i = 0; i < 350; ++i) {
    clock.advance(10ms);
    const auto s = table.snapshot();
    peak = std::max(peak, std::abs(s.axes[0].rate_dps));
    if (i == 100) {
      EXPECT_EQ(s.axes[0].state, AxisState::moving);
    }
  }
  EXPECT_NEAR(peak, 30.0, 1e-6);
  run(300ms);  // 90/30 + 30/60 = 3.5 s of motion, then the settle time
  const auto s = table.snapshot();
  EXPECT_EQ(s.axes[0].state, AxisState::in_position);
  EXPECT_NEAR(s.axes[0].position_deg, 90.0, 1e-3);
  EXPECT_EQ(s.axes[0].rate_dps, 0.0);
  EXPECT_EQ(s.axes[0].ack_seq, 1);
  EXPECT_TRUE(s.all_stopped);
}

TEST_F(SimTableTest, UnlimitedAxisTakesTheShortestWayAcross180) {
  auto c = config();
  c.initial_position_deg = {170, 0, 0};
  SimTable t(c, clock);
  t.write_drives_enable(true);
  ASSERT_EQ(t.write_command(0, position(-170, 10, 20), 1), RejectCode::accepted);
  clock.advance(500ms);
  EXPECT_GT(t.snapshot().axes[0].rate_dps, 0);
  for (int i = 0; i < 40; ++i)
    clock.advance(100ms), t.snapshot();
  const auto s = t.snapshot();
  EXPECT_EQ(s.axes[0].state, AxisState::in_position);
  EXPECT_NEAR(s.axes[0].position_deg, -170.0, 1e-3);
}

TEST_F(SimTableTest, RateModeWrapsAndStopCoilStopsAtMaxDeceleration) {
  table.write_drives_enable(true);
  ASSERT_EQ(table.write_command(2, rate(100, 100), 1), RejectCode::accepted);
  run(3000ms);
  auto s = table.snapshot();
  EXPECT_EQ(s.axes[2].state, AxisState::rate);
  EXPECT_NEAR(s.axes[2].rate_dps, 100.0, 1e-9);
  EXPECT_GT(s.axes[2].position_deg, -180.0);
  EXPECT_LE(s.axes[2].position_deg, 180.0);
  const auto stop_time = clock.now();
  table.write_stop();
  EXPECT_EQ(table.stop_began(), stop_time);
  run(490ms);  // 100 deg/s at 200 deg/s^2 stops in 0.5 s
  EXPECT_FALSE(table.all_stopped());
  run(20ms);
  s = table.snapshot();
  EXPECT_TRUE(s.all_stopped);
  EXPECT_EQ(s.axes[2].state, AxisState::holding);
  EXPECT_EQ(s.stop_reason, "stop coil");
}

TEST_F(SimTableTest, EveryRejectCode) {
  EXPECT_EQ(table.write_command(0, position(10), 1), RejectCode::drives_disabled);
  EXPECT_EQ(table.snapshot().axes[0].ack_seq, 1);
  EXPECT_EQ(table.snapshot().axes[0].reject, RejectCode::drives_disabled);
  table.write_drives_enable(true);
  EXPECT_EQ(table.write_command(0, {.mode = 3}, 2), RejectCode::bad_mode);
  EXPECT_EQ(table.write_command(1, position(120), 3), RejectCode::target_outside_travel);
  EXPECT_EQ(table.write_command(1, position(10, 500), 4), RejectCode::rate_or_accel_over_limit);
  EXPECT_EQ(table.write_command(0, position(10, 10, 0), 5), RejectCode::rate_or_accel_over_limit);
  EXPECT_EQ(table.write_command(0, rate(400), 6), RejectCode::rate_or_accel_over_limit);
  table.set_remote(false);
  EXPECT_EQ(table.write_command(0, position(10), 7), RejectCode::not_remote);
  table.set_remote(true);
  table.set_interlock_closed(false);
  EXPECT_EQ(table.write_command(0, position(10), 8), RejectCode::interlock_open);
  EXPECT_EQ(table.snapshot().axes[0].fault, FaultCode::none);  // opened while standing still
  table.set_interlock_closed(true);
  table.latch_fault(0, FaultCode::drive_fault);
  EXPECT_EQ(table.write_command(0, position(10), 9), RejectCode::faulted);
  EXPECT_EQ(table.write_command(0, {.mode = 0}, 10), RejectCode::accepted);  // hold is fine
  table.write_fault_reset();
  EXPECT_EQ(table.write_command(0, position(10), 11), RejectCode::accepted);
}

TEST_F(SimTableTest, HeartbeatRecordKeepsTheWorstGapTheOpenOneIncluded) {
  EXPECT_EQ(table.heartbeat_record().writes, 0u);
  EXPECT_EQ(table.heartbeat_record().worst_gap, 0ms);
  table.write_heartbeat(1);
  clock.advance(200ms);
  table.write_heartbeat(2);
  clock.advance(350ms);
  table.write_heartbeat(3);
  clock.advance(100ms);
  auto r = table.heartbeat_record(true);
  EXPECT_EQ(r.writes, 3u);
  EXPECT_EQ(r.worst_gap, 350ms);
  EXPECT_EQ(r.since, 650ms);
  // A new record; the gap across the reset counts from the last write before it.
  clock.advance(150ms);
  table.write_heartbeat(4);
  r = table.heartbeat_record();
  EXPECT_EQ(r.writes, 1u);
  EXPECT_EQ(r.worst_gap, 250ms);
  // A heartbeat that stopped shows at once, before any next write.
  clock.advance(2s);
  EXPECT_EQ(table.heartbeat_record().worst_gap, 2s);
}

TEST_F(SimTableTest, WatchdogExpiryStopsEveryAxisAndLatchesFault5) {
  table.write_watchdog_ms(100);
  table.write_drives_enable(true);
  table.write_heartbeat(1);
  ASSERT_EQ(table.write_command(0, rate(50), 1), RejectCode::accepted);
  for (std::uint16_t hb = 2; hb < 10; ++hb) {
    clock.advance(80ms);
    table.write_heartbeat(hb);
  }
  EXPECT_FALSE(table.snapshot().fault);
  const auto last_kick = clock.now();
  clock.advance(150ms);
  const auto s = table.snapshot();
  for (int k = 0; k < 3; ++k)
    EXPECT_EQ(s.axes[std::size_t(k)].fault, FaultCode::watchdog_expired);
  EXPECT_TRUE(s.drives_enabled);
  EXPECT_EQ(s.stop_reason, "watchdog expired");
  EXPECT_EQ(s.stop_began, last_kick + 100ms);
  run(500ms);
  EXPECT_TRUE(table.all_stopped());
  table.write_fault_reset();
  EXPECT_FALSE(table.snapshot().fault);
}

TEST_F(SimTableTest, InterlockOpenedWhileMovingAndEstop) {
  table.write_drives_enable(true);
  ASSERT_EQ(table.write_command(0, rate(50), 1), RejectCode::accepted);
  run(200ms);
  table.set_interlock_closed(false);
  auto s = table.snapshot();
  EXPECT_EQ(s.axes[0].fault, FaultCode::interlock_opened);
  EXPECT_EQ(s.stop_reason, "interlock opened");
  table.write_fault_reset();
  EXPECT_TRUE(table.snapshot().fault);  // door still open
  table.set_interlock_closed(true);
  table.write_fault_reset();
  EXPECT_FALSE(table.snapshot().fault);

  table.set_estop_pressed(true);
  s = table.snapshot();
  EXPECT_FALSE(s.drives_enabled);
  EXPECT_FALSE(s.estop_ok);
  EXPECT_EQ(s.axes[2].fault, FaultCode::estop);
  table.write_drives_enable(true);
  EXPECT_FALSE(table.snapshot().drives_enabled);
  table.write_fault_reset();
  EXPECT_TRUE(table.snapshot().fault);
  table.set_estop_pressed(false);
  table.write_fault_reset();
  table.write_drives_enable(true);
  s = table.snapshot();
  EXPECT_FALSE(s.fault);
  EXPECT_TRUE(s.drives_enabled);
}

TEST_F(SimTableTest, LocalModeIgnoresEnableAndResetButHonoursStop) {
  table.set_remote(false);
  table.write_drives_enable(true);
  EXPECT_FALSE(table.snapshot().drives_enabled);
  table.set_remote(true);
  table.write_drives_enable(true);
  ASSERT_EQ(table.write_command(0, rate(50), 1), RejectCode::accepted);
  run(100ms);
  table.set_remote(false);
  table.write_stop();
  run(500ms);
  EXPECT_TRUE(table.all_stopped());
}

TEST_F(SimTableTest, LimitedAxisInRateModeStopsBeforeItsTravelLimit) {
  table.write_drives_enable(true);
  ASSERT_EQ(table.write_command(1, rate(50), 1), RejectCode::accepted);
  run(4000ms);
  const auto s = table.snapshot();
  EXPECT_EQ(s.axes[1].fault, FaultCode::travel_limit);
  EXPECT_LE(s.axes[1].position_deg, 95.0);
  EXPECT_TRUE(s.all_stopped);
}

TEST_F(SimTableTest, TrueAttitudeCarriesTheGeometryErrors) {
  auto c = config();
  c.geometry.base_azimuth_deg = 10;
  c.initial_position_deg = {0, 0, 20};
  SimTable t(c, clock);
  const auto e = rig::math::euler_from_quaternion(t.true_housing_attitude());
  EXPECT_NEAR(e.heading_deg, 30.0, 1e-9);
  EXPECT_FALSE(t.housing_moving());

  t.write_drives_enable(true);
  ASSERT_EQ(t.write_command(0, rate(10, 100), 1), RejectCode::accepted);
  clock.advance(1000ms);
  EXPECT_TRUE(t.housing_moving());
  const Eigen::Vector3d w = t.true_housing_rate();
  EXPECT_NEAR(w.x(), rig::math::deg_to_rad(10), 1e-6);
  EXPECT_NEAR(w.y(), 0, 1e-6);
  EXPECT_NEAR(w.z(), 0, 1e-6);
  EXPECT_EQ(t.geometry().base_azimuth_deg, 10);
}

TEST(SimTableConfig, LoadsEveryKeyAndRejectsUnknownOnesWithTheLine) {
  const char* text = R"(table:
  axes: 2
  word_order: cdab
  watchdog_ms: 500
  in_position_window_deg: 0.002
  settle_time_ms: 30
  remote: false
  initial_position_deg: {inner: 5, outer: -7}
  limits:
    inner: {unlimited: false, min_deg: -45, max_deg: 45, max_rate_dps: 20, max_accel_dps2: 10}
  geometry:
    base_azimuth_deg: 0.02
    encoder_offset_deg: {inner: 0.01}
    fixture_error_deg: {roll: 0.1, pitch: -0.2, heading: 0.3}
)";
  auto c = rig::sim::load_sim_table_config(rig::yamlcfg::parse(text, "sim.yaml").value()["table"],
                                           "sim.yaml");
  ASSERT_TRUE(c) << c.error().message();
  EXPECT_EQ(c->axes, 2);
  EXPECT_EQ(c->geometry.axes, 2);
  EXPECT_EQ(c->word_order, rig::modbus::WordOrder::cdab);
  EXPECT_EQ(c->watchdog_ms, 500);
  EXPECT_FALSE(c->remote);
  EXPECT_FALSE(c->limits[0].unlimited);
  EXPECT_EQ(c->limits[0].max_deg, 45);
  EXPECT_EQ(c->initial_position_deg[2], -7);
  EXPECT_EQ(c->geometry.encoder_offset_deg.inner_deg, 0.01);
  EXPECT_EQ(c->geometry.fixture_error.heading_deg, 0.3);

  auto bad = rig::sim::load_sim_table_config(
      rig::yamlcfg::parse("table:\n  axes: 3\n  geometry:\n    base_azimut_deg: 1\n", "sim.yaml")
          .value()["table"],
      "sim.yaml");
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message().find("sim.yaml:4"), std::string::npos) << bad.error().message();
  EXPECT_NE(bad.error().message().find("base_azimut_deg"), std::string::npos);
  auto type = rig::sim::load_sim_table_config(
      rig::yamlcfg::parse("axes: three\n", "sim.yaml").value(), "sim.yaml");
  ASSERT_FALSE(type);
  EXPECT_NE(type.error().message().find("sim.yaml:1"), std::string::npos);
}

TEST(SimRelay, InrushThenSteadyCurrentAndPowerGoodAfterTheDelay) {
  ManualClock clock;
  rig::sim::SimRelay relay({}, clock);
  EXPECT_EQ(relay.load_current_ma(), 0);
  EXPECT_FALSE(relay.ins_powered());
  relay.write_coil(true);
  EXPECT_EQ(relay.load_current_ma(), 1200);
  EXPECT_FALSE(relay.power_good());
  clock.advance(60ms);
  EXPECT_EQ(relay.load_current_ma(), 350);
  clock.advance(50ms);
  EXPECT_TRUE(relay.power_good());
  EXPECT_TRUE(relay.ins_powered());
  relay.set_supply_fault(true);
  EXPECT_FALSE(relay.power_good());
  EXPECT_EQ(relay.load_current_ma(), 0);
  relay.set_supply_fault(false);
  relay.write_coil(false);
  EXPECT_EQ(relay.load_current_ma(), 0);
  auto cfg = rig::sim::load_sim_relay_config(
      rig::yamlcfg::parse("steady_ma: 400\nbogus: 1\n", "sim.yaml").value(), "sim.yaml");
  ASSERT_FALSE(cfg);
  EXPECT_NE(cfg.error().message().find("sim.yaml:2"), std::string::npos);
}
