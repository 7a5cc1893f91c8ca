#include <gtest/gtest.h>

#include "drivers/ins/sample_assembler.hpp"

namespace {

using namespace rig::ins;
using rig::can::Frame;

constexpr std::uint8_t N = 0x10;

std::array<Frame, 4> sample_frames(std::uint8_t counter, double heading = 10) {
  return canopen::encode_sample(
      N, canopen::make_wire_sample(canopen::quaternion_from_euler321_deg(1, 2, heading),
                                   status_bit::aligned, counter));
}

TEST(Assembler, CompleteSample) {
  SampleAssembler a(N);
  const auto frames = sample_frames(5);
  const TimePoint t0{std::chrono::seconds(100)};
  for (int i = 0; i < 3; ++i)
    EXPECT_FALSE(a.feed(frames[i], t0));
  auto s = a.feed(frames[3], t0 + std::chrono::milliseconds(1));
  ASSERT_TRUE(s);
  EXPECT_EQ(s->counter, 5);
  EXPECT_TRUE(s->aligned());
  EXPECT_NEAR(s->roll_deg, 1, 1e-6);
  EXPECT_NEAR(s->pitch_deg, 2, 1e-6);
  EXPECT_NEAR(s->heading_deg, 10, 1e-6);
  EXPECT_EQ(s->time, t0 + std::chrono::milliseconds(1));
  EXPECT_LT(s->attitude.angularDistance(canopen::quaternion_from_euler321_deg(1, 2, 10)), 1e-8);
  EXPECT_EQ(a.counters().complete, 1u);
  EXPECT_EQ(a.counters().dropped, 0u);
}

TEST(Assembler, IgnoresOtherFramesAndOtherNodes) {
  SampleAssembler a(N);
  const auto frames = sample_frames(1);
  EXPECT_FALSE(a.feed(frames[0], {}));
  EXPECT_FALSE(a.feed(Frame::standard(0x710, {0x05}), {}));
  EXPECT_FALSE(a.feed(canopen::encode_sample(0x11, {})[1], {}));  // node 0x11's frame
  EXPECT_FALSE(a.feed(frames[1], {}));
  EXPECT_FALSE(a.feed(frames[2], {}));
  EXPECT_TRUE(a.feed(frames[3], {}));
  EXPECT_EQ(a.counters().dropped, 0u);
}

TEST(Assembler, MissingFrameDropsTheSample) {
  SampleAssembler a(N);
  auto f1 = sample_frames(1);
  auto f2 = sample_frames(2);
  EXPECT_FALSE(a.feed(f1[0], {}));
  // f1[1] lost
  EXPECT_FALSE(a.feed(f1[2], {}));
  EXPECT_FALSE(a.feed(f1[3], {}));
  EXPECT_EQ(a.counters().dropped, 1u);
  EXPECT_FALSE(a.last_drop_reason().empty());
  // the next sample comes through whole
  for (int i = 0; i < 3; ++i)
    EXPECT_FALSE(a.feed(f2[i], {}));
  auto s = a.feed(f2[3], {});
  ASSERT_TRUE(s);
  EXPECT_EQ(s->counter, 2);
  EXPECT_EQ(a.counters().dropped, 1u);
  // the last frame missing: noticed when the next sample starts
  for (int i = 0; i < 3; ++i)
    EXPECT_FALSE(a.feed(f1[i], {}));
  EXPECT_FALSE(a.feed(f2[0], {}));
  EXPECT_EQ(a.counters().dropped, 2u);
  for (int i = 1; i < 3; ++i)
    EXPECT_FALSE(a.feed(f2[i], {}));
  EXPECT_TRUE(a.feed(f2[3], {}));
}

TEST(Assembler, FirstFrameMissingAndStartMidSample) {
  SampleAssembler a(N);
  auto f = sample_frames(9);
  for (int i = 1; i < 4; ++i)
    EXPECT_FALSE(a.feed(f[i], {}));
  EXPECT_EQ(a.counters().dropped, 1u);
  // a following sample without frame 0 is part of the same discarded run; the counter tells
  for (int i = 1; i < 4; ++i)
    EXPECT_FALSE(a.feed(f[i], {}));
  EXPECT_EQ(a.counters().dropped, 1u);
  for (const auto& fr : sample_frames(9))
    (void)a.feed(fr, {});
  for (const auto& fr : sample_frames(12))
    (void)a.feed(fr, {});
  EXPECT_EQ(a.counters().complete, 2u);
  EXPECT_EQ(a.counters().counter_gaps, 2u);
}

TEST(Assembler, OutOfOrderDropsTheSample) {
  SampleAssembler a(N);
  auto f = sample_frames(3);
  EXPECT_FALSE(a.feed(f[0], {}));
  EXPECT_FALSE(a.feed(f[2], {}));
  EXPECT_FALSE(a.feed(f[1], {}));
  EXPECT_FALSE(a.feed(f[3], {}));
  EXPECT_EQ(a.counters().dropped, 1u);
  EXPECT_EQ(a.counters().complete, 0u);
  EXPECT_NE(a.last_drop_reason().find("out of order"), std::string::npos);
}

TEST(Assembler, MalformedFrameDropsTheSample) {
  SampleAssembler a(N);
  auto f = sample_frames(3);
  f[2].len = 6;
  for (int i = 0; i < 4; ++i)
    EXPECT_FALSE(a.feed(f[i], {}));
  EXPECT_EQ(a.counters().dropped, 1u);
  EXPECT_EQ(a.counters().malformed_frames, 1u);
  // a quaternion that is not a rotation
  auto g = sample_frames(4);
  g[2].data.fill(0);
  g[3].data.fill(0);
  for (int i = 0; i < 4; ++i)
    EXPECT_FALSE(a.feed(g[i], {}));
  EXPECT_EQ(a.counters().dropped, 2u);
  EXPECT_NE(a.last_drop_reason().find("norm"), std::string::npos);
}

TEST(Assembler, CounterWrapAndGaps) {
  SampleAssembler a(N);
  auto feed_all = [&](std::uint8_t c) {
    std::optional<AttitudeSample> out;
    for (const auto& f : sample_frames(c))
      out = a.feed(f, {});
    return out;
  };
  ASSERT_TRUE(feed_all(254));
  ASSERT_TRUE(feed_all(255));
  ASSERT_TRUE(feed_all(0));  // wrap: no gap
  ASSERT_TRUE(feed_all(1));
  EXPECT_EQ(a.counters().counter_gaps, 0u);
  ASSERT_TRUE(feed_all(4));  // 2 and 3 missing
  EXPECT_EQ(a.counters().counter_gaps, 2u);
  ASSERT_TRUE(feed_all(2));  // 4 -> 2: 253 missing (wrapped)
  EXPECT_EQ(a.counters().counter_gaps, 2u + 253u);
  ASSERT_TRUE(feed_all(2));  // repeat
  EXPECT_EQ(a.counters().counter_repeats, 1u);
  EXPECT_EQ(a.counters().counter_gaps, 255u);
  a.reset();
  ASSERT_TRUE(feed_all(100));  // after reset no previous counter
  EXPECT_EQ(a.counters().counter_gaps, 255u);
  EXPECT_EQ(a.counters().complete, 8u);
}

}  // namespace
