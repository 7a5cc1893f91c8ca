// SocketcandBus against the simulator's SocketcandServer over loopback, and against scripted raw
// peers that do what our server never does (spaced data, errors, stalls, garbage).
#include <gtest/gtest.h>

#include <boost/asio/io_context.hpp>

#include "drivers/can/socketcand_bus.hpp"
#include "sim/can/socketcand_server.hpp"
#include "tests/can/raw_peer.hpp"
#include "tests/can/wait.hpp"

using namespace rig::can;
using namespace std::chrono_literals;
using rig::test::run_until;

namespace {

struct Recorder {
  std::vector<Frame> rx, tx;
  std::vector<BusEvent> events;
  void attach(CanBus& bus) {
    bus.add_listener([this](const Frame& f, TimePoint, Direction d) {
      (d == Direction::rx ? rx : tx).push_back(f);
    });
    bus.add_event_listener([this](const BusEvent& e) { events.push_back(e); });
  }
  int count(BusEvent::Kind k) const {
    int n = 0;
    for (const auto& e : events)
      n += e.kind == k;
    return n;
  }
};

SocketcandConfig client_config(std::uint16_t port) {
  SocketcandConfig c;
  c.port = port;
  c.connect_timeout = 1000ms;
  c.handshake_timeout = 500ms;
  c.keepalive_interval = 100ms;
  c.keepalive_timeout = 400ms;
  c.reconnect_min = 20ms;
  c.reconnect_max = 100ms;
  return c;
}

Frame extended(std::uint32_t id, std::initializer_list<std::uint8_t> bytes) {
  Frame f = Frame::standard(id, bytes);
  f.extended = true;
  return f;
}

struct ServerFixture : ::testing::Test {
  boost::asio::io_context io;
  rig::sim::VirtualBus hub{io.get_executor(), 1};
  std::unique_ptr<rig::sim::SocketcandServer> server;
  std::unique_ptr<CanBus> node = hub.attach("vcan0", "node");
  Recorder node_seen, seen;
  std::uint16_t port = 0;

  void start_server(std::uint16_t p = 0) {
    server = std::make_unique<rig::sim::SocketcandServer>(
        io.get_executor(), hub, rig::sim::SocketcandServerConfig{.port = p, .rawmode_grace = 0ms});
    auto r = server->start();
    ASSERT_TRUE(r.ok()) << r.error().message();
    port = server->port();
    ASSERT_NE(port, 0);
  }

  void SetUp() override {
    start_server();
    node_seen.attach(*node);
    node->open([](rig::Result<void>) {});
  }

  void open(SocketcandBus& bus) {
    std::optional<rig::Result<void>> result;
    bus.open([&](rig::Result<void> r) { result = r; });
    ASSERT_TRUE(run_until(io, [&] { return result.has_value(); }));
    ASSERT_TRUE(result->ok()) << result->error().message();
    ASSERT_TRUE(bus.is_open());
    // The server attaches its port before answering "< open >", so it is on the bus now.
    ASSERT_EQ(hub.port_labels().size(), 2u);
  }
};

}  // namespace

TEST_F(ServerFixture, HandshakeAndFramesBothWays) {
  SocketcandBus bus(io.get_executor(), client_config(port));
  seen.attach(bus);
  open(bus);
  EXPECT_EQ(bus.name(), "vcan0");
  EXPECT_EQ(seen.count(BusEvent::Kind::link_up), 1);

  node->send(Frame::standard(0x190, {1, 2, 3, 4, 5, 6, 7, 8}));
  node->send(extended(0x1ABCDEF0, {0xAA}));
  node->send(Frame::standard(0x710, {}));
  ASSERT_TRUE(run_until(io, [&] { return seen.rx.size() == 3; }));
  EXPECT_EQ(seen.rx[0], Frame::standard(0x190, {1, 2, 3, 4, 5, 6, 7, 8}));
  EXPECT_EQ(seen.rx[1], extended(0x1ABCDEF0, {0xAA}));
  EXPECT_EQ(seen.rx[2], Frame::standard(0x710, {}));

  bus.send(Frame::standard(0x610, {0x40, 0x00, 0x10, 0x00}));
  bus.send(extended(0x00000001, {1, 2}));
  ASSERT_TRUE(run_until(io, [&] { return node_seen.rx.size() == 2 && seen.tx.size() == 2; }));
  EXPECT_EQ(node_seen.rx[0], Frame::standard(0x610, {0x40, 0x00, 0x10, 0x00}));
  EXPECT_EQ(node_seen.rx[1], extended(0x00000001, {1, 2}));
  EXPECT_EQ(bus.counters().tx_frames, 2u);
  EXPECT_EQ(bus.counters().rx_frames, 3u);
}

TEST_F(ServerFixture, TwoClientsSeeEachOther) {
  SocketcandBus a(io.get_executor(), client_config(port));
  SocketcandBus b(io.get_executor(), client_config(port));
  Recorder sa, sb;
  sa.attach(a);
  sb.attach(b);
  open(a);
  std::optional<rig::Result<void>> rb;
  b.open([&](rig::Result<void> r) { rb = r; });
  ASSERT_TRUE(run_until(io, [&] { return rb.has_value(); }));
  ASSERT_TRUE(rb->ok());
  a.send(Frame::standard(0x123, {9}));
  ASSERT_TRUE(run_until(io, [&] { return sb.rx.size() == 1 && node_seen.rx.size() == 1; }));
  EXPECT_TRUE(sa.rx.empty()) << "the sender does not get its own frame back";
  EXPECT_EQ(server->stats().clients, 2u);
}

TEST_F(ServerFixture, FiltersApplyToReceivedFrames) {
  SocketcandBus bus(io.get_executor(), client_config(port));
  seen.attach(bus);
  open(bus);
  bus.set_filters({{.id = 0x190, .mask = 0x7FF}});
  node->send(Frame::standard(0x191, {1}));
  node->send(Frame::standard(0x190, {2}));
  ASSERT_TRUE(run_until(io, [&] { return seen.rx.size() == 1; }));
  EXPECT_EQ(seen.rx[0].data[0], 2);
}

TEST_F(ServerFixture, ErrorFrameOnTheBusBecomesErrorEvent) {
  SocketcandBus bus(io.get_executor(), client_config(port));
  seen.attach(bus);
  open(bus);
  Frame err;
  err.error = true;
  err.id = 0x004;
  err.len = 8;
  err.data[1] = 0x04;
  hub.inject(err);
  ASSERT_TRUE(run_until(io, [&] { return bus.counters().error_frames == 1; }));
  EXPECT_EQ(seen.count(BusEvent::Kind::error_frame), 1);
  ASSERT_EQ(seen.rx.size(), 1u);
  EXPECT_TRUE(seen.rx[0].error);
  EXPECT_EQ(seen.rx[0].data[1], 0x04);
}

TEST_F(ServerFixture, WrongBusNameFailsOpenWithTheServersReason) {
  auto cfg = client_config(port);
  cfg.bus = "can7";
  SocketcandBus bus(io.get_executor(), cfg);
  std::optional<rig::Result<void>> result;
  bus.open([&](rig::Result<void> r) { result = r; });
  ASSERT_TRUE(run_until(io, [&] { return result.has_value(); }));
  ASSERT_FALSE(result->ok());
  EXPECT_EQ(result->error(), rig::Errc::protocol);
  EXPECT_NE(result->error().message().find("can7"), std::string::npos) << result->error().message();
  EXPECT_FALSE(bus.is_open());
}

TEST_F(ServerFixture, ServerRestartReconnects) {
  SocketcandBus bus(io.get_executor(), client_config(port));
  seen.attach(bus);
  open(bus);
  const auto old_port = port;
  server->stop();
  ASSERT_TRUE(run_until(io, [&] { return seen.count(BusEvent::Kind::link_down) == 1; }));
  EXPECT_FALSE(bus.is_open());
  bus.send(Frame::standard(0x1, {1}));
  EXPECT_EQ(bus.counters().tx_dropped, 1u);

  server.reset();
  start_server(old_port);
  ASSERT_TRUE(run_until(io, [&] { return seen.count(BusEvent::Kind::link_up) == 2; }));
  EXPECT_EQ(bus.counters().reconnects, 1u);
  ASSERT_TRUE(run_until(io, [&] { return hub.port_labels().size() == 2; }));
  node->send(Frame::standard(0x181, {7}));
  bus.send(Frame::standard(0x601, {8}));
  ASSERT_TRUE(run_until(io, [&] { return seen.rx.size() == 1 && node_seen.rx.size() == 1; }));
  EXPECT_EQ(node_seen.rx[0].data[0], 8);
}

TEST_F(ServerFixture, KeepaliveIsAnsweredAndLinkStaysUp) {
  auto cfg = client_config(port);
  cfg.keepalive_interval = 30ms;
  cfg.keepalive_timeout = 120ms;
  SocketcandBus bus(io.get_executor(), cfg);
  seen.attach(bus);
  open(bus);
  // Run well past several timeouts; the server's echo replies keep the link up.
  const auto until = std::chrono::steady_clock::now() + 500ms;
  run_until(
      io, [&] { return std::chrono::steady_clock::now() > until; }, 2000ms);
  EXPECT_EQ(seen.count(BusEvent::Kind::link_down), 0);
  EXPECT_TRUE(bus.is_open());
}

TEST_F(ServerFixture, CloseIsIdempotentAndLeavesTheBus) {
  SocketcandBus bus(io.get_executor(), client_config(port));
  open(bus);
  bus.close();
  bus.close();
  EXPECT_FALSE(bus.is_open());
  ASSERT_TRUE(run_until(io, [&] { return hub.port_labels().size() == 1; }));
  EXPECT_TRUE(run_until(io, [&] { return server->stats().clients == 0; }));
}

TEST(SocketcandRawPeer, SpacedContiguousAndErrorLines) {
  boost::asio::io_context io;
  rig::test::RawPeer peer(
      io,
      [](rig::test::RawPeer& p, const std::string& got) {
        rig::test::answer_handshake(p, got);
        if (got.find("< rawmode >") != std::string::npos && p.once("frames"))
          p.send(
              "< frame 123 1.000000 11 22 33 >< frame 12345678 2.5 AABBCCDD >"
              "garbage< error could not send >\n< frame 7FF 3.000001 0102 03 >< bogus 1 >");
      },
      "< hi >");
  SocketcandBus bus(io.get_executor(), client_config(peer.port()));
  Recorder seen;
  seen.attach(bus);
  bus.open([](rig::Result<void> r) { ASSERT_TRUE(r.ok()) << r.error().message(); });
  ASSERT_TRUE(run_until(
      io, [&] { return seen.rx.size() == 3 && seen.count(BusEvent::Kind::protocol_error) == 1; }));
  EXPECT_EQ(seen.rx[0], Frame::standard(0x123, {0x11, 0x22, 0x33}));
  EXPECT_EQ(seen.rx[1], extended(0x12345678, {0xAA, 0xBB, 0xCC, 0xDD}));
  EXPECT_EQ(seen.rx[2], Frame::standard(0x7FF, {1, 2, 3}));
  EXPECT_EQ(bus.counters().error_frames, 1u);
  EXPECT_EQ(seen.count(BusEvent::Kind::error_frame), 1);
  EXPECT_EQ(bus.counters().rx_dropped, 1u);
  bool found = false;
  for (const auto& e : seen.events)
    found |= e.message.find("could not send") != std::string::npos;
  EXPECT_TRUE(found);
}

TEST(SocketcandRawPeer, SilentServerAfterHandshakeIsLinkDown) {
  boost::asio::io_context io;
  rig::test::RawPeer peer(io, rig::test::answer_handshake, "< hi >");  // never answers echo
  auto cfg = client_config(peer.port());
  cfg.keepalive_interval = 30ms;
  cfg.keepalive_timeout = 150ms;
  SocketcandBus bus(io.get_executor(), cfg);
  Recorder seen;
  seen.attach(bus);
  bus.open([](rig::Result<void> r) { ASSERT_TRUE(r.ok()); });
  ASSERT_TRUE(run_until(io, [&] { return seen.count(BusEvent::Kind::link_down) == 1; }));
  EXPECT_NE(peer.received().find("< echo >"), std::string::npos);
  bool keepalive = false;
  for (const auto& e : seen.events)
    keepalive |= e.message.find("keepalive") != std::string::npos;
  EXPECT_TRUE(keepalive);
  // It reconnects to the same (still listening) peer.
  ASSERT_TRUE(run_until(io, [&] { return seen.count(BusEvent::Kind::link_up) == 2; }));
  EXPECT_GE(peer.connections(), 2);
  bus.close();
}

TEST(SocketcandRawPeer, StallingServerTimesOutTheOpen) {
  boost::asio::io_context io;
  rig::test::RawPeer peer(io);  // accepts, never greets
  auto cfg = client_config(peer.port());
  cfg.handshake_timeout = 200ms;
  SocketcandBus bus(io.get_executor(), cfg);
  std::optional<rig::Result<void>> result;
  const auto t0 = std::chrono::steady_clock::now();
  bus.open([&](rig::Result<void> r) { result = r; });
  ASSERT_TRUE(run_until(
      io, [&] { return result.has_value(); }, 3000ms));
  ASSERT_FALSE(result->ok());
  EXPECT_EQ(result->error(), rig::Errc::timeout);
  EXPECT_NE(result->error().message().find("< hi >"), std::string::npos);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 2000ms);
}

TEST(SocketcandRawPeer, GarbageServerFailsTheOpenClearly) {
  boost::asio::io_context io;
  std::string noise(5000, 'x');
  noise += "<";
  noise += std::string(5000, 'y');
  rig::test::RawPeer peer(io, {}, noise);
  auto cfg = client_config(peer.port());
  cfg.handshake_timeout = 300ms;
  SocketcandBus bus(io.get_executor(), cfg);
  std::optional<rig::Result<void>> result;
  bus.open([&](rig::Result<void> r) { result = r; });
  ASSERT_TRUE(run_until(
      io, [&] { return result.has_value(); }, 3000ms));
  ASSERT_FALSE(result->ok());
  EXPECT_EQ(result->error(), rig::Errc::protocol) << result->error().message();
  EXPECT_NE(result->error().message().find("longer than"), std::string::npos);
}

TEST(SocketcandRawPeer, WrongGreetingFailsTheOpen) {
  boost::asio::io_context io;
  rig::test::RawPeer peer(io, {}, "< ok >");
  SocketcandBus bus(io.get_executor(), client_config(peer.port()));
  std::optional<rig::Result<void>> result;
  bus.open([&](rig::Result<void> r) { result = r; });
  ASSERT_TRUE(run_until(io, [&] { return result.has_value(); }));
  ASSERT_FALSE(result->ok());
  EXPECT_NE(result->error().message().find("expected '< hi >'"), std::string::npos);
}

TEST(SocketcandRawPeer, ConnectionRefused) {
  boost::asio::io_context io;
  std::uint16_t free_port = 0;
  {
    rig::test::RawPeer probe(io);
    free_port = probe.port();
  }
  SocketcandBus bus(io.get_executor(), client_config(free_port));
  std::optional<rig::Result<void>> result;
  bus.open([&](rig::Result<void> r) { result = r; });
  ASSERT_TRUE(run_until(io, [&] { return result.has_value(); }));
  ASSERT_FALSE(result->ok());
  EXPECT_EQ(result->error(), rig::Errc::disconnected);
  EXPECT_NE(result->error().message().find("connect failed"), std::string::npos);
}

TEST(SocketcandRawPeer, CloseDuringOpenAborts) {
  boost::asio::io_context io;
  rig::test::RawPeer peer(io);  // never greets
  SocketcandBus bus(io.get_executor(), client_config(peer.port()));
  std::optional<rig::Result<void>> result;
  bus.open([&](rig::Result<void> r) { result = r; });
  ASSERT_TRUE(run_until(io, [&] { return peer.connections() == 1; }));
  bus.close();
  ASSERT_TRUE(run_until(io, [&] { return result.has_value(); }));
  EXPECT_EQ(result->error(), rig::Errc::aborted);
}
