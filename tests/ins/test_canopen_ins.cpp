// CanopenIns against a scripted peer on the virtual bus: answers docs/icd.md does not allow must
// give clear errors, never a hang.
#include <gtest/gtest.h>

#include <deque>

#include "drivers/ins/canopen_ins.hpp"
#include "tests/ins/virtual_bus_fixture.hpp"

namespace {

using namespace std::chrono_literals;
using namespace rig::ins;
namespace canopen = rig::ins::canopen;
using rig::can::Frame;

class ScriptedPeer : public rig::test::OnVirtualBus {
 protected:
  ScriptedPeer() : OnVirtualBus(3, "peer") {}
  std::unique_ptr<rig::can::CanBus>& peer = ins_port;
  std::unique_ptr<CanopenIns> ins;
  // For each SDO request the peer receives: the frames it answers with.
  std::deque<std::vector<Frame>> script;
  std::vector<Frame> requests;
  std::vector<InsEvent> events;

  void SetUp() override {
    int opened = 0;
    peer->open([&](rig::Result<void> r) { opened += r.ok(); });
    rig_port->open([&](rig::Result<void> r) { opened += r.ok(); });
    ASSERT_TRUE(run_until([&] { return opened == 2; }, 1s));
    peer->add_listener([this](const Frame& f, rig::can::TimePoint, rig::can::Direction d) {
      if (d != rig::can::Direction::rx || f.id != 0x610) return;
      requests.push_back(f);
      if (script.empty()) return;
      for (const auto& answer : script.front())
        peer->send(answer);
      script.pop_front();
    });
    ins = std::make_unique<CanopenIns>(io.get_executor(), *rig_port,
                                       CanopenInsConfig{.sdo_timeout = 100ms});
    ins->add_event_listener([this](const InsEvent& e) { events.push_back(e); });
  }
};

TEST_F(ScriptedPeer, NotStartedIsDisconnected) {
  auto [r, took] = timed<std::uint32_t>([&](auto h) { ins->sdo_upload(0x1018, 1, h); });
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error(), rig::Errc::disconnected);
  EXPECT_NE(r.error().message().find("start()"), std::string::npos);
}

TEST_F(ScriptedPeer, MalformedAnswerFailsAtOnce) {
  ins->start();
  Frame short_answer = canopen::encode_sdo_upload_response(0x10, 0x1018, 1, 5, 4);
  short_answer.len = 7;
  script.push_back({short_answer});
  auto [r, took] = timed<std::uint32_t>([&](auto h) { ins->sdo_upload(0x1018, 1, h); });
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error(), rig::Errc::protocol);
  EXPECT_NE(r.error().message().find("malformed"), std::string::npos) << r.error().message();
  EXPECT_LT(took, 100ms);
}

TEST_F(ScriptedPeer, WrongSizeAndWrongKindAreProtocolErrors) {
  ins->start();
  // read_pending: sub 4 is a u8; the peer answers it with 4 bytes
  for (std::uint8_t sub = 1; sub <= 3; ++sub)
    script.push_back({canopen::encode_sdo_upload_response(0x10, 0x2100, sub, 1000, 4)});
  script.push_back({canopen::encode_sdo_upload_response(0x10, 0x2100, 4, 1, 4)});
  auto [set, t1] = timed<ParameterSet>([&](auto h) { ins->read_pending(h); });
  ASSERT_FALSE(set);
  EXPECT_EQ(set.error(), rig::Errc::protocol);
  EXPECT_NE(set.error().message().find("sent 4 byte(s), ICD B has 1"), std::string::npos)
      << set.error().message();
  EXPECT_NE(set.error().message().find("pending parameter set"), std::string::npos);
  // a write answered like a read
  script.push_back({canopen::encode_sdo_upload_response(0x10, 0x1010, 1, 1, 4)});
  auto [stored, t2] = timed<void>([&](auto h) { ins->store(h); });
  ASSERT_FALSE(stored);
  EXPECT_EQ(stored.error(), rig::Errc::protocol);
  EXPECT_NE(stored.error().message().find("\"save\""), std::string::npos);
}

TEST_F(ScriptedPeer, StaleWrongObjectAnswerIsSkipped) {
  ins->start();
  script.push_back({canopen::encode_sdo_upload_response(0x10, 0x1018, 4, 99, 4),
                    canopen::encode_sdo_upload_response(0x10, 0x1018, 1, 0x1234, 4)});
  auto [r, took] = timed<std::uint32_t>([&](auto h) { ins->sdo_upload(0x1018, 1, h); });
  ASSERT_TRUE(r) << r.error().message();
  EXPECT_EQ(*r, 0x1234u);
}

TEST_F(ScriptedPeer, AbortForWrongObjectThenSilenceIsAProtocolError) {
  ins->start();
  script.push_back(
      {canopen::encode_sdo_abort(0x10, 0x1017, 0, 0x06090030, canopen::SdoChannel::response)});
  auto [r, took] = timed<void>([&](auto h) { ins->sdo_download(0x1800, 5, 20, 2, h); });
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error(), rig::Errc::protocol);
  EXPECT_NE(r.error().message().find("answered for 0x1017/00 instead of 0x1800/05"),
            std::string::npos)
      << r.error().message();
  EXPECT_GE(took, 100ms);
  EXPECT_LT(took, 1s);
}

TEST_F(ScriptedPeer, TimeoutSendsAnAbortToThePeer) {
  ins->start();
  auto [r, took] = timed<std::uint32_t>([&](auto h) { ins->sdo_upload(0x2200, 1, h); });
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error(), rig::Errc::timeout);
  ASSERT_TRUE(run_until([&] { return requests.size() == 2; }, 1s));
  auto abort = canopen::decode_sdo_request(0x10, requests[1]);
  ASSERT_TRUE(abort);
  EXPECT_EQ(abort->kind, canopen::SdoRequest::Kind::abort);
  EXPECT_EQ(abort->value, canopen::abort_code::timeout);
  EXPECT_EQ(abort->index, 0x2200);
}

TEST_F(ScriptedPeer, StopAbortsRunningAndQueuedTransfers) {
  ins->start();
  std::vector<rig::Result<std::uint32_t>> results;
  ins->sdo_upload(0x1018, 1, [&](auto r) { results.push_back(r); });
  ins->sdo_upload(0x1018, 2, [&](auto r) { results.push_back(r); });
  ins->stop();
  EXPECT_TRUE(results.empty());  // posted, not called from inside stop()
  ASSERT_TRUE(run_until([&] { return results.size() == 2; }, 1s));
  for (const auto& r : results) {
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error(), rig::Errc::aborted);
  }
}

TEST_F(ScriptedPeer, HeartbeatStatesAndEmcyWords) {
  ins->start();
  peer->send(canopen::encode_heartbeat(0x10, canopen::NmtState::stopped));
  ASSERT_TRUE(run_until([&] { return ins->node_state() == NodeState::stopped; }, 1s));
  peer->send(canopen::encode_heartbeat(0x11, canopen::NmtState::operational));  // another node
  peer->send(canopen::encode_emcy(0x10, 0x1234, 0x01));
  ASSERT_TRUE(run_until([&] { return ins->counters().emcy == 1; }, 1s));
  EXPECT_EQ(ins->node_state(), NodeState::stopped);
  EXPECT_NE(events.back().message.find("EMCY 0x1234"), std::string::npos) << events.back().message;
  // never heard again: lost after 3 x 100 ms
  ASSERT_TRUE(run_until([&] { return ins->node_state() == NodeState::lost; }, 2s));
}

TEST_F(ScriptedPeer, DroppedFramesRaiseAnEventAndCount) {
  ins->start();
  auto frames =
      canopen::encode_sample(0x10, canopen::make_wire_sample(Eigen::Quaterniond::Identity(), 1, 0));
  for (int i : {0, 2, 3})
    peer->send(frames[i]);
  for (const auto& f : canopen::encode_sample(
           0x10, canopen::make_wire_sample(Eigen::Quaterniond::Identity(), 1, 3)))
    peer->send(f);
  ASSERT_TRUE(run_until([&] { return ins->counters().samples == 1; }, 1s));
  EXPECT_EQ(ins->counters().samples_dropped, 1u);
  EXPECT_EQ(ins->latest_sample()->counter, 3);
  const bool event = std::any_of(events.begin(), events.end(), [](const InsEvent& e) {
    return e.kind == InsEvent::Kind::sample_dropped;
  });
  EXPECT_TRUE(event);
}

TEST_F(ScriptedPeer, ListenerAddedFromASampleListenerHearsTheNextSample) {
  ins->start();
  std::vector<int> first, second;
  ins->add_sample_listener([&](const AttitudeSample& s) {
    first.push_back(s.counter);
    if (first.size() == 1)
      ins->add_sample_listener([&](const AttitudeSample& t) { second.push_back(t.counter); });
  });
  for (std::uint8_t counter : {1, 2, 3})
    for (const auto& f : canopen::encode_sample(
             0x10, canopen::make_wire_sample(Eigen::Quaterniond::Identity(), 1, counter)))
      peer->send(f);
  ASSERT_TRUE(run_until([&] { return ins->counters().samples == 3; }, 1s));
  EXPECT_EQ(first, (std::vector<int>{1, 2, 3}));
  EXPECT_EQ(second, (std::vector<int>{2, 3}));  // not the sample that was being delivered
}

TEST_F(ScriptedPeer, RawImuSamplesReachTheirListenersAndAreCounted) {
  ins->start();
  std::vector<RawImuSample> raw;
  ins->add_raw_imu_listener([&](const RawImuSample& r) { raw.push_back(r); });
  int attitude = 0;
  ins->add_sample_listener([&](const AttitudeSample&) { ++attitude; });
  for (std::uint8_t i = 0; i < 4; ++i) {
    canopen::WireRawImu w;
    w.time_us = 5000u * i;
    w.counter = i;
    w.angle = {1000u * i, 0, 0};
    auto frames = canopen::encode_raw_imu(0x10, w);
    for (int k = 0; k < 4; ++k)
      if (!(i == 2 && k == 1)) peer->send(frames[k]);  // one frame of sample 2 lost
  }
  ASSERT_TRUE(run_until([&] { return ins->counters().raw_imu_samples == 3; }, 1s));
  EXPECT_EQ(ins->counters().raw_imu_dropped, 1u);
  EXPECT_EQ(ins->counters().raw_imu_gaps, 1u);
  EXPECT_EQ(ins->counters().samples_dropped, 0u);  // the attitude stream is another matter
  EXPECT_EQ(attitude, 0);
  ASSERT_EQ(raw.size(), 3u);
  EXPECT_EQ(raw[2].angle_counts[0] - raw[0].angle_counts[0], 3000);
  EXPECT_TRUE(raw[2].continuous);
  // A boot-up starts a new stretch.
  peer->send(canopen::encode_boot_up(0x10));
  canopen::WireRawImu w;
  w.time_us = 100;
  for (const auto& f : canopen::encode_raw_imu(0x10, w))
    peer->send(f);
  ASSERT_TRUE(run_until([&] { return raw.size() == 4; }, 1s));
  EXPECT_FALSE(raw[3].continuous);
}

TEST_F(ScriptedPeer, ParameterBlocksAreRangeCheckedBeforeAnythingIsSent) {
  ins->start();
  const auto& gyro = *parameter_block("gyro");
  auto values = block_from_units(gyro, {0, 0, 0, 0, 20000}, true);  // 20000 ppm on y
  auto [r, took] = timed<void>([&](auto done) { ins->write_block(gyro, values, done); });
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error(), rig::Errc::out_of_range);
  EXPECT_NE(r.error().message().find("scale_factor_y 20000 ppm is outside [-10000, 10000] ppm "
                                     "(0x2110/05); nothing was written"),
            std::string::npos)
      << r.error().message();
  EXPECT_TRUE(requests.empty());
}

TEST_F(ScriptedPeer, ParameterBlockWriteSendsEveryValueThenTheEnable) {
  ins->start();
  const auto& accel = *parameter_block("accel");
  auto values = block_from_units(accel, {100, -50, 0, 300}, true);
  for (std::size_t i = 0; i <= accel.fields.size(); ++i)
    script.push_back(
        {canopen::encode_sdo_download_response(0x10, 0x2120, static_cast<std::uint8_t>(i + 1))});
  auto [r, took] = timed<void>([&](auto done) { ins->write_block(accel, values, done); });
  ASSERT_TRUE(r) << r.error().message();
  ASSERT_EQ(requests.size(), accel.fields.size() + 1);
  EXPECT_EQ(requests[0], canopen::encode_sdo_download_request(0x10, 0x2120, 1, 100000, 4));
  EXPECT_EQ(requests[1],
            canopen::encode_sdo_download_request(0x10, 0x2120, 2, std::uint32_t(-50000), 4));
  EXPECT_EQ(requests.back(), canopen::encode_sdo_download_request(0x10, 0x2120, 13, 1, 1));
  // A refusal names the field.
  requests.clear();
  script.push_back({canopen::encode_sdo_download_response(0x10, 0x2120, 1)});
  script.push_back({canopen::encode_sdo_abort(
      0x10, 0x2120, 2, canopen::abort_code::value_out_of_range, canopen::SdoChannel::response)});
  auto [refused, t2] = timed<void>([&](auto done) { ins->write_block(accel, values, done); });
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.error().message().find("writing accelerometer calibration bias_y (0x2120/02)"),
            std::string::npos)
      << refused.error().message();
  EXPECT_EQ(requests.size(), 2u);  // stopped at the first failure
}

TEST_F(ScriptedPeer, ParameterBlockReadTakesTheDeclaredSizes) {
  ins->start();
  const auto& m = *parameter_block("misalignment");
  script.push_back({canopen::encode_sdo_upload_response(0x10, 0x2101, 1, 120000, 4)});
  script.push_back(
      {canopen::encode_sdo_upload_response(0x10, 0x2101, 2, std::uint32_t(-50000), 4)});
  script.push_back({canopen::encode_sdo_upload_response(0x10, 0x2101, 3, 200000, 4)});
  script.push_back({canopen::encode_sdo_upload_response(0x10, 0x2101, 4, 1, 1)});
  auto [r, took] =
      timed<BlockValues>([&](auto done) { ins->read_block(m, BlockSet::active, done); });
  ASSERT_TRUE(r) << r.error().message();
  EXPECT_EQ(*r, (BlockValues{{120000, -50000, 200000}, true}));
  script.push_back({canopen::encode_sdo_upload_response(0x10, 0x2100, 5, 0xBF8B4A65u, 4)});
  auto [crc, t2] = timed<std::uint32_t>([&](auto done) { ins->read_block_crc(m, done); });
  ASSERT_TRUE(crc);
  EXPECT_EQ(*crc, block_crc(*r));
  // A value of the wrong size is a protocol error naming the block.
  script.push_back({canopen::encode_sdo_upload_response(0x10, 0x2110, 1, 7, 2)});
  const auto& gyro = *parameter_block("gyro");
  auto [bad, t3] =
      timed<BlockValues>([&](auto done) { ins->read_block(gyro, BlockSet::pending, done); });
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error(), rig::Errc::protocol);
  EXPECT_NE(bad.error().message().find("gyro calibration"), std::string::npos)
      << bad.error().message();
}

}  // namespace
