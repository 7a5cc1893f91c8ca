// The raw IMU set (docs/icd.md §B): its frames, the assembler that builds and unwraps samples,
// and the declared parameter blocks of the object dictionary.
#include <gtest/gtest.h>
#include <zlib.h>

#include <random>

#include "drivers/ins/canopen_codec.hpp"
#include "drivers/ins/raw_imu_assembler.hpp"

namespace {

using namespace rig::ins;
using namespace rig::ins::canopen;
using rig::can::Frame;

constexpr std::uint8_t N = 0x10;

WireRawImu wire(std::uint32_t time_us, std::uint8_t counter, std::uint32_t angle = 0,
                std::uint32_t velocity = 0) {
  WireRawImu w;
  w.time_us = time_us;
  w.counter = counter;
  w.status = raw_status_bit::gyro_calibration_applied;
  w.temperature = 2512;
  w.angle = {angle, 2 * angle, 3 * angle};
  w.velocity = {velocity, 0, 0u - velocity};
  return w;
}

TEST(RawImuCodec, WorkedExampleAndRoundTrip) {
  const auto frames = encode_raw_imu(N, {.time_us = 5000,
                                         .counter = 1,
                                         .status = 0x03,
                                         .temperature = 2512,
                                         .angle = {1, 2, 3},
                                         .velocity = {4, 5, 6}});
  EXPECT_EQ(frames[0], Frame::standard(0x1D0, {0x88, 0x13, 0, 0, 0x01, 0x03, 0xD0, 0x09}));
  EXPECT_EQ(frames[1], Frame::standard(0x2D0, {1, 0, 0, 0, 2, 0, 0, 0}));
  EXPECT_EQ(frames[2], Frame::standard(0x3D0, {3, 0, 0, 0, 4, 0, 0, 0}));
  EXPECT_EQ(frames[3], Frame::standard(0x4D0, {5, 0, 0, 0, 6, 0, 0, 0}));
  for (int k = 0; k < 4; ++k)
    EXPECT_EQ(raw_imu_index(N, frames[k]), k);
  EXPECT_FALSE(raw_imu_index(N, Frame::standard(0x190, {})));
  EXPECT_FALSE(raw_imu_index(N, Frame::standard(0x1C1, {})));  // another node's
  auto h = decode_raw_imu_header(N, frames[0]);
  ASSERT_TRUE(h);
  EXPECT_EQ(h->time_us, 5000u);
  EXPECT_EQ(h->temperature, 2512);
  auto p = decode_raw_imu_pair(N, 2, frames[2]);
  ASSERT_TRUE(p);
  EXPECT_EQ(p->first, 3u);
  EXPECT_EQ(p->second, 4u);
  // Negative temperature, reserved status bits, wrong id / length.
  auto cold = encode_raw_imu(N, {.temperature = -4000});
  EXPECT_EQ(decode_raw_imu_header(N, cold[0])->temperature, -4000);
  Frame reserved = frames[0];
  reserved.data[5] = 0x80;
  auto bad = decode_raw_imu_header(N, reserved);
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message().find("reserved bits"), std::string::npos);
  EXPECT_FALSE(decode_raw_imu_pair(N, 1, frames[2]));
  EXPECT_FALSE(decode_raw_imu_pair(N, 4, frames[2]));
  Frame short_frame = frames[1];
  short_frame.len = 7;
  EXPECT_FALSE(decode_raw_imu_pair(N, 1, short_frame));
  // The identifiers collide with none of the node's others.
  for (std::uint32_t base : raw_imu_base)
    for (std::uint32_t other : {0x000u, emcy_base, pdo_base[0], pdo_base[1], pdo_base[2],
                                pdo_base[3], sdo_response_base, sdo_request_base, heartbeat_base})
      for (std::uint8_t node = 1; node <= 127; ++node)
        EXPECT_NE(base + node, other + node) << base;
}

TEST(RawImuAssembler, CompleteSamplesAndUnwrappedTotals) {
  RawImuAssembler a(N);
  const TimePoint t0{std::chrono::seconds(5)};
  // Totals that wrap: start near 2^32, step by +1e6 (angle) / -3e5 (velocity) counts.
  std::uint32_t angle = 0xFFFFFFFFu - 1'500'000, velocity = 200'000;
  std::optional<RawImuSample> first, last;
  for (std::uint32_t i = 0; i < 5; ++i) {
    const auto frames = encode_raw_imu(N, wire(0xFFFFF000u + 5000 * i, std::uint8_t(i),
                                               angle + 1'000'000 * i, velocity - 300'000 * i));
    for (int k = 0; k < 3; ++k)
      EXPECT_FALSE(a.feed(frames[k], t0));
    auto s = a.feed(frames[3], t0);
    ASSERT_TRUE(s);
    EXPECT_EQ(s->continuous, i > 0);
    if (!first) first = s;
    last = s;
  }
  EXPECT_EQ(last->ins_time_us - first->ins_time_us, 20000u);  // the time wrapped too
  EXPECT_EQ(last->angle_counts[0] - first->angle_counts[0], 4'000'000);
  EXPECT_EQ(last->angle_counts[2] - first->angle_counts[2], 12'000'000);
  EXPECT_EQ(last->velocity_counts[0] - first->velocity_counts[0], -1'200'000);
  EXPECT_EQ(last->velocity_counts[2] - first->velocity_counts[2], 1'200'000);
  EXPECT_NEAR((last->angle_rad() - first->angle_rad()).x(), 4e-3, 1e-15);
  EXPECT_NEAR((last->velocity_mps() - first->velocity_mps()).x(), -0.12, 1e-15);
  EXPECT_NEAR(last->temperature_c, 25.12, 1e-12);
  EXPECT_EQ(last->status, raw_status_bit::gyro_calibration_applied);
  EXPECT_EQ(a.counters().complete, 5u);
  EXPECT_EQ(a.counters().breaks, 0u);
}

TEST(RawImuAssembler, LostFramesLoseSamplesNotAngle) {
  RawImuAssembler a(N);
  std::optional<RawImuSample> first, last;
  for (std::uint32_t i = 0; i < 10; ++i) {
    const auto frames = encode_raw_imu(N, wire(5000 * i, std::uint8_t(i), 77'000 * i, 10 * i));
    for (int k = 0; k < 4; ++k) {
      if ((i == 3 && k == 2) || i == 6) continue;  // a frame of sample 3, all of sample 6 lost
      if (auto s = a.feed(frames[k], {})) {
        EXPECT_EQ(s->continuous, first.has_value());
        if (!first) first = s;
        last = s;
      }
    }
  }
  EXPECT_EQ(a.counters().complete, 8u);
  EXPECT_EQ(a.counters().dropped, 1u);       // sample 3: frame 0x3D0 missing
  EXPECT_EQ(a.counters().counter_gaps, 2u);  // 3 and 6 missing by the counter
  EXPECT_EQ(last->angle_counts[0] - first->angle_counts[0], 9 * 77'000);  // nothing lost
  EXPECT_EQ(last->ins_time_us - first->ins_time_us, 45'000u);
  EXPECT_NE(a.last_drop_reason().find("0x3D0"), std::string::npos) << a.last_drop_reason();
}

TEST(RawImuAssembler, GapsJumpsBackAndResetAreBreaks) {
  RawImuAssembler a(N, std::chrono::milliseconds(100));
  auto feed = [&](const WireRawImu& w) {
    std::optional<RawImuSample> out;
    for (const auto& f : encode_raw_imu(N, w))
      if (auto s = a.feed(f, {})) out = s;
    return out;
  };
  EXPECT_FALSE(feed(wire(0, 0, 10))->continuous);
  EXPECT_TRUE(feed(wire(100'000, 1, 20))->continuous);  // exactly max_gap
  auto gap = feed(wire(200'001, 2, 30));                // 100.001 ms
  EXPECT_FALSE(gap->continuous);
  EXPECT_EQ(gap->angle_counts[0], 30);                   // taken as it comes
  EXPECT_FALSE(feed(wire(150'000, 3, 40))->continuous);  // back in time: a reboot
  EXPECT_FALSE(feed(wire(150'000, 4, 40))->continuous);  // the same time again
  a.reset();
  EXPECT_FALSE(feed(wire(155'000, 5, 50))->continuous);
  EXPECT_TRUE(feed(wire(160'000, 6, 60))->continuous);
  EXPECT_EQ(a.counters().breaks, 3u);  // the reset forgets, it is not counted
}

TEST(RawImuAssembler, OutOfOrderAndMalformed) {
  RawImuAssembler a(N);
  auto frames = encode_raw_imu(N, wire(0, 0));
  EXPECT_FALSE(a.feed(frames[0], {}));
  EXPECT_FALSE(a.feed(frames[2], {}));  // out of order
  EXPECT_FALSE(a.feed(frames[1], {}));  // discarded until the next first frame
  EXPECT_FALSE(a.feed(frames[3], {}));
  EXPECT_EQ(a.counters().dropped, 1u);
  Frame bad = frames[0];
  bad.data[5] = 0xFF;
  EXPECT_FALSE(a.feed(bad, {}));
  EXPECT_EQ(a.counters().malformed_frames, 1u);
  for (const auto& f : frames)
    (void)a.feed(f, {});
  EXPECT_EQ(a.counters().complete, 1u);
  // Any frame: never a crash.
  std::mt19937_64 rng(5);
  for (int i = 0; i < 20000; ++i) {
    Frame f;
    f.id = raw_imu_base[rng() % 4] + (rng() % 3 == 0 ? 0x11 : N);
    f.len = static_cast<std::uint8_t>(rng() % 12);
    f.remote = rng() % 13 == 0;
    for (auto& b : f.data)
      b = static_cast<std::uint8_t>(rng());
    (void)a.feed(f, {});
  }
}

// ---- parameter blocks ----

TEST(ParameterBlocks, TheDeclaredBlocks) {
  const auto& blocks = parameter_blocks();
  ASSERT_EQ(blocks.size(), 3u);
  const auto& m = *parameter_block("misalignment");
  EXPECT_EQ(m.pending_index, 0x2100);
  EXPECT_EQ(m.active_index, 0x2101);
  EXPECT_EQ(m.enable_sub, 4);
  EXPECT_EQ(m.crc_sub, 5);
  EXPECT_EQ(m.crc_emcy, emcy_stored_parameters_crc);
  const auto& g = *parameter_block("gyro");
  EXPECT_EQ(g.pending_index, 0x2110);
  EXPECT_EQ(g.fields.size(), 15u);
  EXPECT_EQ(g.enable_sub, 16);
  EXPECT_EQ(g.crc_sub, 17);
  EXPECT_EQ(g.fields[9].name, "misalignment_xy");
  EXPECT_EQ(g.fields[9].sub, 10);
  const auto& a = *parameter_block("accel");
  EXPECT_EQ(a.pending_index, 0x2120);
  EXPECT_EQ(a.fields.size(), 12u);
  EXPECT_EQ(a.crc_sub, 14);
  EXPECT_EQ(a.fields[0].unit, "ug");
  EXPECT_EQ(parameter_block_at(0x2111), &g);
  EXPECT_EQ(parameter_block_at(0x2120), &a);
  EXPECT_EQ(parameter_block_at(0x2200), nullptr);
  EXPECT_EQ(parameter_block("nope"), nullptr);
  for (const auto& b : blocks)
    for (std::size_t i = 0; i < b.fields.size(); ++i)
      EXPECT_EQ(b.fields[i].sub, i + 1);
}

TEST(ParameterBlocks, UnitsRangesAndCrc) {
  const auto& g = *parameter_block("gyro");
  auto v = block_from_units(g, {0.004, 0, 0, 12.5, 0, 0, 0, 0, 0, 35, 0, 0, 0, 0, 0}, true);
  EXPECT_EQ(v.values[0], 4000);
  EXPECT_EQ(v.values[3], 12500);
  EXPECT_EQ(v.values[9], 35000);
  EXPECT_FALSE(range_problem(g, v));
  EXPECT_NEAR(block_to_units(g, v)[3], 12.5, 1e-12);
  auto far = block_from_units(g, {2000}, false);
  auto problem = range_problem(g, far);
  ASSERT_TRUE(problem);
  EXPECT_EQ(*problem,
            "gyro calibration bias_x 2000 deg/h is outside [-1000, 1000] deg/h (0x2110/01)");
  EXPECT_EQ(block_from_units(g, {1e12}, false).values[0], INT32_MAX);  // saturated, still out
  EXPECT_TRUE(range_problem(g, BlockValues{{1, 2}, false}));           // wrong size
  // The CRC: zlib crc32 of the values (i32 little-endian) and the enable byte.
  unsigned char zeros[61] = {};
  EXPECT_EQ(block_crc(default_values(g)), crc32(0, zeros, 61));
  EXPECT_EQ(block_crc(default_values(g)), 0xDCDD7536u);
  // The misalignment block is 0x2100 as before: the same CRC as parameter_crc.
  const auto& m = *parameter_block("misalignment");
  auto set = block_from_units(m, {0.12, -0.05, 0.2}, true);
  EXPECT_EQ(block_crc(set), parameter_crc(120000, -50000, 200000, 1));
  EXPECT_EQ(block_crc(set), 0xBF8B4A65u);
  EXPECT_EQ(block_text(m, set), "(roll 0.12 deg, pitch -0.05 deg, yaw 0.2 deg, enabled)");
}

}  // namespace
