// BusCore (drivers/can/bus_core.hpp): the CanBus half every backend shares, on a backend that
// only fills in the transport primitives. A loop backend: what it sends comes back as received.
#include <gtest/gtest.h>

#include <memory>
#include <string>
#include <vector>

#include "drivers/can/bus_core.hpp"

namespace {

using namespace rig::can;

struct LoopBackend final : BusBackend {
  bool up = false;
  int closes = 0;
  std::vector<std::vector<Filter>> installed;  // what filters_changed saw, each time

  std::string name() const override { return "loop0"; }
  void open(std::function<void(rig::Result<void>)> done) override {
    up = true;
    done(rig::ok());
  }
  void close() override {
    up = false;
    ++closes;
  }
  bool is_open() const override { return up; }
  void send(const Frame& f) override {
    if (!up) {
      ++delivery().counters().tx_dropped;
      return;
    }
    delivery().deliver_tx(f, std::chrono::system_clock::now());
    delivery().deliver_rx(f, std::chrono::system_clock::now());
  }
  void filters_changed() override { installed.push_back(delivery().filters()); }
};

class LoopBus final : public BusCore {
 public:
  explicit LoopBus(std::shared_ptr<LoopBackend> backend) : BusCore(std::move(backend)) {}
};

struct Seen {
  Frame frame;
  Direction direction;
};

TEST(BusCore, TheTransportCallsReachTheBackendAndTheRestIsTheDelivery) {
  auto backend = std::make_shared<LoopBackend>();
  LoopBus bus(backend);
  EXPECT_EQ(bus.name(), "loop0");
  EXPECT_FALSE(bus.is_open());
  bool opened = false;
  bus.open([&](rig::Result<void> r) { opened = r.ok(); });
  EXPECT_TRUE(opened);
  EXPECT_TRUE(bus.is_open());

  std::vector<Seen> seen;
  const auto id = bus.add_listener([&](const Frame& f, TimePoint, Direction d) {
    seen.push_back({f, d});
  });
  bus.set_filters({{.id = 0x190, .mask = 0x7FF}});
  bus.send(Frame::standard(0x190, {1}));
  bus.send(Frame::standard(0x191, {2}));
  ASSERT_EQ(seen.size(), 3u) << "0x190 as tx and rx, 0x191 as tx only (filters are rx only)";
  EXPECT_EQ(seen[0].direction, Direction::tx);
  EXPECT_EQ(seen[1].direction, Direction::rx);
  EXPECT_EQ(seen[2].frame.id, 0x191u);
  EXPECT_EQ(seen[2].direction, Direction::tx);
  const auto c = bus.counters();
  EXPECT_EQ(c.tx_frames, 2u);
  EXPECT_EQ(c.rx_frames, 1u);

  bus.remove_listener(id);
  bus.send(Frame::standard(0x190, {3}));
  EXPECT_EQ(seen.size(), 3u) << "a removed listener sees nothing";
  bus.close();
  EXPECT_FALSE(bus.is_open());
  bus.send(Frame::standard(0x190, {4}));
  EXPECT_EQ(bus.counters().tx_dropped, 1u);
}

TEST(BusCore, SetFiltersTellsTheBackendWithTheNewList) {
  auto backend = std::make_shared<LoopBackend>();
  LoopBus bus(backend);
  bus.set_filters({{.id = 0x580, .mask = 0x7F0}, {.id = 0x1FFFFFFF, .mask = 0, .extended = true}});
  bus.set_filters({});
  ASSERT_EQ(backend->installed.size(), 2u);
  ASSERT_EQ(backend->installed[0].size(), 2u);
  EXPECT_EQ(backend->installed[0][0].id, 0x580u);
  EXPECT_TRUE(backend->installed[0][1].extended);
  EXPECT_TRUE(backend->installed[1].empty());
}

TEST(BusCore, AnErrorFramePassesTheFiltersIsCountedApartAndReportedAsAnEvent) {
  auto backend = std::make_shared<LoopBackend>();
  LoopBus bus(backend);
  bus.set_filters({{.id = 0x190, .mask = 0x7FF}});
  std::vector<Seen> seen;
  std::vector<BusEvent> events;
  bus.add_listener([&](const Frame& f, TimePoint, Direction d) { seen.push_back({f, d}); });
  bus.add_event_listener([&](const BusEvent& e) { events.push_back(e); });
  Frame error;
  error.error = true;
  error.id = 0x4;
  EXPECT_TRUE(backend->delivery().deliver_rx(error, std::chrono::system_clock::now()));
  ASSERT_EQ(seen.size(), 1u);
  EXPECT_TRUE(seen[0].frame.error);
  EXPECT_EQ(bus.counters().error_frames, 1u);
  EXPECT_EQ(bus.counters().rx_frames, 0u);
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(events[0].kind, BusEvent::Kind::error_frame);
  EXPECT_EQ(events[0].message, "error frame received (class bits 0x4)");
}

// The backend's callbacks may hold it after the bus is gone: destroying the bus closes the
// backend once, and its delivery still takes frames (to nobody) without harm.
TEST(BusCore, DestroyingTheBusClosesItsBackendWhichMayOutliveIt) {
  auto backend = std::make_shared<LoopBackend>();
  int heard = 0;
  {
    LoopBus bus(backend);
    bus.open([](rig::Result<void>) {});
    bus.add_listener([&](const Frame&, TimePoint, Direction) { ++heard; });
    bus.send(Frame::standard(0x190, {1}));
  }
  EXPECT_EQ(backend->closes, 1);
  EXPECT_FALSE(backend->up);
  EXPECT_EQ(heard, 2);
  backend->delivery().deliver_rx(Frame::standard(0x190, {2}), std::chrono::system_clock::now());
  EXPECT_EQ(backend->delivery().counters().rx_frames, 2u);
}

}  // namespace
