#include <fmt/format.h>
#include <gtest/gtest.h>
#include <zlib.h>

#include <cmath>
#include <random>

#include "drivers/ins/canopen_codec.hpp"

namespace {

using namespace rig::ins;
using namespace rig::ins::canopen;
using rig::can::Frame;

constexpr std::uint8_t N = 0x10;

Frame bytes(std::uint32_t id, std::initializer_list<std::uint8_t> b) {
  return Frame::standard(id, b);
}

TEST(Codec, UnitsRoundAndSaturate) {
  EXPECT_EQ(to_micro_deg(0.12), 120000);
  EXPECT_EQ(to_micro_deg(-0.05), -50000);
  EXPECT_EQ(to_micro_deg(1e9), INT32_MAX);
  EXPECT_EQ(to_micro_deg(-1e9), INT32_MIN);
  EXPECT_EQ(to_micro_deg(std::nan("")), 0);
  EXPECT_DOUBLE_EQ(from_micro_deg(120000), 0.12);
  EXPECT_EQ(quaternion_to_wire(1.0), 1073741824);
  EXPECT_EQ(quaternion_to_wire(0.5), 1 << 29);
  EXPECT_EQ(quaternion_to_wire(-2.5), INT32_MIN);
  EXPECT_DOUBLE_EQ(quaternion_from_wire(1 << 29), 0.5);
}

TEST(Codec, NmtRoundTripAndMalformed) {
  const Frame f = encode_nmt(NmtCommand::reset_node, N);
  EXPECT_EQ(f, bytes(0x000, {0x81, 0x10}));
  auto m = decode_nmt(f);
  ASSERT_TRUE(m);
  EXPECT_EQ(m->command, NmtCommand::reset_node);
  EXPECT_EQ(m->node, N);
  for (auto c : {NmtCommand::start, NmtCommand::stop, NmtCommand::pre_operational,
                 NmtCommand::reset_communication}) {
    auto r = decode_nmt(encode_nmt(c, 0));
    ASSERT_TRUE(r);
    EXPECT_EQ(r->command, c);
  }
  EXPECT_FALSE(decode_nmt(bytes(0x000, {0x03, 0x10})));
  EXPECT_FALSE(decode_nmt(bytes(0x000, {0x01})));
  EXPECT_FALSE(decode_nmt(bytes(0x001, {0x01, 0x10})));
  EXPECT_FALSE(decode_nmt(bytes(0x000, {0x01, 0x80})));
  auto bad = decode_nmt(bytes(0x000, {0x03, 0x10}));
  EXPECT_EQ(bad.error(), rig::Errc::protocol);
  EXPECT_NE(bad.error().message().find("0x03"), std::string::npos);
}

TEST(Codec, HeartbeatAndBootUp) {
  EXPECT_EQ(encode_boot_up(N), bytes(0x710, {0x00}));
  EXPECT_EQ(encode_heartbeat(N, NmtState::operational), bytes(0x710, {0x05}));
  for (auto s :
       {NmtState::boot_up, NmtState::stopped, NmtState::operational, NmtState::pre_operational}) {
    auto h = decode_heartbeat(encode_heartbeat(0x7F, s));
    ASSERT_TRUE(h);
    EXPECT_EQ(h->node, 0x7F);
    EXPECT_EQ(h->state, s);
  }
  EXPECT_TRUE(decode_heartbeat(encode_boot_up(N))->boot_up());
  EXPECT_FALSE(decode_heartbeat(bytes(0x710, {0x06})));
  EXPECT_FALSE(decode_heartbeat(bytes(0x710, {0x05, 0x00})));
  EXPECT_FALSE(decode_heartbeat(bytes(0x710, {})));
  EXPECT_FALSE(decode_heartbeat(bytes(0x700, {0x05})));
  EXPECT_FALSE(decode_heartbeat(bytes(0x780, {0x05})));
  Frame rtr = bytes(0x710, {0x05});
  rtr.remote = true;
  EXPECT_FALSE(decode_heartbeat(rtr));
}

TEST(Codec, Emcy) {
  EXPECT_EQ(encode_emcy(N, 0x5530, 0x01), bytes(0x090, {0x30, 0x55, 0x01, 0, 0, 0, 0, 0}));
  auto e = decode_emcy(encode_emcy(N, 0x5000, 0x81));
  ASSERT_TRUE(e);
  EXPECT_EQ(e->node, N);
  EXPECT_EQ(e->code, 0x5000);
  EXPECT_EQ(e->error_register, 0x81);
  EXPECT_FALSE(decode_emcy(bytes(0x090, {0x30, 0x55, 0x01, 0, 0, 0, 0})));
  EXPECT_FALSE(decode_emcy(bytes(0x090, {0x30, 0x55, 0x01, 0, 0, 0, 0, 1})));
  EXPECT_FALSE(decode_emcy(bytes(0x080, {0x30, 0x55, 0x01, 0, 0, 0, 0, 0})));
  EXPECT_NE(describe_emcy(0x5530).find("CRC"), std::string::npos);
  EXPECT_EQ(describe_emcy(0x5000), "sensor fault");
  EXPECT_EQ(describe_emcy(0x1234), "EMCY 0x1234 (not defined by ICD B)");
}

TEST(Codec, SampleRoundTripRandom) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int i = 0; i < 500; ++i) {
    Eigen::Quaterniond q(u(rng), u(rng), u(rng), u(rng));
    if (q.norm() < 0.1) continue;
    q.normalize();
    const auto w = make_wire_sample(q, 0x05, static_cast<std::uint8_t>(i));
    EXPECT_GE(w.qw, 0);
    EXPECT_GE(w.heading, 0);
    EXPECT_LT(w.heading, 360'000'000);
    EXPECT_GT(w.roll, -180'000'000);
    EXPECT_LE(w.roll, 180'000'000);
    const auto frames = encode_sample(N, w);
    EXPECT_EQ(frames[0].id, 0x190u);
    EXPECT_EQ(frames[1].id, 0x290u);
    EXPECT_EQ(frames[2].id, 0x390u);
    EXPECT_EQ(frames[3].id, 0x490u);
    WireSample back;
    auto rp = decode_roll_pitch(N, frames[0]);
    auto hs = decode_heading_status(N, frames[1]);
    auto wx = decode_quaternion_wx(N, frames[2]);
    auto yz = decode_quaternion_yz(N, frames[3]);
    ASSERT_TRUE(rp && hs && wx && yz);
    back = {rp->roll, rp->pitch, hs->heading, hs->status, hs->counter,
            wx->qw,   wx->qx,    yz->qy,      yz->qz};
    EXPECT_EQ(back, w);
    auto s = to_attitude_sample(back, {});
    ASSERT_TRUE(s);
    EXPECT_LT(s->attitude.angularDistance(q), 1e-8);
    // the Euler angles describe the same rotation
    const auto qe = quaternion_from_euler321_deg(s->roll_deg, s->pitch_deg, s->heading_deg);
    EXPECT_LT(qe.angularDistance(q), 1e-6);
  }
}

TEST(Codec, EulerConventionPinned) {
  // heading 30, pitch 10, roll 5 (Rz * Ry * Rx)
  const auto q = quaternion_from_euler321_deg(5, 10, 30);
  const Eigen::Vector3d nose = q * Eigen::Vector3d::UnitX();
  EXPECT_GT(nose.y(), 0);  // heading clockwise from north: towards east
  EXPECT_LT(nose.z(), 0);  // nose up: towards -down
  const auto e = euler321_deg(q);
  EXPECT_NEAR(e[0], 5, 1e-9);
  EXPECT_NEAR(e[1], 10, 1e-9);
  EXPECT_NEAR(e[2], 30, 1e-9);
  EXPECT_NEAR(euler321_deg(quaternion_from_euler321_deg(180, 0, -10))[0], 180, 1e-9);
  EXPECT_NEAR(euler321_deg(quaternion_from_euler321_deg(180, 0, -10))[2], 350, 1e-9);
  const auto w = make_wire_sample(quaternion_from_euler321_deg(-180, 0, 0), 0, 0);
  EXPECT_EQ(w.roll, 180'000'000);
}

TEST(Codec, SampleFramesMalformed) {
  auto frames = encode_sample(N, make_wire_sample(Eigen::Quaterniond::Identity(), 1, 0));
  EXPECT_FALSE(decode_roll_pitch(N, frames[1]));  // wrong id
  EXPECT_FALSE(decode_roll_pitch(0x11, frames[0]));
  auto short_frame = frames[0];
  short_frame.len = 7;
  EXPECT_FALSE(decode_roll_pitch(N, short_frame));
  auto ext = frames[2];
  ext.extended = true;
  EXPECT_FALSE(decode_quaternion_wx(N, ext));
  auto reserved = frames[1];
  reserved.data[7] = 1;
  EXPECT_FALSE(decode_heading_status(N, reserved));
  auto heading = frames[1];
  heading.data[0] = 0x00;
  heading.data[1] = 0xA3;
  heading.data[2] = 0x75;
  heading.data[3] = 0x15;  // 360'000'000 = 0x15752A00 -> 0x1575A300 > 360e6
  EXPECT_FALSE(decode_heading_status(N, heading));
  WireSample zero;  // quaternion 0: not a rotation
  auto s = to_attitude_sample(zero, {});
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().message().find("norm"), std::string::npos);
  EXPECT_EQ(pdo_index(N, frames[3]), 3);
  EXPECT_EQ(pdo_index(N, bytes(0x590, {})), std::nullopt);
}

TEST(Codec, SdoWorkedExamples) {
  EXPECT_EQ(encode_sdo_upload_request(N, 0x1018, 4),
            bytes(0x610, {0x40, 0x18, 0x10, 0x04, 0, 0, 0, 0}));
  EXPECT_EQ(encode_sdo_download_request(N, 0x2100, 1, 120000, 4),
            bytes(0x610, {0x23, 0x00, 0x21, 0x01, 0xC0, 0xD4, 0x01, 0x00}));
  EXPECT_EQ(encode_sdo_download_request(N, 0x2100, 4, 0x101, 1),
            bytes(0x610, {0x2F, 0x00, 0x21, 0x04, 0x01, 0, 0, 0}));
  EXPECT_EQ(encode_sdo_download_request(N, 0x1017, 0, 100, 2),
            bytes(0x610, {0x2B, 0x17, 0x10, 0x00, 100, 0, 0, 0}));
  EXPECT_EQ(encode_sdo_upload_response(N, 0x2100, 4, 1, 1),
            bytes(0x590, {0x4F, 0x00, 0x21, 0x04, 0x01, 0, 0, 0}));
  EXPECT_EQ(encode_sdo_download_response(N, 0x1010, 1),
            bytes(0x590, {0x60, 0x10, 0x10, 0x01, 0, 0, 0, 0}));
  EXPECT_EQ(encode_sdo_abort(N, 0x2100, 5, 0x06010002, SdoChannel::response),
            bytes(0x590, {0x80, 0x00, 0x21, 0x05, 0x02, 0x00, 0x01, 0x06}));
  EXPECT_EQ(encode_sdo_abort(N, 0x2100, 5, 0x05040000, SdoChannel::request).id, 0x610u);
}

TEST(Codec, SdoRequestRoundTrip) {
  for (std::uint8_t size = 1; size <= 4; ++size) {
    auto r = decode_sdo_request(N, encode_sdo_download_request(N, 0x2200, 1, 0xA1B2C3D4, size));
    ASSERT_TRUE(r);
    EXPECT_EQ(r->kind, SdoRequest::Kind::download);
    EXPECT_EQ(r->index, 0x2200);
    EXPECT_EQ(r->sub, 1);
    EXPECT_EQ(r->size, size);
    EXPECT_EQ(r->value, size == 4 ? 0xA1B2C3D4u : 0xA1B2C3D4u & ((1u << (8 * size)) - 1));
  }
  auto up = decode_sdo_request(N, encode_sdo_upload_request(N, 0x1018, 3));
  ASSERT_TRUE(up);
  EXPECT_EQ(up->kind, SdoRequest::Kind::upload);
  EXPECT_EQ(up->index, 0x1018);
  EXPECT_EQ(up->sub, 3);
  auto ab = decode_sdo_request(N, encode_sdo_abort(N, 0x1018, 3, 0x05040000, SdoChannel::request));
  ASSERT_TRUE(ab);
  EXPECT_EQ(ab->kind, SdoRequest::Kind::abort);
  EXPECT_EQ(ab->value, 0x05040000u);
}

TEST(Codec, SdoRequestMalformed) {
  auto bad_cs = bytes(0x610, {0x21, 0x00, 0x21, 0x01, 0, 0, 0, 0});
  auto r = decode_sdo_request(N, bad_cs);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message().find("0x21"), std::string::npos);
  auto abort = sdo_abort_for_bad_request(N, bad_cs);
  ASSERT_TRUE(abort);
  EXPECT_EQ(*abort, bytes(0x590, {0x80, 0x00, 0x21, 0x01, 0x01, 0x00, 0x04, 0x05}));
  EXPECT_FALSE(decode_sdo_request(N, bytes(0x610, {0x40, 0x00, 0x21})));
  EXPECT_FALSE(sdo_abort_for_bad_request(N, bytes(0x610, {0x40, 0x00, 0x21})));
  EXPECT_TRUE(sdo_abort_for_bad_request(N, bytes(0x610, {0x40, 0x00, 0x21, 0x01})));
  EXPECT_FALSE(decode_sdo_request(N, bytes(0x611, {0x40, 0, 0x21, 1, 0, 0, 0, 0})));
  EXPECT_FALSE(decode_sdo_request(N, bytes(0x590, {0x40, 0, 0x21, 1, 0, 0, 0, 0})));
  EXPECT_FALSE(decode_sdo_request(N, bytes(0x610, {0x22, 0, 0x21, 1, 0, 0, 0, 0})));
  EXPECT_FALSE(decode_sdo_request(N, bytes(0x610, {0x60, 0, 0x21, 1, 0, 0, 0, 0})));
}

TEST(Codec, SdoResponseRoundTripAndMalformed) {
  for (std::uint8_t size = 1; size <= 4; ++size) {
    auto r = decode_sdo_response(N, encode_sdo_upload_response(N, 0x1018, 4, 0xFFFFFFFF, size));
    ASSERT_TRUE(r);
    EXPECT_EQ(r->kind, SdoResponse::Kind::upload);
    EXPECT_EQ(r->size, size);
    EXPECT_EQ(r->value, size == 4 ? 0xFFFFFFFFu : (1u << (8 * size)) - 1);
  }
  auto d = decode_sdo_response(N, encode_sdo_download_response(N, 0x1010, 1));
  ASSERT_TRUE(d);
  EXPECT_EQ(d->kind, SdoResponse::Kind::download);
  EXPECT_EQ(d->index, 0x1010);
  auto a = decode_sdo_response(N, encode_sdo_abort(N, 0x1010, 1, 0x08000020, SdoChannel::response));
  ASSERT_TRUE(a);
  EXPECT_EQ(a->kind, SdoResponse::Kind::abort);
  EXPECT_EQ(a->value, 0x08000020u);
  EXPECT_FALSE(decode_sdo_response(N, bytes(0x590, {0x42, 0x18, 0x10, 4, 1, 2, 3, 4})));
  EXPECT_FALSE(decode_sdo_response(N, bytes(0x590, {0x43, 0x18, 0x10, 4, 1, 2, 3})));
  EXPECT_FALSE(decode_sdo_response(N, bytes(0x610, {0x43, 0x18, 0x10, 4, 1, 2, 3, 4})));
  EXPECT_FALSE(decode_sdo_response(N, bytes(0x590, {})));
}

TEST(Codec, EveryAbortCodeDescribed) {
  const std::pair<std::uint32_t, const char*> codes[] = {
      {0x05040000, "timed out"},   {0x05040001, "command specifier"},
      {0x06010002, "read-only"},   {0x06020000, "does not exist"},
      {0x06070010, "length"},      {0x06090011, "sub-index does not exist"},
      {0x06090030, "value range"}, {0x08000020, "cannot be stored"}};
  for (auto [code, words] : codes) {
    const std::string d = describe_abort(code);
    EXPECT_NE(d.find(words), std::string::npos) << d;
    EXPECT_NE(d.find(fmt::format("0x{:08X}", code)), std::string::npos) << d;
    EXPECT_EQ(d.find("unknown abort"), std::string::npos) << d;
  }
  EXPECT_EQ(describe_abort(0x12345678), "unknown abort 0x12345678");
  EXPECT_EQ(describe_abort(0), "unknown abort 0x00000000");
}

TEST(Codec, ParameterCrcIsZlibCrc32) {
  unsigned char zeros[13] = {};
  EXPECT_EQ(parameter_crc(0, 0, 0, 0), crc32(0, zeros, 13));
  unsigned char set[13] = {0xC0, 0xD4, 0x01, 0x00,  // 120000
                           0xB0, 0x3C, 0xFF, 0xFF,  // -50000
                           0x40, 0x0D, 0x03, 0x00,  // 200000
                           0x01};
  EXPECT_EQ(parameter_crc(120000, -50000, 200000, 1), crc32(0, set, 13));
  EXPECT_EQ(expected_crc({.roll_deg = 0.12, .pitch_deg = -0.05, .yaw_deg = 0.2, .enabled = true}),
            crc32(0, set, 13));
  EXPECT_NE(parameter_crc(120000, -50000, 200000, 0), parameter_crc(120000, -50000, 200000, 1));
}

// Every decoder on random garbage: an error or a value, never a crash.
TEST(Codec, RandomFramesNeverCrash) {
  std::mt19937_64 rng(11);
  for (int i = 0; i < 20000; ++i) {
    Frame f;
    f.id = static_cast<std::uint32_t>(rng() % 0x800);
    if (i % 3 == 0)
      f.id = std::array<std::uint32_t, 6>{0x000, 0x090, 0x190, 0x290, 0x590, 0x610}[i % 6];
    f.len = static_cast<std::uint8_t>(rng() % 16);  // beyond 8 too: must not read past the array
    f.extended = rng() % 17 == 0;
    f.remote = rng() % 19 == 0;
    for (auto& b : f.data)
      b = static_cast<std::uint8_t>(rng());
    (void)decode_nmt(f);
    (void)decode_heartbeat(f);
    (void)decode_emcy(f);
    (void)decode_roll_pitch(N, f);
    (void)decode_heading_status(N, f);
    (void)decode_quaternion_wx(N, f);
    (void)decode_quaternion_yz(N, f);
    (void)decode_sdo_request(N, f);
    (void)decode_sdo_response(N, f);
    (void)sdo_abort_for_bad_request(N, f);
  }
}

}  // namespace

namespace {
TEST(Codec, EulerSingularityAtPitch90) {
  using namespace rig::ins::canopen;
  for (double pitch : {90.0, -90.0}) {
    const auto q = quaternion_from_euler321_deg(30, pitch, 100);
    const auto e = euler321_deg(q);
    EXPECT_EQ(e[0], 0);
    EXPECT_NEAR(e[1], pitch, 1e-6);
    EXPECT_NEAR(e[2], pitch > 0 ? 70 : 130, 1e-6);
    EXPECT_LT(quaternion_from_euler321_deg(e[0], e[1], e[2]).angularDistance(q), 1e-6);
  }
}
}  // namespace
