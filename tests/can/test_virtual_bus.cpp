#include <gtest/gtest.h>

#include <boost/asio/io_context.hpp>

#include "sim/can/virtual_bus.hpp"
#include "tests/can/wait.hpp"

using namespace rig::can;
using rig::sim::VirtualBus;
using rig::test::run_until;

namespace {

struct Seen {
  std::vector<Frame> rx, tx;
  void attach(CanBus& bus) {
    bus.add_listener([this](const Frame& f, TimePoint, Direction d) {
      (d == Direction::rx ? rx : tx).push_back(f);
    });
  }
};

struct VirtualBusTest : ::testing::Test {
  boost::asio::io_context io;
  VirtualBus bus{io.get_executor(), 7};
  std::unique_ptr<CanBus> a = bus.attach("vcan0", "a");
  std::unique_ptr<CanBus> b = bus.attach("vcan0", "b");
  std::unique_ptr<CanBus> c = bus.attach();
  Seen sa, sb, sc;

  void SetUp() override {
    sa.attach(*a);
    sb.attach(*b);
    sc.attach(*c);
    int opened = 0;
    for (auto* p : {a.get(), b.get(), c.get()})
      p->open([&](rig::Result<void> r) { opened += r.ok(); });
    ASSERT_TRUE(run_until(io, [&] { return opened == 3; }));
  }
};

}  // namespace

TEST_F(VirtualBusTest, FrameReachesEveryOtherPortAndSenderSeesTx) {
  EXPECT_EQ(c->name(), "vcan0");
  EXPECT_EQ(bus.port_labels(), (std::vector<std::string>{"a", "b", "port3"}));
  const auto f = Frame::standard(0x190, {1, 2, 3});
  a->send(f);
  EXPECT_TRUE(sa.tx.empty()) << "delivery must be asynchronous";
  EXPECT_TRUE(sb.rx.empty());
  ASSERT_TRUE(run_until(io, [&] { return sb.rx.size() == 1 && sc.rx.size() == 1; }));
  EXPECT_EQ(sb.rx[0], f);
  EXPECT_EQ(sc.rx[0], f);
  ASSERT_EQ(sa.tx.size(), 1u);
  EXPECT_TRUE(sa.rx.empty());
  EXPECT_EQ(a->counters().tx_frames, 1u);
  EXPECT_EQ(b->counters().rx_frames, 1u);
  EXPECT_EQ(bus.counters().deliveries, 2u);
}

TEST_F(VirtualBusTest, OrderIsKept) {
  for (std::uint8_t i = 0; i < 50; ++i)
    a->send(Frame::standard(0x100 + i, {i}));
  ASSERT_TRUE(run_until(io, [&] { return sb.rx.size() == 50; }));
  for (std::uint8_t i = 0; i < 50; ++i)
    EXPECT_EQ(sb.rx[i].data[0], i);
}

TEST_F(VirtualBusTest, FiltersAndClosedPorts) {
  b->set_filters({{.id = 0x180, .mask = 0x780}});
  c->close();
  a->send(Frame::standard(0x190, {1}));
  a->send(Frame::standard(0x290, {2}));
  a->send(Frame::standard(0x18F, {3}));
  ASSERT_TRUE(run_until(io, [&] { return sa.tx.size() == 3; }));
  ASSERT_TRUE(run_until(io, [&] { return sb.rx.size() == 2; }));
  EXPECT_EQ(sb.rx[0].data[0], 1);
  EXPECT_EQ(sb.rx[1].data[0], 3);
  EXPECT_TRUE(sc.rx.empty());

  int down = 0;
  c->add_event_listener([&](const BusEvent& e) { down += e.kind == BusEvent::Kind::link_down; });
  c->send(Frame::standard(0x1, {}));
  EXPECT_EQ(c->counters().tx_dropped, 1u);
  ASSERT_TRUE(run_until(io, [&] { return down == 1; }));
}

TEST_F(VirtualBusTest, DropNextScopedToPortAndIdRange) {
  bus.drop_next(2, {.port = "a", .id_min = 0x180, .id_max = 0x1FF});
  a->send(Frame::standard(0x190, {1}));  // dropped
  a->send(Frame::standard(0x290, {2}));  // out of range: passes
  b->send(Frame::standard(0x190, {3}));  // other port: passes
  a->send(Frame::standard(0x191, {4}));  // dropped
  a->send(Frame::standard(0x192, {5}));  // budget used up: passes
  ASSERT_TRUE(run_until(io, [&] { return sc.rx.size() == 3; }));
  EXPECT_EQ(sc.rx[0].data[0], 2);
  EXPECT_EQ(sc.rx[1].data[0], 3);
  EXPECT_EQ(sc.rx[2].data[0], 5);
  EXPECT_EQ(bus.counters().dropped, 2u);
  EXPECT_EQ(a->counters().tx_frames, 4u) << "a dropped frame still left its sender";
}

TEST_F(VirtualBusTest, DropProbabilityIsSeededAndClearable) {
  auto run = [](std::uint64_t seed) {
    boost::asio::io_context io;
    VirtualBus bus(io.get_executor(), seed);
    auto a = bus.attach(), b = bus.attach();
    std::vector<int> got;
    b->add_listener([&](const Frame& f, TimePoint, Direction) { got.push_back(f.data[0]); });
    a->open([](rig::Result<void>) {});
    b->open([](rig::Result<void>) {});
    io.run();
    io.restart();
    bus.drop_probability(0.5);
    for (int i = 0; i < 200; ++i)
      a->send(Frame::standard(1, {static_cast<std::uint8_t>(i)}));
    io.run();
    return got;
  };
  const auto first = run(11), again = run(11), other = run(12);
  EXPECT_EQ(first, again);
  EXPECT_NE(first, other);
  EXPECT_GT(first.size(), 60u);
  EXPECT_LT(first.size(), 140u);

  bus.drop_probability(1.0);
  a->send(Frame::standard(1, {1}));
  bus.clear_faults();
  a->send(Frame::standard(1, {2}));
  ASSERT_TRUE(run_until(io, [&] { return sb.rx.size() == 1; }));
  EXPECT_EQ(sb.rx[0].data[0], 2);
  EXPECT_EQ(bus.faults().drop_probability, 0);
}

TEST_F(VirtualBusTest, DelayHoldsFramesBack) {
  bus.delay(std::chrono::milliseconds(60), {.port = "a"});
  const auto t0 = std::chrono::steady_clock::now();
  a->send(Frame::standard(0x10, {1}));
  b->send(Frame::standard(0x20, {2}));
  ASSERT_TRUE(run_until(io, [&] { return sc.rx.size() == 2; }));
  EXPECT_GE(std::chrono::steady_clock::now() - t0, std::chrono::milliseconds(60));
  EXPECT_EQ(sc.rx[0].id, 0x20u) << "b's frame is not delayed, so it overtakes a's";
  EXPECT_EQ(sc.rx[1].id, 0x10u);
  EXPECT_EQ(bus.counters().delayed, 1u);
}

TEST_F(VirtualBusTest, CorruptFlipsOneByteForReceiversOnly) {
  bus.corrupt(1.0, {.id_min = 0x300, .id_max = 0x3FF});
  const auto f = Frame::standard(0x390, {0, 0, 0, 0, 0, 0, 0, 0});
  a->send(f);
  a->send(Frame::standard(0x391, {}));  // no data: untouched
  ASSERT_TRUE(run_until(io, [&] { return sb.rx.size() == 2 && sa.tx.size() == 2; }));
  EXPECT_EQ(sa.tx[0], f);
  EXPECT_NE(sb.rx[0], f);
  int changed = 0;
  for (int i = 0; i < 8; ++i)
    changed += sb.rx[0].data[i] != 0;
  EXPECT_EQ(changed, 1);
  EXPECT_EQ(bus.counters().corrupted, 1u);
}

TEST_F(VirtualBusTest, InjectedErrorFrameReachesAllPorts) {
  int events = 0;
  a->add_event_listener(
      [&](const BusEvent& e) { events += e.kind == BusEvent::Kind::error_frame; });
  Frame err;
  err.error = true;
  err.id = 0x004;
  bus.inject(err);
  ASSERT_TRUE(run_until(io, [&] { return sa.rx.size() == 1 && sb.rx.size() == 1 && events == 1; }));
  EXPECT_EQ(a->counters().error_frames, 1u);
  EXPECT_EQ(a->counters().rx_frames, 0u);
}

TEST(VirtualBusLifetime, PortOutlivesHubAndHubOutlivesPort) {
  boost::asio::io_context io;
  std::unique_ptr<CanBus> orphan;
  {
    VirtualBus bus(io.get_executor());
    orphan = bus.attach();
    auto gone = bus.attach();
    gone->open([](rig::Result<void>) {});
    orphan->open([](rig::Result<void>) {});
    orphan->send(Frame::standard(1, {1}));
    gone.reset();
    EXPECT_EQ(bus.port_labels().size(), 1u);
  }
  io.run();
  orphan->send(Frame::standard(1, {1}));
  EXPECT_EQ(orphan->counters().tx_dropped, 1u);
  bool failed = false;
  orphan->close();
  orphan->open([&](rig::Result<void> r) { failed = !r.ok(); });
  io.restart();
  io.run();
  EXPECT_TRUE(failed);
}
