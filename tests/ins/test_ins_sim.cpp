// CanopenIns against the simulated INS node over the in-process VirtualBus. No fixed sleeps: the
// io_context runs until a condition holds or a deadline passes.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <boost/asio/io_context.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>

#include "drivers/ins/calibration_blocks.hpp"
#include "drivers/ins/canopen_ins.hpp"
#include "sim/ins/error_model.hpp"
#include "sim/ins/sim_ins.hpp"
#include "sim/table/sim_table.hpp"
#include "tests/ins/virtual_bus_fixture.hpp"

namespace {

using namespace std::chrono_literals;
using namespace rig::ins;
namespace canopen = rig::ins::canopen;
using rig::sim::SimInsConfig;
using rig::sim::SimulatedIns;

constexpr double kPi = 3.14159265358979323846;
constexpr double d2r = kPi / 180;

// Test inputs: a housing whose true attitude the test sets, and a power line it switches.
struct TestHousing : rig::sim::HousingMotion {
  Eigen::Quaterniond attitude = Eigen::Quaterniond::Identity();
  bool moving = false;
  Eigen::Quaterniond true_housing_attitude() const override { return attitude; }
  Eigen::Vector3d true_housing_rate() const override { return Eigen::Vector3d::Zero(); }
  bool housing_moving() const override { return moving; }
};
struct TestPower : rig::sim::InsPowerLine {
  bool on = true;
  bool ins_powered() const override { return on; }
};

// Rotation vector (deg, N axes) of a * b^T: the error taking b onto a.
Eigen::Vector3d error_deg(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  const Eigen::AngleAxisd aa(a * b.conjugate());
  Eigen::Vector3d v = aa.axis() * aa.angle();
  if (aa.angle() > kPi) v = -aa.axis() * (2 * kPi - aa.angle());
  return v / d2r;
}

class InsSim : public rig::test::OnVirtualBus {
 protected:
  TestHousing housing;
  TestPower power;
  SimInsConfig config = fast_config();
  std::unique_ptr<SimulatedIns> node;
  std::unique_ptr<CanopenIns> ins;
  std::vector<InsEvent> events;
  std::vector<AttitudeSample> samples;
  std::filesystem::path dir;

  static SimInsConfig fast_config() {
    SimInsConfig c;
    c.boot_delay = 50ms;
    c.align_time = 150ms;
    c.heartbeat_ms = 20;
    c.period_ms = 10;
    c.misalignment_deg = {0.12, -0.05, 0.20};
    return c;
  }

  void SetUp() override {
    dir = std::filesystem::temp_directory_path() /
          ("rig_ins_test_" + std::to_string(::getpid()) + "_" +
           ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
    bool opened = false;
    rig_port->open([&](rig::Result<void> r) {
      ASSERT_TRUE(r);
      opened = true;
    });
    ASSERT_TRUE(run_until([&] { return opened; }, 1s));
  }
  void TearDown() override {
    ins.reset();
    node.reset();
    std::filesystem::remove_all(dir);
  }

  void start_node() {
    node = std::make_unique<SimulatedIns>(io.get_executor(), *ins_port, housing, power, config);
    node->start();
  }
  void start_driver(CanopenInsConfig c = {}) {
    c.heartbeat_period = std::chrono::milliseconds(config.heartbeat_ms);
    ins = std::make_unique<CanopenIns>(io.get_executor(), *rig_port, c);
    ins->add_event_listener([this](const InsEvent& e) { events.push_back(e); });
    ins->add_sample_listener([this](const AttitudeSample& s) { samples.push_back(s); });
    ins->start();
  }
  bool saw(InsEvent::Kind kind, std::size_t from = 0) const {
    for (std::size_t i = from; i < events.size(); ++i)
      if (events[i].kind == kind) return true;
    return false;
  }
  // Reboots the node and waits for the EMCY it sends on the way up: that event, or none in 2 s.
  std::optional<InsEvent> reboot_for_emcy() {
    const auto n = events.size();
    node->reboot();
    if (!run_until([&] { return saw(InsEvent::Kind::emcy, n); }, 2s)) return std::nullopt;
    return *std::find_if(events.begin() + static_cast<std::ptrdiff_t>(n), events.end(),
                         [](const InsEvent& e) { return e.kind == InsEvent::Kind::emcy; });
  }
  // Boot (if needed), NMT start, wait for an aligned sample.
  AttitudeSample bring_up() {
    EXPECT_TRUE(run_until([&] { return ins->node_state() == NodeState::pre_operational; }, 2s));
    ins->nmt(NmtCommand::start);
    EXPECT_TRUE(run_until([&] { return !samples.empty() && samples.back().aligned(); }, 3s));
    return samples.empty() ? AttitudeSample{} : samples.back();
  }
  AttitudeSample next_aligned_sample() {
    const auto n = samples.size();
    EXPECT_TRUE(run_until([&] { return samples.size() > n && samples.back().aligned(); }, 2s));
    return samples.back();
  }
  Eigen::Quaterniond true_sensor_attitude() const {
    return Eigen::Quaterniond(housing.attitude.toRotationMatrix() *
                              rig::sim::ins_model::c_box_b(config.misalignment_deg).transpose());
  }
};

TEST_F(InsSim, BootUpNmtStartAlignedStream) {
  housing.attitude = canopen::quaternion_from_euler321_deg(10, 5, 30);
  start_node();
  start_driver();
  ASSERT_TRUE(run_until([&] { return saw(InsEvent::Kind::boot_up); }, 2s));
  EXPECT_EQ(ins->node_state(), NodeState::pre_operational);
  EXPECT_EQ(ins->counters().boot_ups, 1u);
  EXPECT_TRUE(samples.empty());  // no stream before NMT start
  ins->nmt(NmtCommand::start);
  ASSERT_TRUE(run_until([&] { return ins->node_state() == NodeState::operational; }, 1s));
  ASSERT_TRUE(run_until([&] { return !samples.empty() && samples.back().aligned(); }, 3s));
  // it was aligning first
  EXPECT_TRUE(samples.front().status & status_bit::aligning);
  EXPECT_FALSE(samples.front().aligned());
  const auto s = samples.back();
  EXPECT_FALSE(s.compensated());
  EXPECT_FALSE(s.status & status_bit::aligning);
  // no sensor errors configured: the output is the true sensor attitude
  EXPECT_LT(error_deg(s.attitude, true_sensor_attitude()).norm(), 1e-6);
  const auto e = canopen::euler321_deg(s.attitude);
  EXPECT_NEAR(s.heading_deg, e[2], 2e-6);
  EXPECT_EQ(ins->counters().samples_dropped, 0u);
  EXPECT_EQ(ins->counters().counter_gaps, 0u);
  EXPECT_GT(ins->counters().heartbeats, 0u);
}

TEST_F(InsSim, MotionRestartsAlignment) {
  start_node();
  start_driver();
  housing.moving = true;
  ASSERT_TRUE(run_until([&] { return ins->node_state() == NodeState::pre_operational; }, 2s));
  ins->nmt(NmtCommand::start);
  ASSERT_TRUE(run_until([&] { return samples.size() > 30; }, 3s));  // 300 ms > align time
  for (const auto& s : samples) {
    EXPECT_FALSE(s.aligned());
    EXPECT_TRUE(s.status & status_bit::motion_detected);
  }
  housing.moving = false;
  ASSERT_TRUE(run_until([&] { return samples.back().aligned(); }, 3s));
}

TEST_F(InsSim, HeartbeatLostWhenPoweredOffAndRestored) {
  start_node();
  start_driver();
  bring_up();
  const auto n = events.size();
  power.on = false;
  ASSERT_TRUE(run_until([&] { return ins->node_state() == NodeState::lost; }, 2s));
  EXPECT_TRUE(saw(InsEvent::Kind::heartbeat_lost, n));
  const auto it = std::find_if(events.begin(), events.end(), [](const InsEvent& e) {
    return e.kind == InsEvent::Kind::heartbeat_lost;
  });
  EXPECT_NE(it->message.find("no heartbeat"), std::string::npos) << it->message;
  power.on = true;
  ASSERT_TRUE(run_until([&] { return saw(InsEvent::Kind::boot_up, n); }, 2s));
  EXPECT_TRUE(saw(InsEvent::Kind::heartbeat_restored, n));
  EXPECT_EQ(ins->node_state(), NodeState::pre_operational);
  EXPECT_EQ(node->truth().power_on_count, 2u);
}

TEST_F(InsSim, Identity) {
  config.identity = {0x11223344, 0x55667788, 0x00020003, 987654};
  start_node();
  start_driver();
  ASSERT_TRUE(run_until([&] { return ins->node_state() == NodeState::pre_operational; }, 2s));
  auto id = wait<Identity>([&](auto h) { ins->read_identity(h); });
  ASSERT_TRUE(id) << id.error().message();
  EXPECT_EQ(id->vendor_id, 0x11223344u);
  EXPECT_EQ(id->product_code, 0x55667788u);
  EXPECT_EQ(id->revision, 0x00020003u);
  EXPECT_EQ(id->serial, 987654u);
}

TEST_F(InsSim, WriteReadBackStoreRestoreAndCrc) {
  start_node();
  start_driver();
  ASSERT_TRUE(run_until([&] { return ins->node_state() == NodeState::pre_operational; }, 2s));
  const ParameterSet set{.roll_deg = 0.12, .pitch_deg = -0.05, .yaw_deg = 0.2, .enabled = true};
  auto w = wait<void>([&](auto h) { ins->write_misalignment(set, h); });
  ASSERT_TRUE(w) << w.error().message();
  auto pending = wait<ParameterSet>([&](auto h) { ins->read_pending(h); });
  ASSERT_TRUE(pending) << pending.error().message();
  EXPECT_EQ(*pending, set);
  auto active = wait<ParameterSet>([&](auto h) { ins->read_active(h); });
  ASSERT_TRUE(active);
  EXPECT_EQ(*active, ParameterSet{});  // applied only at the next boot
  auto crc0 = wait<std::uint32_t>([&](auto h) { ins->read_stored_crc(h); });
  ASSERT_TRUE(crc0);
  EXPECT_EQ(*crc0, expected_crc({}));
  ASSERT_TRUE(wait<void>([&](auto h) { ins->store(h); }));
  auto crc = wait<std::uint32_t>([&](auto h) { ins->read_stored_crc(h); });
  ASSERT_TRUE(crc);
  EXPECT_EQ(*crc, expected_crc(set));
  EXPECT_NE(*crc, expected_crc({}));
  ASSERT_TRUE(wait<void>([&](auto h) { ins->restore_defaults(h); }));
  auto crc2 = wait<std::uint32_t>([&](auto h) { ins->read_stored_crc(h); });
  ASSERT_TRUE(crc2);
  EXPECT_EQ(*crc2, expected_crc({}));
  auto still = wait<ParameterSet>([&](auto h) { ins->read_pending(h); });
  ASSERT_TRUE(still);
  EXPECT_EQ(*still, set);  // restore affects the stored set, not the pending one
  ASSERT_TRUE(wait<void>([&](auto h) { ins->write_latitude(48.5, h); }));
  auto lat = wait<std::uint32_t>([&](auto h) { ins->sdo_upload(0x2200, 1, h); });
  ASSERT_TRUE(lat);
  EXPECT_EQ(static_cast<std::int32_t>(*lat), 48'500'000);
}

TEST_F(InsSim, LocalRangeCheckSendsNothing) {
  start_node();
  start_driver();
  ASSERT_TRUE(run_until([&] { return ins->node_state() == NodeState::pre_operational; }, 2s));
  const auto tx_before = rig_port->counters().tx_frames;
  auto w = wait<void>([&](auto h) { ins->write_misalignment({.roll_deg = 5.1}, h); });
  ASSERT_FALSE(w);
  EXPECT_EQ(w.error(), rig::Errc::out_of_range);
  EXPECT_NE(w.error().message().find("roll"), std::string::npos);
  auto n = wait<void>([&](auto h) { ins->write_misalignment({.yaw_deg = std::nan("")}, h); });
  EXPECT_FALSE(n);
  EXPECT_FALSE(wait<void>([&](auto h) { ins->write_latitude(91, h); }));
  EXPECT_EQ(rig_port->counters().tx_frames, tx_before);
  // the limit itself is allowed
  EXPECT_TRUE(wait<void>([&](auto h) { ins->write_misalignment({.pitch_deg = -5.0}, h); }));
}

TEST_F(InsSim, ObjectDictionaryAborts) {
  start_node();
  start_driver();
  ASSERT_TRUE(run_until([&] { return ins->node_state() == NodeState::pre_operational; }, 2s));
  struct Case {
    std::uint16_t index;
    std::uint8_t sub;
    std::uint32_t value;
    std::uint8_t size;
    const char* words;
  };
  const Case writes[] = {
      {0x2100, 1, 5'000'001, 4, "value range of parameter exceeded (abort 0x06090030)"},
      {0x2100, 1, static_cast<std::uint32_t>(-5'000'001), 4, "abort 0x06090030"},
      {0x2100, 4, 2, 1, "abort 0x06090030"},
      {0x2200, 1, 90'000'001, 4, "abort 0x06090030"},
      {0x1800, 5, 0, 2, "abort 0x06090030"},
      {0x1018, 1, 1, 4, "read-only object (abort 0x06010002)"},
      {0x2100, 5, 1, 4, "abort 0x06010002"},
      {0x2101, 1, 1, 4, "abort 0x06010002"},
      {0x1000, 0, 1, 4, "abort 0x06010002"},
      {0x3000, 0, 1, 4, "does not exist in the object dictionary (abort 0x06020000)"},
      {0x2100, 6, 1, 4, "sub-index does not exist (abort 0x06090011)"},
      {0x2100, 1, 1, 2, "length of service parameter does not match (abort 0x06070010)"},
      {0x2100, 4, 1, 4, "abort 0x06070010"},
      {0x1010, 1, 0x12345678, 4, "data cannot be stored (abort 0x08000020)"},
      {0x1011, 1, 0x12345678, 4, "abort 0x08000020"},
  };
  for (const auto& c : writes) {
    auto r = wait<void>([&](auto h) { ins->sdo_download(c.index, c.sub, c.value, c.size, h); });
    ASSERT_FALSE(r) << canopen::object_name(c.index, c.sub);
    EXPECT_EQ(r.error(), rig::Errc::rejected);
    EXPECT_NE(r.error().message().find(c.words), std::string::npos) << r.error().message();
    EXPECT_NE(r.error().message().find(canopen::object_name(c.index, c.sub)), std::string::npos);
  }
  auto no_object = wait<std::uint32_t>([&](auto h) { ins->sdo_upload(0x6000, 0, h); });
  ASSERT_FALSE(no_object);
  EXPECT_NE(no_object.error().message().find("0x06020000"), std::string::npos);
  auto no_sub = wait<std::uint32_t>([&](auto h) { ins->sdo_upload(0x1018, 5, h); });
  ASSERT_FALSE(no_sub);
  EXPECT_NE(no_sub.error().message().find("0x06090011"), std::string::npos);
  // readable entries
  auto heartbeat = wait<std::uint32_t>([&](auto h) { ins->sdo_upload(0x1017, 0, h); });
  ASSERT_TRUE(heartbeat);
  EXPECT_EQ(*heartbeat, config.heartbeat_ms);
  auto store_reads = wait<std::uint32_t>([&](auto h) { ins->sdo_upload(0x1010, 1, h); });
  ASSERT_TRUE(store_reads);
  EXPECT_EQ(*store_reads, 1u);
  EXPECT_TRUE(wait<std::uint32_t>([&](auto h) { ins->sdo_upload(0x1000, 0, h); }));
  EXPECT_TRUE(wait<std::uint32_t>([&](auto h) { ins->sdo_upload(0x1001, 0, h); }));
  // bad command specifier, sent raw
  std::optional<rig::can::Frame> answer;
  rig_port->add_listener([&](const rig::can::Frame& f, rig::can::TimePoint, rig::can::Direction d) {
    if (d == rig::can::Direction::rx && f.id == 0x590) answer = f;
  });
  rig_port->send(rig::can::Frame::standard(0x610, {0x21, 0x00, 0x21, 0x01, 0, 0, 0, 0}));
  ASSERT_TRUE(run_until([&] { return answer.has_value(); }, 1s));
  auto abort = canopen::decode_sdo_response(0x10, *answer);
  ASSERT_TRUE(abort);
  EXPECT_EQ(abort->kind, canopen::SdoResponse::Kind::abort);
  EXPECT_EQ(abort->value, canopen::abort_code::bad_command_specifier);
  EXPECT_EQ(abort->index, 0x2100);
  EXPECT_EQ(ins->counters().sdo_aborts, std::size(writes) + 2);
}

TEST_F(InsSim, SdoTimeoutWhenTheNodeIsSilentAndQueueDrains) {
  power.on = false;
  start_node();
  start_driver({.sdo_timeout = 80ms});
  const auto t0 = std::chrono::steady_clock::now();
  std::optional<rig::Result<std::uint32_t>> a, b;
  ins->sdo_upload(0x1018, 1, [&](auto r) { a.emplace(r); });
  ins->sdo_upload(0x1018, 2, [&](auto r) { b.emplace(r); });
  ASSERT_TRUE(run_until([&] { return a && b; }, 2s));
  EXPECT_GE(std::chrono::steady_clock::now() - t0, 160ms);  // one at a time
  ASSERT_FALSE(*a);
  EXPECT_EQ(a->error(), rig::Errc::timeout);
  EXPECT_NE(a->error().message().find("SDO protocol timed out (abort 0x05040000)"),
            std::string::npos)
      << a->error().message();
  EXPECT_NE(a->error().message().find("0x1018/01"), std::string::npos);
  ASSERT_FALSE(*b);
  EXPECT_NE(b->error().message().find("0x1018/02"), std::string::npos);
  EXPECT_EQ(ins->counters().sdo_timeouts, 2u);
}

TEST_F(InsSim, WrongIndexAnswersGiveAClearError) {
  start_node();
  start_driver({.sdo_timeout = 100ms});
  ASSERT_TRUE(run_until([&] { return ins->node_state() == NodeState::pre_operational; }, 2s));
  node->answer_wrong_index();
  auto id = wait<Identity>([&](auto h) { ins->read_identity(h); });
  ASSERT_FALSE(id);
  EXPECT_EQ(id.error(), rig::Errc::protocol);
  EXPECT_NE(id.error().message().find("answered for 0x1019/01 instead of 0x1018/01"),
            std::string::npos)
      << id.error().message();
  node->clear_faults();
  EXPECT_TRUE(wait<Identity>([&](auto h) { ins->read_identity(h); }));
}

TEST_F(InsSim, StoreFailureFault) {
  start_node();
  start_driver();
  ASSERT_TRUE(run_until([&] { return ins->node_state() == NodeState::pre_operational; }, 2s));
  ASSERT_TRUE(wait<void>([&](auto h) { ins->write_misalignment({.roll_deg = 0.3}, h); }));
  node->fail_next_store();
  auto r = wait<void>([&](auto h) { ins->store(h); });
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error(), rig::Errc::rejected);
  EXPECT_NE(r.error().message().find("data cannot be stored (abort 0x08000020)"), std::string::npos)
      << r.error().message();
  auto crc = wait<std::uint32_t>([&](auto h) { ins->read_stored_crc(h); });
  EXPECT_EQ(*crc, expected_crc({}));  // nothing stored
  EXPECT_FALSE(node->faults().fail_next_store);
  ASSERT_TRUE(wait<void>([&](auto h) { ins->store(h); }));
  EXPECT_EQ(*wait<std::uint32_t>([&](auto h) { ins->read_stored_crc(h); }),
            expected_crc({.roll_deg = 0.3}));
}

TEST_F(InsSim, RebootAtNextUploadLeavesTheWriteUnansweredAndTheOldSet) {
  start_node();
  start_driver({.sdo_timeout = 100ms});
  ASSERT_TRUE(run_until([&] { return ins->node_state() == NodeState::pre_operational; }, 2s));
  const auto before = wait<ParameterSet>([&](auto h) { ins->read_pending(h); });
  ASSERT_TRUE(before);
  node->reboot_at_next_upload();
  EXPECT_TRUE(node->faults().reboot_at_next_upload);
  EXPECT_TRUE(wait<std::uint32_t>([&](auto h) { ins->read_stored_crc(h); }));  // reads go on
  auto r = wait<void>([&](auto h) { ins->write_misalignment({.roll_deg = 0.3}, h); });
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error(), rig::Errc::timeout) << r.error().message();
  EXPECT_FALSE(node->faults().reboot_at_next_upload);  // one shot
  ASSERT_TRUE(run_until([&] { return ins->counters().boot_ups == 2; }, 2s));
  EXPECT_EQ(*wait<ParameterSet>([&](auto h) { ins->read_pending(h); }), *before);
  ASSERT_TRUE(wait<void>([&](auto h) { ins->write_misalignment({.roll_deg = 0.3}, h); }));
}

TEST_F(InsSim, StoredSetSurvivesANodeRestartThroughItsFile) {
  config.state_file = (dir / "nv" / "ins.nv").string();
  start_node();
  start_driver();
  ASSERT_TRUE(run_until([&] { return ins->node_state() == NodeState::pre_operational; }, 2s));
  const ParameterSet set{.roll_deg = -0.2, .pitch_deg = 0.1, .yaw_deg = 1.5, .enabled = true};
  ASSERT_TRUE(wait<void>([&](auto h) { ins->write_misalignment(set, h); }));
  ASSERT_TRUE(wait<void>([&](auto h) { ins->store(h); }));
  ASSERT_TRUE(std::filesystem::exists(config.state_file));
  EXPECT_FALSE(std::filesystem::exists(config.state_file + ".tmp"));
  node.reset();  // rig-sim restarts
  ASSERT_TRUE(run_until([&] { return ins->node_state() == NodeState::lost; }, 2s));
  const auto n = events.size();
  start_node();
  ASSERT_TRUE(run_until([&] { return saw(InsEvent::Kind::boot_up, n); }, 2s));
  auto active = wait<ParameterSet>([&](auto h) { ins->read_active(h); });
  ASSERT_TRUE(active) << active.error().message();
  EXPECT_EQ(*active, set);
  EXPECT_EQ(*wait<ParameterSet>([&](auto h) { ins->read_pending(h); }), set);
  EXPECT_EQ(*wait<std::uint32_t>([&](auto h) { ins->read_stored_crc(h); }), expected_crc(set));
}

TEST_F(InsSim, CompensationActiveAfterRebootWithTheStoredSet) {
  housing.attitude = canopen::quaternion_from_euler321_deg(-20, 8, 250);
  start_node();
  start_driver();
  const auto before = bring_up();
  EXPECT_FALSE(before.compensated());
  EXPECT_GT(error_deg(before.attitude, housing.attitude).norm(), 0.1);  // sees the misalignment
  const ParameterSet set{.roll_deg = config.misalignment_deg.x(),
                         .pitch_deg = config.misalignment_deg.y(),
                         .yaw_deg = config.misalignment_deg.z(),
                         .enabled = true};
  ASSERT_TRUE(wait<void>([&](auto h) { ins->write_misalignment(set, h); }));
  ASSERT_TRUE(wait<void>([&](auto h) { ins->store(h); }));
  EXPECT_FALSE(next_aligned_sample().compensated());  // not before the next boot
  const auto n = events.size();
  samples.clear();
  ins->nmt(NmtCommand::reset_node);
  ASSERT_TRUE(run_until([&] { return saw(InsEvent::Kind::boot_up, n); }, 2s));
  const auto after = bring_up();
  EXPECT_TRUE(after.compensated());
  EXPECT_LT(error_deg(after.attitude, housing.attitude).norm(), 2e-6);
  EXPECT_EQ(*wait<ParameterSet>([&](auto h) { ins->read_active(h); }), set);
  EXPECT_EQ(node->truth().power_on_count, 1u);  // a reset, not a power cycle
}

TEST_F(InsSim, CorruptStoredSetIsNotApplied) {
  start_node();
  start_driver();
  ASSERT_TRUE(run_until([&] { return ins->node_state() == NodeState::pre_operational; }, 2s));
  ASSERT_TRUE(
      wait<void>([&](auto h) { ins->write_misalignment({.yaw_deg = 0.5, .enabled = true}, h); }));
  ASSERT_TRUE(wait<void>([&](auto h) { ins->store(h); }));
  node->corrupt_stored_set();
  const auto emcy = reboot_for_emcy();
  ASSERT_TRUE(emcy);
  EXPECT_EQ(emcy->emcy_code, 0x5530);
  EXPECT_NE(emcy->message.find("CRC"), std::string::npos);
  const auto s = bring_up();
  EXPECT_TRUE(s.status & status_bit::stored_parameter_error);
  EXPECT_FALSE(s.compensated());
  EXPECT_EQ(*wait<ParameterSet>([&](auto h) { ins->read_active(h); }), ParameterSet{});
  EXPECT_NE(*wait<std::uint32_t>([&](auto h) { ins->read_stored_crc(h); }),
            expected_crc({.yaw_deg = 0.5, .enabled = true}));
  EXPECT_FALSE(node->truth().stored_set_valid);
}

// ---- the raw IMU set and the sensor calibration blocks (docs/icd.md §B, methods.md §8) ----

// Raw IMU samples since `from` as the driver delivers them.
struct RawLog {
  std::vector<RawImuSample> samples;
  // Mean angular rate and specific force between samples a and b (totals, INS time).
  std::pair<Eigen::Vector3d, Eigen::Vector3d> mean(std::size_t a, std::size_t b) const {
    const double dt = (samples[b].ins_time_s() - samples[a].ins_time_s());
    return {(samples[b].angle_rad() - samples[a].angle_rad()) / dt,
            (samples[b].velocity_mps() - samples[a].velocity_mps()) / dt};
  }
};

TEST_F(InsSim, RawImuSetStreamsAtItsPeriodWhileOperational) {
  start_node();
  start_driver();
  RawLog raw;
  ins->add_raw_imu_listener([&](const RawImuSample& r) { raw.samples.push_back(r); });
  ASSERT_TRUE(run_until([&] { return ins->node_state() == NodeState::pre_operational; }, 2s));
  EXPECT_EQ(*wait<std::uint32_t>([&](auto h) { ins->sdo_upload(0x1804, 5, h); }), 0u);  // off
  ins->nmt(NmtCommand::start);
  ASSERT_TRUE(run_until([&] { return !samples.empty(); }, 1s));
  run_until([] { return false; }, 100ms);
  EXPECT_TRUE(raw.samples.empty());  // operational, but off
  ASSERT_TRUE(wait<void>([&](auto h) { ins->sdo_download(0x1804, 5, 5, 2, h); }));
  ASSERT_TRUE(run_until([&] { return raw.samples.size() >= 2; }, 1s));
  const auto t0 = raw.samples.back().ins_time_us;
  const auto n0 = raw.samples.size();
  ASSERT_TRUE(run_until([&] { return raw.samples.size() >= n0 + 100; }, 2s));
  const double period_ms = double(raw.samples.back().ins_time_us - t0) / 1000 / 100;
  EXPECT_NEAR(period_ms, 5, 1);
  for (std::size_t i = 1; i < raw.samples.size(); ++i)
    EXPECT_TRUE(raw.samples[i].continuous);
  EXPECT_NEAR(raw.samples.back().temperature_c, 25, 1e-9);
  EXPECT_EQ(raw.samples.back().status, 0);  // no calibration stored
  // 20 ms, then off, then out of range.
  ASSERT_TRUE(wait<void>([&](auto h) { ins->sdo_download(0x1804, 5, 20, 2, h); }));
  auto n1 = raw.samples.size();
  run_until([] { return false; }, 400ms);
  EXPECT_NEAR(double(raw.samples.size() - n1), 20, 6);
  ASSERT_TRUE(wait<void>([&](auto h) { ins->sdo_download(0x1804, 5, 0, 2, h); }));
  n1 = raw.samples.size();
  run_until([] { return false; }, 200ms);
  EXPECT_LE(raw.samples.size(), n1 + 1);
  auto bad = wait<void>([&](auto h) { ins->sdo_download(0x1804, 5, 1001, 2, h); });
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message().find("0x06090030"), std::string::npos);
  EXPECT_EQ(ins->counters().raw_imu_dropped, 0u);
  // Pre-operational: no stream even when on; a reset of communication: the default again.
  ASSERT_TRUE(wait<void>([&](auto h) { ins->sdo_download(0x1804, 5, 5, 2, h); }));
  ins->nmt(NmtCommand::pre_operational);
  run_until([] { return false; }, 50ms);
  n1 = raw.samples.size();
  run_until([] { return false; }, 100ms);
  EXPECT_EQ(raw.samples.size(), n1);
  ins->nmt(NmtCommand::reset_communication);
  ASSERT_TRUE(run_until([&] { return saw(InsEvent::Kind::boot_up, 1); }, 2s));
  EXPECT_EQ(*wait<std::uint32_t>([&](auto h) { ins->sdo_upload(0x1804, 5, h); }), 0u);
  // The simulated INS's boot default follows its configuration.
  EXPECT_EQ(config.raw_period_ms, 0);
}

// The outputs at rest are the sensor model on gravity and the Earth rate, to a count.
TEST_F(InsSim, RawImuMeansAreTheSensorModelAtRest) {
  config.raw_period_ms = 5;  // on at boot
  config.accel_bias_ug = {100, -60, 30};
  config.accel_scale_factor_ppm = {300, -200, 100};
  config.accel_nonorthogonality_urad = {50, -40, 80};
  config.gyro_bias_dph = {0.5, -0.3, 0.2};
  config.gyro_scale_factor_ppm = {1000, 0, -500};
  config.gyro_misalignment_urad = {2000, 0, 0, -1000, 0, 3000};
  config.gyro_g_sensitivity_dph_per_g(2, 0) = 0.05;
  housing.attitude = canopen::quaternion_from_euler321_deg(30, -60, 100);
  start_node();
  start_driver();
  RawLog raw;
  ins->add_raw_imu_listener([&](const RawImuSample& r) { raw.samples.push_back(r); });
  bring_up();
  ASSERT_TRUE(run_until([&] { return raw.samples.size() > 220; }, 3s));
  const auto [rate, force] = raw.mean(10, raw.samples.size() - 1);
  const auto t = node->truth();
  const Eigen::Matrix3d c_b_n = true_sensor_attitude().toRotationMatrix();
  const Eigen::Vector3d f =
      c_b_n.transpose() * Eigen::Vector3d(0, 0, -rig::math::normal_gravity(35));
  const Eigen::Vector3d w = c_b_n.transpose() * rig::math::earth_rate_ned(35);
  const double seconds = raw.samples.back().ins_time_s() - raw.samples[10].ins_time_s();
  EXPECT_LT((force - t.accel.output(f)).cwiseAbs().maxCoeff(), 2e-7 / seconds);
  EXPECT_LT((rate - (t.gyro.output(w) + t.gyro_g_sensitivity * f)).cwiseAbs().maxCoeff(),
            2e-9 / seconds);
  EXPECT_NEAR(t.accel.misalignment(1, 0), 50e-6, 1e-15);
  EXPECT_NEAR(t.gravity_mps2, 9.797336, 1e-6);
  // The attitude's level error comes from the same residual: bias, scale factor and
  // non-orthogonality on gravity (no calibration stored).
  const Eigen::Vector3d df = t.accel.output(f) - f;
  EXPECT_LT((t.accel_residual_ug - df / 9.80665e-6).norm(), 1e-6);
}

TEST_F(InsSim, StoredCalibrationIsAppliedAfterTheRebootAndImprovesTheAttitude) {
  config.raw_period_ms = 5;  // on at boot
  config.accel_bias_ug = {80, -50, 40};
  config.accel_scale_factor_ppm = {200, -150, 100};
  config.accel_nonorthogonality_urad = {300, -200, 250};
  config.gyro_bias_dph = {0.01, -0.008, 0.005};
  config.gyro_scale_factor_ppm = {100, -50, 30};
  config.gyro_misalignment_urad = {150, -100, 120, 80, -60, 90};
  // Standing on the housing's x axis: the y and z accelerometers' non-orthogonality to x tilt the
  // level by 300 and 200 urad.
  housing.attitude = canopen::quaternion_from_euler321_deg(0, -90, 30);
  start_node();
  start_driver();
  RawLog raw;
  ins->add_raw_imu_listener([&](const RawImuSample& r) { raw.samples.push_back(r); });
  bring_up();
  next_aligned_sample();
  next_aligned_sample();
  const auto before = node->truth();
  const double level_before = before.attitude_error_deg.head<2>().norm();
  EXPECT_GT(level_before, 0.015);
  // Store the exact truth; the INS applies it from the next boot.
  const auto& gyro = *parameter_block("gyro");
  const auto& accel = *parameter_block("accel");
  const auto g_values = block_from_triad(gyro, before.gyro, true);
  const auto a_values = block_from_triad(accel, before.accel, true);
  ASSERT_TRUE(wait<void>([&](auto h) { ins->write_block(gyro, g_values, h); }));
  ASSERT_TRUE(wait<void>([&](auto h) { ins->write_block(accel, a_values, h); }));
  EXPECT_EQ(*wait<BlockValues>([&](auto h) { ins->read_block(gyro, BlockSet::pending, h); }),
            g_values);
  EXPECT_EQ(*wait<BlockValues>([&](auto h) { ins->read_block(gyro, BlockSet::active, h); }),
            default_values(gyro));
  ASSERT_TRUE(wait<void>([&](auto h) { ins->store(h); }));  // one store, every block
  EXPECT_EQ(*wait<std::uint32_t>([&](auto h) { ins->read_block_crc(accel, h); }),
            block_crc(a_values));
  EXPECT_EQ(*wait<std::uint32_t>([&](auto h) { ins->read_stored_crc(h); }), expected_crc({}));
  const auto n = events.size();
  samples.clear();
  ins->nmt(NmtCommand::reset_node);
  ASSERT_TRUE(run_until([&] { return saw(InsEvent::Kind::boot_up, n); }, 2s));
  raw.samples.clear();
  bring_up();
  next_aligned_sample();
  next_aligned_sample();
  EXPECT_EQ(*wait<BlockValues>([&](auto h) { ins->read_block(accel, BlockSet::active, h); }),
            a_values);
  const auto after = node->truth();
  EXPECT_TRUE(after.gyro_calibration_applied);
  EXPECT_TRUE(after.accel_calibration_applied);
  // What is left is the wire's rounding: below a micro-g and 1e-5 deg/h.
  EXPECT_LT(after.accel_residual_ug.norm(), 1e-3);
  EXPECT_LT(after.gyro_residual_dph.norm(), 1e-5);
  EXPECT_LT(after.attitude_error_deg.head<2>().norm(), 1e-6);
  EXPECT_LT(std::abs(after.heading_error_at_alignment_deg), 1e-4);
  // The raw stream is compensated too, and says so.
  ASSERT_TRUE(run_until([&] { return raw.samples.size() > 120; }, 3s));
  EXPECT_EQ(raw.samples.back().status,
            raw_status_bit::gyro_calibration_applied | raw_status_bit::accel_calibration_applied);
  const auto [rate, force] = raw.mean(2, raw.samples.size() - 1);
  const Eigen::Matrix3d c_b_n = true_sensor_attitude().toRotationMatrix();
  const double seconds = raw.samples.back().ins_time_s() - raw.samples[2].ins_time_s();
  EXPECT_LT((force - c_b_n.transpose() * Eigen::Vector3d(0, 0, -rig::math::normal_gravity(35)))
                .cwiseAbs()
                .maxCoeff(),
            2e-7 / seconds);
  EXPECT_LT((rate - c_b_n.transpose() * rig::math::earth_rate_ned(35)).cwiseAbs().maxCoeff(),
            2e-9 / seconds);
}

TEST_F(InsSim, CorruptStoredGyroCalibrationRaisesItsEmcyAndIsNotApplied) {
  config.raw_period_ms = 5;  // on at boot
  start_node();
  start_driver();
  ASSERT_TRUE(run_until([&] { return ins->node_state() == NodeState::pre_operational; }, 2s));
  const auto& gyro = *parameter_block("gyro");
  ASSERT_TRUE(wait<void>([&](auto h) {
    ins->write_block(gyro, block_from_units(gyro, {0.01, 0, 0, 50}, true), h);
  }));
  ASSERT_TRUE(
      wait<void>([&](auto h) { ins->write_misalignment({.roll_deg = 0.1, .enabled = true}, h); }));
  ASSERT_TRUE(wait<void>([&](auto h) { ins->store(h); }));
  EXPECT_TRUE(node->corrupt_stored_set("gyro"));
  EXPECT_FALSE(node->corrupt_stored_set("nope"));
  RawLog raw;
  ins->add_raw_imu_listener([&](const RawImuSample& r) { raw.samples.push_back(r); });
  const auto emcy = reboot_for_emcy();
  ASSERT_TRUE(emcy);
  EXPECT_EQ(emcy->emcy_code, 0x5531);
  EXPECT_NE(emcy->message.find("gyro calibration"), std::string::npos) << emcy->message;
  const auto s = bring_up();
  EXPECT_TRUE(s.status & status_bit::stored_parameter_error);
  EXPECT_TRUE(s.compensated());  // the misalignment block is fine and applied
  ASSERT_TRUE(run_until([&] { return !raw.samples.empty(); }, 1s));
  EXPECT_EQ(raw.samples.back().status, raw_status_bit::gyro_calibration_error);
  EXPECT_EQ(*wait<BlockValues>([&](auto h) { ins->read_block(gyro, BlockSet::active, h); }),
            default_values(gyro));
  const auto t = node->truth();
  EXPECT_FALSE(t.stored_block_valid[1]);
  EXPECT_TRUE(t.stored_block_valid[0]);
  EXPECT_FALSE(t.stored_set_valid);
  EXPECT_FALSE(t.gyro_calibration_applied);
}

TEST_F(InsSim, ParameterBlockRangesAndAStateFileWithoutSensorBlocks) {
  // A state file as rig-sim wrote it before the sensor blocks: read as never stored (valid).
  config.state_file = (dir / "nv").string();
  {
    std::ofstream out(config.state_file);
    out << "roll_udeg 120000\npitch_udeg 0\nyaw_udeg 0\nenable 1\nlatitude_udeg 35000000\n"
        << fmt::format("crc {:08x}\n", canopen::parameter_crc(120000, 0, 0, 1));
  }
  start_node();
  start_driver();
  ASSERT_TRUE(run_until([&] { return ins->node_state() == NodeState::pre_operational; }, 2s));
  EXPECT_TRUE(node->truth().stored_set_valid);
  EXPECT_EQ(wait<ParameterSet>([&](auto h) { ins->read_active(h); })->roll_deg, 0.12);
  const auto& accel = *parameter_block("accel");
  EXPECT_EQ(*wait<std::uint32_t>([&](auto h) { ins->read_block_crc(accel, h); }),
            block_crc(default_values(accel)));
  // The INS answers 0x06090030 beyond a declared range (the driver checks first, so raw SDO).
  auto far = wait<void>([&](auto h) { ins->sdo_download(0x2120, 4, 10'000'001, 4, h); });
  ASSERT_FALSE(far);
  EXPECT_NE(far.error().message().find("0x06090030"), std::string::npos);
  EXPECT_TRUE(wait<void>([&](auto h) { ins->sdo_download(0x2120, 4, 10'000'000, 4, h); }));
  auto ro = wait<void>([&](auto h) { ins->sdo_download(0x2121, 1, 0, 4, h); });
  ASSERT_FALSE(ro);
  EXPECT_NE(ro.error().message().find("0x06010002"), std::string::npos);
  auto no_sub = wait<std::uint32_t>([&](auto h) { ins->sdo_upload(0x2111, 17, h); });
  ASSERT_FALSE(no_sub);  // the CRC is on the pending object only
  EXPECT_NE(no_sub.error().message().find("0x06090011"), std::string::npos);
  auto size = wait<void>([&](auto h) { ins->sdo_download(0x2110, 16, 1, 4, h); });
  ASSERT_FALSE(size);
  EXPECT_NE(size.error().message().find("0x06070010"), std::string::npos);
  // Stored, the file keeps every block and reads back.
  ASSERT_TRUE(wait<void>([&](auto h) { ins->store(h); }));
  std::ifstream in(config.state_file);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("accel 0 0 0 10000000 0"), std::string::npos) << text;
  EXPECT_NE(text.find("gyro 0 0"), std::string::npos) << text;
  const auto n = events.size();
  node->reboot();
  ASSERT_TRUE(run_until([&] { return saw(InsEvent::Kind::boot_up, n); }, 2s));
  EXPECT_TRUE(node->truth().stored_set_valid);
  EXPECT_EQ(
      wait<BlockValues>([&](auto h) { ins->read_block(accel, BlockSet::active, h); })->values[3],
      10'000'000);
}

// The table's rate mode reaches the sensors: the inner axis turning at 300 deg/s gives that rate,
// plus the Earth rate along it, on the gyros, and an IMU 0.1 m off the axis feels the centripetal
// acceleration w^2 r toward it (gravity, across the axis, averages out over whole turns).
TEST_F(InsSim, TableRateModeGivesTheRateAndTheCentripetalAcceleration) {
  config.raw_period_ms = 5;  // on at boot
  rig::sim::SimTableConfig t;
  t.watchdog_ms = 0;
  rig::sim::SimTable table(t);
  table.write_drives_enable(true);
  config.misalignment_deg = {0, 0, 0};
  config.lever_arm_m = {0, 0.1, 0};
  node = std::make_unique<SimulatedIns>(io.get_executor(), *ins_port, table, power, config);
  node->start();
  start_driver();
  RawLog raw;
  ins->add_raw_imu_listener([&](const RawImuSample& r) { raw.samples.push_back(r); });
  ASSERT_TRUE(run_until([&] { return ins->node_state() == NodeState::pre_operational; }, 2s));
  ins->nmt(NmtCommand::start);
  ASSERT_EQ(table.write_command(0, {2, 0, 300, 200}, 1), rig::table::RejectCode::accepted);
  ASSERT_TRUE(run_until([&] { return table.snapshot().axes[0].rate_dps == 300; }, 3s));
  run_until([] { return false; }, 50ms);
  const std::size_t from = raw.samples.size();
  const double start = raw.samples.back().ins_time_s();
  ASSERT_TRUE(run_until([&] { return raw.samples.back().ins_time_s() > start + 1.21; }, 3s));
  std::size_t to = from;
  while (raw.samples[to].ins_time_s() < start + 1.2 - 1e-9)
    ++to;  // 1.2 s: one revolution
  const auto [rate, force] = raw.mean(from - 1, to);
  ASSERT_EQ(table.write_command(0, {0, 0, 0, 200}, 2), rig::table::RejectCode::accepted);
  const double w = 300 * d2r;
  const double e = rig::math::earth_rate_ned(35).x();  // the inner axis points north here
  EXPECT_NEAR(rate.x(), w + e, 1e-7);
  EXPECT_NEAR(rate.y(), 0, 1e-6);  // the Earth rate across the axis averages out
  EXPECT_NEAR(rate.z(), 0, 1e-6);
  EXPECT_NEAR(force.y(), -w * w * 0.1, 1e-3);  // toward the axis
  EXPECT_NEAR(force.x(), 0, 1e-3);
  EXPECT_NEAR(force.z(), 0, 2e-3);  // gravity across the axis averages out too
  EXPECT_EQ(ins->counters().raw_imu_dropped, 0u);
}

TEST_F(InsSim, StreamFaults) {
  start_node();
  start_driver();
  bring_up();
  // stop the stream: heartbeats go on, samples do not
  node->stop_stream();
  const auto hb = ins->counters().heartbeats;
  ASSERT_TRUE(run_until([&] { return ins->counters().heartbeats >= hb + 2; }, 1s));
  const auto count = samples.size();  // at most one sample in flight when the fault was set
  ASSERT_TRUE(run_until([&] { return ins->counters().heartbeats >= hb + 8; }, 2s));
  EXPECT_EQ(samples.size(), count);
  node->stop_stream(false);
  ASSERT_TRUE(run_until([&] { return samples.size() > count + 3; }, 1s));
  // freeze: the attitude stays while the housing turns; the counter goes on
  node->freeze();
  const auto frozen = next_aligned_sample();
  housing.attitude = canopen::quaternion_from_euler321_deg(0, 0, 90);
  const auto later = next_aligned_sample();
  EXPECT_EQ(later.attitude.coeffs(), frozen.attitude.coeffs());
  EXPECT_NE(later.counter, frozen.counter);
  node->freeze(false);
  const auto live = next_aligned_sample();
  EXPECT_LT(error_deg(live.attitude, true_sensor_attitude()).norm(), 1e-6);
  // sensor fault: EMCY 0x5000 and status bit 4
  const auto n = events.size();
  node->sensor_fault();
  ASSERT_TRUE(run_until([&] { return saw(InsEvent::Kind::emcy, n); }, 1s));
  EXPECT_EQ(events.back().emcy_code, 0x5000);
  EXPECT_TRUE(next_aligned_sample().status & status_bit::sensor_fault);
  node->clear_faults();
  ASSERT_TRUE(run_until([&] { return !(samples.back().status & status_bit::sensor_fault); }, 1s));
}

TEST_F(InsSim, NmtStopPreOperationalAndResetCommunication) {
  start_node();
  start_driver({.sdo_timeout = 80ms});
  bring_up();
  ins->nmt(NmtCommand::stop);
  ASSERT_TRUE(run_until([&] { return ins->node_state() == NodeState::stopped; }, 1s));
  const auto count = samples.size();
  auto r = wait<std::uint32_t>([&](auto h) { ins->sdo_upload(0x1017, 0, h); });
  ASSERT_FALSE(r);  // SDO is not served while stopped
  EXPECT_EQ(r.error(), rig::Errc::timeout);
  EXPECT_LE(samples.size(), count + 1);
  ins->nmt(NmtCommand::pre_operational);
  ASSERT_TRUE(run_until([&] { return ins->node_state() == NodeState::pre_operational; }, 1s));
  ASSERT_TRUE(wait<void>([&](auto h) { ins->sdo_download(0x1017, 0, 30, 2, h); }));
  ASSERT_TRUE(wait<void>([&](auto h) { ins->sdo_download(0x1800, 5, 20, 2, h); }));
  EXPECT_EQ(*wait<std::uint32_t>([&](auto h) { ins->sdo_upload(0x1017, 0, h); }), 30u);
  const auto n = events.size();
  ins->nmt(NmtCommand::reset_communication);
  ASSERT_TRUE(run_until([&] { return saw(InsEvent::Kind::boot_up, n); }, 1s));
  EXPECT_EQ(*wait<std::uint32_t>([&](auto h) { ins->sdo_upload(0x1017, 0, h); }),
            config.heartbeat_ms);
  EXPECT_EQ(*wait<std::uint32_t>([&](auto h) { ins->sdo_upload(0x1800, 5, h); }), config.period_ms);
  EXPECT_TRUE(node->truth().aligned);  // communication reset only: still aligned
}

TEST_F(InsSim, LostFrameOnTheBusDropsOneSampleAndTheStreamGoesOn) {
  start_node();
  start_driver();
  bring_up();
  hub.drop_next(1, {.port = "ins", .id_min = 0x290, .id_max = 0x290});
  ASSERT_TRUE(run_until([&] { return ins->counters().samples_dropped == 1; }, 1s));
  const auto n = samples.size();
  ASSERT_TRUE(run_until([&] { return samples.size() > n + 3; }, 1s));
  EXPECT_EQ(ins->counters().samples_dropped, 1u);
  EXPECT_EQ(ins->counters().counter_gaps, 1u);  // the dropped sample's counter is missing
  EXPECT_TRUE(saw(InsEvent::Kind::sample_dropped));
}

// ---- error model through the wire ----

TEST_F(InsSim, LevelErrorIsAccelBiasOverG) {
  config.accel_bias_ug = {100, -60, 30};
  config.misalignment_deg = {0.3, -0.2, 0.5};
  start_node();
  start_driver();
  const Eigen::Quaterniond poses[] = {canopen::quaternion_from_euler321_deg(0, 0, 0),
                                      canopen::quaternion_from_euler321_deg(10, 5, 30),
                                      canopen::quaternion_from_euler321_deg(180, 0, 120),
                                      canopen::quaternion_from_euler321_deg(0, 90, 0)};
  bring_up();
  for (const auto& pose : poses) {
    housing.attitude = pose;
    auto s = next_aligned_sample();
    s = next_aligned_sample();  // one computed in this pose for sure
    const Eigen::Matrix3d c_b_n = true_sensor_attitude().toRotationMatrix();
    const Eigen::Vector3d df = c_b_n * (config.accel_bias_ug * 9.80665e-6);
    const Eigen::Vector3d phi = error_deg(s.attitude, true_sensor_attitude());
    const double expect_n = -df.y() / 9.80665 / d2r;
    const double expect_e = df.x() / 9.80665 / d2r;
    EXPECT_NEAR(phi.x(), expect_n, 2e-6);
    EXPECT_NEAR(phi.y(), expect_e, 2e-6);
  }
  // 100 micro-g along north (sensor level, pointing north): pitch +0.0057 deg
  housing.attitude =
      Eigen::Quaterniond(rig::sim::ins_model::c_box_b(config.misalignment_deg));  // sensor axes = N
  next_aligned_sample();
  const auto s = next_aligned_sample();
  EXPECT_NEAR(s.pitch_deg, 100e-6 * 180 / kPi, 2e-6);
  EXPECT_NEAR(s.pitch_deg, 0.0057, 1e-4);
}

TEST_F(InsSim, HeadingErrorIsEastGyroBiasOverHorizontalEarthRate) {
  config.gyro_bias_dph = {0.02, 0.01, 0.05};  // body y = east when the sensor points north
  config.latitude_deg = 35;
  config.misalignment_deg = {0, 0, 0};
  start_node();
  start_driver();
  const auto s = bring_up();
  // rad = bias / rate (both deg/h), then deg: the reported heading is low
  const double expected = -0.01 / (15.041067 * std::cos(35 * d2r)) / d2r;
  EXPECT_NEAR(expected, -0.0465, 5e-4);
  const double heading_error = canopen::euler321_deg(s.attitude)[2] - 0.0;
  const double wrapped = heading_error > 180 ? heading_error - 360 : heading_error;
  EXPECT_NEAR(wrapped, expected, 1e-5);
  EXPECT_NEAR(node->truth().heading_error_at_alignment_deg, expected, 1e-6);
  // after alignment the heading tracks rotations: the error stays in N
  housing.moving = true;
  housing.attitude = canopen::quaternion_from_euler321_deg(0, 0, 90);
  next_aligned_sample();
  housing.moving = false;
  const auto turned = next_aligned_sample();
  EXPECT_TRUE(turned.aligned());
  EXPECT_NEAR(error_deg(turned.attitude, housing.attitude).z(), expected, 1e-5);
}

TEST_F(InsSim, EastAccelTermAddsToHeading) {
  config.accel_bias_ug = {0, 100, 0};
  config.heading_accel_term = true;
  config.misalignment_deg = {0, 0, 0};
  start_node();
  start_driver();
  const auto s = bring_up();
  const double expected = 100e-6 * std::tan(35 * d2r) / d2r;  // (df_E / g) tan(lat), deg
  EXPECT_NEAR(error_deg(s.attitude, housing.attitude).z(), expected, 2e-6);
}

TEST_F(InsSim, HeadingDriftsAfterAlignment) {
  config.heading_drift_dph = 360;  // 0.1 deg/s, to see it within a test
  config.misalignment_deg = {0, 0, 0};
  start_node();
  start_driver();
  const auto first = bring_up();
  const auto t0 = std::chrono::steady_clock::now();
  const double e0 = error_deg(first.attitude, housing.attitude).z();
  ASSERT_TRUE(run_until([&] { return std::chrono::steady_clock::now() - t0 > 400ms; }, 2s));
  const auto last = next_aligned_sample();
  const double seconds = std::chrono::duration<double>(last.time - first.time).count();
  const double rate = (error_deg(last.attitude, housing.attitude).z() - e0) / seconds;
  EXPECT_NEAR(rate, 0.1, 0.02);
}

TEST_F(InsSim, OutputNoiseHasTheConfiguredSigma) {
  config.level_noise_deg = 0.01;
  config.heading_noise_deg = 0.03;
  config.period_ms = 5;
  config.misalignment_deg = {0, 0, 0};
  start_node();
  start_driver();
  bring_up();
  const auto n0 = samples.size();
  ASSERT_TRUE(run_until([&] { return samples.size() >= n0 + 150; }, 5s));
  Eigen::Vector3d sum = Eigen::Vector3d::Zero(), sq = Eigen::Vector3d::Zero();
  const double count = static_cast<double>(samples.size() - n0);
  for (std::size_t i = n0; i < samples.size(); ++i) {
    const Eigen::Vector3d e = error_deg(samples[i].attitude, housing.attitude);
    sum += e;
    sq += e.cwiseProduct(e);
  }
  const Eigen::Vector3d mean = sum / count;
  const Eigen::Vector3d sigma = (sq / count - mean.cwiseProduct(mean)).cwiseSqrt();
  EXPECT_NEAR(sigma.x(), 0.01, 0.003);
  EXPECT_NEAR(sigma.y(), 0.01, 0.003);
  EXPECT_NEAR(sigma.z(), 0.03, 0.009);
}

TEST(SimInsDeterminism, TurnOnBiasesFollowTheSeedAndPowerOnCount) {
  auto biases = [](std::uint64_t seed, int power_ons) {
    boost::asio::io_context io;
    rig::sim::VirtualBus hub(io.get_executor());
    auto port = hub.attach();
    TestHousing housing;
    TestPower power;
    SimInsConfig c;
    c.seed = seed;
    c.accel_bias_ug = {50, 0, 0};
    c.accel_bias_repeatability_ug = 20;
    c.gyro_bias_repeatability_dph = 0.01;
    c.boot_delay = 1000ms;
    SimulatedIns node(io.get_executor(), *port, housing, power, c);
    node.start();
    auto run_until = [&](auto pred) {
      const auto end = std::chrono::steady_clock::now() + 2s;
      while (!pred() && std::chrono::steady_clock::now() < end)
        io.run_one_for(5ms);
      return pred();
    };
    for (int i = 1; i <= power_ons; ++i) {
      power.on = true;
      EXPECT_TRUE(run_until([&] { return node.truth().power_on_count == std::uint64_t(i); }));
      power.on = false;
      EXPECT_TRUE(run_until([&] { return !node.truth().powered; }));
    }
    return std::make_pair(node.truth().accel_bias_ug, node.truth().gyro_bias_dph);
  };
  const auto a = biases(7, 1), b = biases(7, 1), c = biases(8, 1), d = biases(7, 2);
  EXPECT_EQ(a.first, b.first);
  EXPECT_EQ(a.second, b.second);
  EXPECT_NE(a.first, c.first);
  EXPECT_NE(a.first, d.first);
  EXPECT_EQ(d.first, biases(7, 2).first);
  EXPECT_NEAR(a.first.x(), 50, 5 * 20);
  EXPECT_NE(a.first.x(), 50);  // the repeatability was drawn
}

}  // namespace
