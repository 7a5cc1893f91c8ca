// ModbusRateTable and ModbusRelay against the simulated controller served over loopback TCP.
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <sstream>

#include "drivers/power/modbus_relay.hpp"
#include "drivers/table/modbus_rate_table.hpp"
#include "rig/base/text_file.hpp"
#include "tests/base/special_files.hpp"
#include "tests/modbus/sim_fixture.hpp"

using namespace std::chrono_literals;
using rig::table::Axis;
using rig::table::AxisState;
using rig::table::FaultCode;
using rig::table::ModbusRateTable;
using rig::table::TableProfile;
using rig::test::SimRig;
using rig::test::source_path;
using rig::test::wait_for;

namespace {

TableProfile profile(const std::string& name = "generic-3axis") {
  auto p = TableProfile::load(source_path("config/tables/" + name + ".yaml"));
  EXPECT_TRUE(p) << p.error().message();
  return *p;
}

bool contains(const rig::Error& e, const std::string& text) {
  return e.message().find(text) != std::string::npos;
}

class RateTableTest : public ::testing::Test {
 protected:
  explicit RateTableTest(rig::sim::SimTableConfig c = SimRig::fast_table()) : rig(c) {}
  void SetUp() override {
    ASSERT_TRUE(rig.start());
    table = std::make_unique<ModbusRateTable>(profile(), rig.endpoint());
    auto r = table->connect();
    ASSERT_TRUE(r) << r.error().message();
  }
  rig::table::TableStatus status() {
    auto s = table->read_status();
    EXPECT_TRUE(s) << s.error().message();
    return s ? *s : rig::table::TableStatus{};
  }
  bool wait_state(Axis axis, AxisState state, std::chrono::milliseconds t = 5s) {
    return wait_for(
        [&] {
          auto s = table->read_status();
          return s && s->axes[std::size_t(axis)].state == state;
        },
        t);
  }
  SimRig rig;
  std::unique_ptr<ModbusRateTable> table;
};

}  // namespace

TEST(TableProfiles, ShippedProfilesLoad) {
  auto p3 = profile("generic-3axis");
  EXPECT_EQ(p3.axis_count(), 3);
  EXPECT_EQ(p3.input_span(), std::make_pair(0, 52));
  EXPECT_FALSE(p3.find(Axis::middle)->unlimited);
  auto p2 = profile("generic-2axis");
  EXPECT_EQ(p2.axis_count(), 2);
  EXPECT_EQ(p2.find(Axis::middle), nullptr);
  EXPECT_EQ(p2.input_address(*p2.find(Axis::outer), p2.input.ack_seq), 38);
  EXPECT_EQ(profile("generic-3axis-cdab").word_order, rig::modbus::WordOrder::cdab);
}

TEST(TableProfiles, ErrorsNameFileAndLine) {
  std::ifstream in(source_path("config/tables/generic-3axis.yaml"));
  std::stringstream text;
  text << in.rdbuf();
  const std::string good = text.str();
  std::string typo = good;
  typo.replace(typo.find("drives_enable: 0"), 16, "drive_enable: 0");
  const auto line = 1 + std::count(typo.begin(), typo.begin() + typo.find("drive_enable"), '\n');
  auto bad = TableProfile::parse(typo, "p.yaml");
  ASSERT_FALSE(bad);
  EXPECT_TRUE(contains(bad.error(), "p.yaml:" + std::to_string(line) + ":"))
      << bad.error().message();
  EXPECT_TRUE(contains(bad.error(), "unknown key 'drive_enable'"));
  std::string gap = good;
  gap.erase(gap.find("  fault_reset: 2\n"), 16);
  auto missing = TableProfile::parse(gap, "p.yaml");
  ASSERT_FALSE(missing);
  EXPECT_TRUE(contains(missing.error(), "missing key 'fault_reset'")) << missing.error().message();
  std::string order = good;
  order.replace(order.find("word_order: abcd"), 16, "word_order: abdc");
  EXPECT_FALSE(TableProfile::parse(order, "p.yaml"));
  // A stray ':' after a flow mapping makes the mapping a key (found by fuzz_table).
  std::string stray = good;
  const auto axis_entry = stray.find("max_accel_dps2: 200}") + 20;
  stray.insert(axis_entry, ":");
  auto keyed = TableProfile::parse(stray, "p.yaml");
  ASSERT_FALSE(keyed);
  EXPECT_TRUE(contains(keyed.error(), "a key must be a plain name, not a mapping"))
      << keyed.error().message();
  auto none = TableProfile::load("/nonexistent/table.yaml");
  ASSERT_FALSE(none);
  EXPECT_TRUE(none.error() == rig::Errc::not_found);
}

// Hostile profiles, the family: a duplicate key anywhere, an anchor, the merge key; and a path
// that is not a regular file (the probe's `table: {profile: /dev/zero}` ended in bad_alloc).
TEST(TableProfiles, DuplicateKeysAnchorsAndSpecialFilesAreRefused) {
  const std::string good = *rig::read_text_file(source_path("config/tables/generic-3axis.yaml"),
                                                rig::file_kind::table_profile);
  auto line_of = [](const std::string& text, std::size_t at) {
    return std::to_string(1 + std::count(text.begin(), text.begin() + at, '\n'));
  };
  std::string dup = good;
  const auto stop = dup.find("  stop: 1\n");
  ASSERT_NE(stop, std::string::npos);
  dup.insert(stop, "  stop: 7\n");
  auto twice = TableProfile::parse(dup, "p.yaml");
  ASSERT_FALSE(twice);
  EXPECT_TRUE(contains(twice.error(), "p.yaml:" + line_of(dup, stop + 10) +
                                          ": duplicate key 'stop' (first at line " +
                                          line_of(dup, stop) + ")"))
      << twice.error().message();
  EXPECT_TRUE(contains(TableProfile::parse(good + "profile_version: 9\n", "p.yaml").error(),
                       "duplicate key 'profile_version'"));
  std::string anchored = good;
  anchored.replace(anchored.find("coils:"), 6, "coils: &c");
  EXPECT_TRUE(contains(TableProfile::parse(anchored, "p.yaml").error(), "anchors and aliases"));

  namespace fs = std::filesystem;
  const auto dir =
      fs::temp_directory_path() / ("rig-profile-special-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  rig::test::SpecialFiles special(dir, rig::file_kind::table_profile.max_bytes + 1);
  for (const auto& c : special.cases()) {
    auto p = TableProfile::load(c.path.string());
    ASSERT_FALSE(p) << c.name;
    EXPECT_TRUE(contains(p.error(), "table profile '" + c.path.string() + "'"))
        << p.error().message();
    EXPECT_TRUE(contains(p.error(), c.says)) << c.name << ": " << p.error().message();
  }
  fs::remove_all(dir);
}

TEST_F(RateTableTest, StatusMoveRateHoldStop) {
  auto s = status();
  ASSERT_EQ(s.axes.size(), 3u);
  EXPECT_EQ(s.axes[2].axis, Axis::outer);
  EXPECT_EQ(s.profile_version, 0x0100);
  EXPECT_TRUE(s.interlock_closed && s.estop_ok && s.remote);
  EXPECT_FALSE(s.drives_enabled);

  ASSERT_TRUE(table->enable_drives(true));
  auto moved = table->move_to(Axis::inner, 10, {.speed_dps = 100, .accel_dps2 = 200});
  ASSERT_TRUE(moved) << moved.error().message();
  ASSERT_TRUE(wait_state(Axis::inner, AxisState::in_position));
  EXPECT_NEAR(status().axes[0].position_deg, 10.0, 1e-3);

  ASSERT_TRUE(table->set_rate(Axis::outer, 50, 200));
  EXPECT_TRUE(wait_for([&] { return std::abs(status().axes[2].rate_dps - 50) < 1e-3; }));
  EXPECT_EQ(status().axes[2].state, AxisState::rate);
  ASSERT_TRUE(table->hold(Axis::outer));
  EXPECT_TRUE(wait_state(Axis::outer, AxisState::holding));

  ASSERT_TRUE(table->set_rate(Axis::outer, -80, 200));
  ASSERT_TRUE(table->stop());
  EXPECT_TRUE(wait_for([&] { return rig.table.all_stopped(); }));
  EXPECT_EQ(rig.table.snapshot().stop_reason, "stop coil");

  ASSERT_TRUE(table->enable_drives(false));
  EXPECT_EQ(status().axes[0].state, AxisState::disabled);
}

TEST_F(RateTableTest, CommandIsOneBlockWriteWithANewSeqAndWaitsForItsAck) {
  std::vector<rig::modbus::Transaction> log;
  table->set_transaction_observer([&](const rig::modbus::Transaction& t) { log.push_back(t); });
  ASSERT_TRUE(table->enable_drives(true));
  const auto seq_before = status().axes[1].ack_seq;
  log.clear();
  ASSERT_TRUE(table->move_to(Axis::middle, 5, {.speed_dps = 50, .accel_dps2 = 100}));
  ASSERT_EQ(log.size(), 2u);  // the block write, the ack read
  const auto& w = log[0];
  EXPECT_EQ(w.function, 16);
  EXPECT_EQ(w.address, 116);
  EXPECT_EQ(w.count, 8);
  EXPECT_EQ(w.values[0], 1);
  EXPECT_EQ(w.values[7], std::uint16_t(seq_before + 1));
  EXPECT_EQ(log[1].function, 4);
  EXPECT_EQ(log[1].address, 22);
  EXPECT_EQ(rig.table.snapshot().axes[1].ack_seq, std::uint16_t(seq_before + 1));
  ASSERT_TRUE(table->move_to(Axis::middle, -5, {.speed_dps = 50, .accel_dps2 = 100}));
  EXPECT_EQ(rig.table.snapshot().axes[1].ack_seq, std::uint16_t(seq_before + 2));
}

TEST_F(RateTableTest, RejectCodesComeBackAsWords) {
  auto r = table->move_to(Axis::inner, 10, {});
  ASSERT_FALSE(r);
  EXPECT_TRUE(r.error() == rig::Errc::rejected);
  EXPECT_TRUE(contains(r.error(), "drives disabled (reject code 4): enable the drives first"))
      << r.error().message();
  EXPECT_TRUE(contains(r.error(), "table at 127.0.0.1:"));

  ASSERT_TRUE(table->enable_drives(true));
  rig.table.set_remote(false);
  r = table->move_to(Axis::inner, 10, {});
  ASSERT_FALSE(r);
  EXPECT_TRUE(contains(r.error(), "not remote (reject code 5)")) << r.error().message();
  rig.table.set_remote(true);

  rig.table.set_interlock_closed(false);
  r = table->set_rate(Axis::inner, 10, 10);
  ASSERT_FALSE(r);
  EXPECT_TRUE(contains(r.error(), "interlock open (reject code 7): close the enclosure door"));
  rig.table.set_interlock_closed(true);

  rig.table.latch_fault(0, FaultCode::drive_fault);
  r = table->move_to(Axis::inner, 10, {});
  ASSERT_FALSE(r);
  EXPECT_TRUE(contains(r.error(), "faulted (reject code 6)")) << r.error().message();
  EXPECT_TRUE(contains(r.error(), "latched: inner: drive fault (fault 4)"));
  ASSERT_TRUE(table->reset_faults());
  EXPECT_TRUE(table->move_to(Axis::inner, 10, {}));

  // The driver checks the profile's limits before sending anything.
  r = table->move_to(Axis::middle, 120, {});
  ASSERT_FALSE(r);
  EXPECT_TRUE(r.error() == rig::Errc::out_of_range);
  EXPECT_TRUE(contains(r.error(), "outside the middle axis travel -95.000..95.000 deg"));
  r = table->set_rate(Axis::outer, 1000, 10);
  EXPECT_TRUE(!r && r.error() == rig::Errc::out_of_range);
}

class TighterSimTest : public RateTableTest {
 protected:
  static rig::sim::SimTableConfig tight() {
    auto c = SimRig::fast_table();
    c.limits[1] = {false, -10, 10, 5, 5};  // tighter than the profile's middle axis
    return c;
  }
  TighterSimTest() : RateTableTest(tight()) {}
};

TEST_F(TighterSimTest, ControllerLimitsRejectWithCodes2And3) {
  ASSERT_TRUE(table->enable_drives(true));
  auto r = table->move_to(Axis::middle, 50, {.speed_dps = 5, .accel_dps2 = 5});
  ASSERT_FALSE(r);
  EXPECT_TRUE(contains(r.error(), "target outside travel (reject code 2)")) << r.error().message();
  r = table->move_to(Axis::middle, 5, {.speed_dps = 50, .accel_dps2 = 5});
  ASSERT_FALSE(r);
  EXPECT_TRUE(contains(r.error(), "rate or accel over limit (reject code 3)"))
      << r.error().message();
}

TEST(RateTableAxes, ThreeAxisProfileOnATwoAxisControllerGetsBadMode) {
  auto c = SimRig::fast_table();
  c.axes = 2;
  SimRig rig(c);
  ASSERT_TRUE(rig.start());
  ModbusRateTable t3(profile("generic-3axis"), rig.endpoint());
  ASSERT_TRUE(t3.connect());
  ASSERT_TRUE(t3.enable_drives(true));
  auto r = t3.move_to(Axis::middle, 5, {});
  ASSERT_FALSE(r);
  EXPECT_TRUE(contains(r.error(), "bad mode (reject code 1)")) << r.error().message();

  ModbusRateTable t2(profile("generic-2axis"), rig.endpoint());
  auto c2 = t2.connect();
  ASSERT_TRUE(c2) << c2.error().message();
  EXPECT_EQ(t2.axis_count(), 2);
  auto missing = t2.move_to(Axis::middle, 5, {});
  ASSERT_FALSE(missing);
  EXPECT_TRUE(missing.error() == rig::Errc::invalid_argument);
  EXPECT_TRUE(contains(missing.error(), "the generic-2axis table has no middle axis"));
  ASSERT_TRUE(t2.move_to(Axis::outer, -20, {.speed_dps = 100, .accel_dps2 = 200}));
  EXPECT_TRUE(wait_for([&] {
    auto s = t2.read_status();
    return s && s->axes.size() == 2 && s->axes[1].axis == Axis::outer &&
           s->axes[1].state == AxisState::in_position;
  })) << "outer: "
      << rig::table::describe(t2.read_status()->axes[1].state) << " at "
      << t2.read_status()->axes[1].position_deg;
  EXPECT_NEAR(t2.read_status()->axes[1].position_deg, -20, 1e-3);
}

TEST(RateTableWordOrder, CdabProfileAgainstACdabController) {
  auto c = SimRig::fast_table();
  c.word_order = rig::modbus::WordOrder::cdab;
  c.initial_position_deg = {33.25, 0, 0};
  SimRig rig(c);
  ASSERT_TRUE(rig.start());
  ModbusRateTable t(profile("generic-3axis-cdab"), rig.endpoint());
  ASSERT_TRUE(t.connect());
  EXPECT_DOUBLE_EQ(t.read_status()->axes[0].position_deg, 33.25);
  ASSERT_TRUE(t.enable_drives(true));
  ASSERT_TRUE(t.move_to(Axis::outer, 12.5, {.speed_dps = 100, .accel_dps2 = 200}));
  EXPECT_TRUE(wait_for([&] {
    auto s = t.read_status();
    return s && s->axes[2].state == AxisState::in_position;
  }));
  EXPECT_NEAR(t.read_status()->axes[2].position_deg, 12.5, 1e-3);
  EXPECT_NEAR(rig.table.snapshot().axes[2].position_deg, 12.5, 1e-3);
}

TEST_F(RateTableTest, WatchdogExpiryIsFault5AndResetClearsIt) {
  ASSERT_TRUE(table->set_watchdog(100ms));
  EXPECT_EQ(rig.table.snapshot().watchdog_ms, 100);
  ASSERT_TRUE(table->enable_drives(true));
  ASSERT_TRUE(table->heartbeat());
  ASSERT_TRUE(table->set_rate(Axis::outer, 20, 100));
  EXPECT_TRUE(wait_for([&] {
    auto s = table->read_status();
    return s && s->axes[2].fault == FaultCode::watchdog_expired;
  }));
  auto s = status();
  for (const auto& a : s.axes)
    EXPECT_EQ(a.state, AxisState::fault);
  EXPECT_TRUE(s.drives_enabled);
  EXPECT_TRUE(s.fault);
  EXPECT_EQ(rig.table.snapshot().stop_reason, "watchdog expired");
  ASSERT_TRUE(table->set_watchdog(0ms));
  auto reset = table->reset_faults();
  EXPECT_TRUE(reset) << reset.error().message();
  EXPECT_FALSE(status().fault);
}

TEST_F(RateTableTest, HeartbeatKeepsTheWatchdogFed) {
  ASSERT_TRUE(table->set_watchdog(150ms));
  ASSERT_TRUE(table->enable_drives(true));
  ASSERT_TRUE(table->set_rate(Axis::outer, 20, 100));
  const auto until = std::chrono::steady_clock::now() + 600ms;
  while (std::chrono::steady_clock::now() < until) {
    ASSERT_TRUE(table->heartbeat());
    EXPECT_FALSE(status().fault);
  }
  EXPECT_EQ(status().heartbeat_echo, rig.table.snapshot().heartbeat_echo);
}

TEST_F(RateTableTest, InterlockEstopAndLocalAreSeenAsTheRightErrors) {
  ASSERT_TRUE(table->enable_drives(true));
  ASSERT_TRUE(table->set_rate(Axis::outer, 30, 100));
  rig.table.set_interlock_closed(false);
  auto s = status();
  EXPECT_FALSE(s.interlock_closed);
  EXPECT_EQ(s.axes[2].fault, FaultCode::interlock_opened);
  auto reset = table->reset_faults();
  ASSERT_FALSE(reset);
  EXPECT_TRUE(reset.error() == rig::Errc::device_fault);
  EXPECT_TRUE(contains(reset.error(), "interlock opened (fault 6)")) << reset.error().message();
  EXPECT_TRUE(contains(reset.error(), "door is open"));
  rig.table.set_interlock_closed(true);
  ASSERT_TRUE(table->reset_faults());

  rig.table.set_estop_pressed(true);
  s = status();
  EXPECT_FALSE(s.estop_ok);
  EXPECT_FALSE(s.drives_enabled);
  EXPECT_EQ(s.axes[0].fault, FaultCode::estop);
  auto enable = table->enable_drives(true);
  ASSERT_FALSE(enable);
  EXPECT_TRUE(enable.error() == rig::Errc::device_fault);
  EXPECT_TRUE(contains(enable.error(), "release the e-stop")) << enable.error().message();
  rig.table.set_estop_pressed(false);
  ASSERT_TRUE(table->reset_faults());
  ASSERT_TRUE(table->enable_drives(true));

  rig.table.set_remote(false);
  ASSERT_TRUE(table->enable_drives(false));  // disabling is always honoured
  enable = table->enable_drives(true);
  ASSERT_FALSE(enable);
  EXPECT_TRUE(contains(enable.error(), "local mode")) << enable.error().message();
}

TEST_F(RateTableTest, LinkFaultsAreErrorsWithinTheDeadlineAndTheTableRecovers) {
  ASSERT_TRUE(table->enable_drives(true));
  const auto deadline = table->client().endpoint().worst_case_call() + 300ms;
  rig.server.set_no_reply(true);
  auto t0 = std::chrono::steady_clock::now();
  auto r = table->move_to(Axis::inner, 5, {});
  EXPECT_LT(std::chrono::steady_clock::now() - t0, deadline);
  ASSERT_FALSE(r);
  EXPECT_TRUE(r.error().code() == std::errc::timed_out) << r.error().message();
  EXPECT_TRUE(contains(r.error(), "move inner to 5.000 deg"));
  rig.server.clear_link_faults();
  EXPECT_TRUE(wait_for([&] { return table->read_status().ok(); }));

  rig.server.set_garbage_reply(true);
  t0 = std::chrono::steady_clock::now();
  auto s = table->read_status();
  EXPECT_LT(std::chrono::steady_clock::now() - t0, deadline);
  ASSERT_FALSE(s);
  EXPECT_EQ(rig::modbus::classify(s.error().code()), rig::Errc::protocol);
  rig.server.clear_link_faults();
  EXPECT_TRUE(wait_for([&] { return table->read_status().ok(); }));

  rig.server.set_drop_connection(true);
  EXPECT_FALSE(table->heartbeat());
  rig.server.clear_link_faults();
  EXPECT_TRUE(wait_for([&] { return table->heartbeat().ok(); }));
  EXPECT_TRUE(table->move_to(Axis::inner, 5, {}));
}

TEST(Relay, OnOffPowerGoodAndCurrent) {
  SimRig rig(SimRig::fast_table(), {.power_good_delay = 50ms, .inrush_duration = 30ms});
  ASSERT_TRUE(rig.start());
  rig::power::ModbusRelay relay(rig.endpoint(2, "relay"));
  ASSERT_TRUE(relay.connect());
  auto s = relay.read_status();
  ASSERT_TRUE(s);
  EXPECT_FALSE(s->on);
  EXPECT_EQ(s->load_current_ma, 0);
  ASSERT_TRUE(relay.set_power(true));
  EXPECT_TRUE(rig.relay.coil());
  EXPECT_TRUE(wait_for([&] {
    auto st = relay.read_status();
    return st && st->on && st->power_good && st->load_current_ma == 350;
  }));
  EXPECT_TRUE(rig.relay.ins_powered());
  ASSERT_TRUE(relay.set_power(false));
  s = relay.read_status();
  ASSERT_TRUE(s);
  EXPECT_FALSE(s->on || s->power_good);
  EXPECT_EQ(s->load_current_ma, 0);

  rig.server.set_no_reply(true);
  auto lost = relay.set_power(true);
  ASSERT_FALSE(lost);
  EXPECT_TRUE(contains(lost.error(), "relay at 127.0.0.1:")) << lost.error().message();
  EXPECT_TRUE(contains(lost.error(), "switch the INS on"));
}
