// The simulator's socketcand server seen by a raw TCP client, byte for byte: replies as stock
// clients expect them (each its own write, no newline), errors for bad input, echo, many clients.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <boost/asio/io_context.hpp>
#include <boost/asio/post.hpp>
#include <future>
#include <thread>

#include "drivers/can/socketcand_codec.hpp"
#include "sim/can/socketcand_server.hpp"

using namespace std::chrono_literals;

namespace {

class RawClient {
 public:
  explicit RawClient(std::uint16_t port) {
    fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(port);
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ok_ = ::connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
  }
  ~RawClient() { ::close(fd_); }
  bool ok() const { return ok_; }
  void send(const std::string& s) {
    ASSERT_EQ(::write(fd_, s.data(), s.size()), (ssize_t)s.size());
  }
  /// One read() as python-can does it (recv(256)), waiting up to 3 s for data.
  std::string recv_once() {
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, 3000) <= 0) return "<timeout>";
    char buf[256];
    const auto n = ::read(fd_, buf, sizeof buf);
    return n <= 0 ? "<closed>" : std::string(buf, static_cast<std::size_t>(n));
  }
  /// Reads until `needle` appears (or 3 s pass); returns everything read.
  std::string recv_until(const std::string& needle) {
    std::string all;
    const auto deadline = std::chrono::steady_clock::now() + 3s;
    while (all.find(needle) == std::string::npos && std::chrono::steady_clock::now() < deadline) {
      const auto s = recv_once();
      if (s == "<closed>") break;
      if (s != "<timeout>") all += s;
    }
    return all;
  }

 private:
  int fd_ = -1;
  bool ok_ = false;
};

struct ServerThread : ::testing::Test {
  boost::asio::io_context io;
  rig::sim::VirtualBus hub{io.get_executor()};
  rig::sim::SocketcandServer server{io.get_executor(), hub, {.port = 0, .rawmode_grace = 0ms}};
  std::unique_ptr<rig::can::CanBus> node = hub.attach("vcan0", "node");
  std::vector<rig::can::Frame> node_rx;
  std::mutex mutex;
  std::thread thread;

  void SetUp() override {
    ASSERT_TRUE(server.start().ok());
    node->add_listener(
        [this](const rig::can::Frame& f, rig::can::TimePoint, rig::can::Direction d) {
          std::lock_guard lock(mutex);
          if (d == rig::can::Direction::rx) node_rx.push_back(f);
        });
    node->open([](rig::Result<void>) {});
    auto guard =
        std::make_shared<boost::asio::executor_work_guard<boost::asio::io_context::executor_type>>(
            io.get_executor());
    work = guard;
    thread = std::thread([this] { io.run(); });
  }
  void TearDown() override {
    boost::asio::post(io, [this] {
      server.stop();
      node->close();
      work.reset();
    });
    thread.join();
  }
  template <class F>
  auto on_loop(F f) {
    std::promise<decltype(f())> p;
    boost::asio::post(io, [&] { p.set_value(f()); });
    return p.get_future().get();
  }
  std::shared_ptr<void> work;
};

}  // namespace

void join_raw(RawClient& c) {
  ASSERT_TRUE(c.ok());
  ASSERT_EQ(c.recv_once(), "< hi >");
  c.send("< open vcan0 >");
  ASSERT_EQ(c.recv_once(), "< ok >");
  c.send("< rawmode >");
  ASSERT_EQ(c.recv_once(), "< ok >");
}

TEST_F(ServerThread, HandshakeRepliesAreSeparateWritesWithoutNewline) {
  RawClient c(server.port());
  join_raw(c);  // each reply one read, without a newline
  c.send("< echo >");
  EXPECT_EQ(c.recv_once(), "< echo >");
  on_loop([&] {
    node->send(rig::can::Frame::standard(0x190, {0xDE, 0xAD}));
    return 0;
  });
  const auto got = c.recv_until(">");
  EXPECT_EQ(got.rfind("< frame 190 ", 0), 0u) << got;
  EXPECT_NE(got.find(" DEAD > "), std::string::npos) << got;
}

TEST_F(ServerThread, BadInputGetsErrorRepliesAndTheConnectionStays) {
  RawClient c(server.port());
  EXPECT_EQ(c.recv_once(), "< hi >");
  c.send("< rawmode >");
  EXPECT_NE(c.recv_until(">").find("< error rawmode before open"), std::string::npos);
  c.send("< open can9 >");
  EXPECT_NE(c.recv_until(">").find("could not open bus 'can9'"), std::string::npos);
  c.send("< open vcan0 >");
  EXPECT_EQ(c.recv_until(">"), "< ok >");
  c.send("< send 123 1 11 >");
  EXPECT_NE(c.recv_until(">").find("send before rawmode"), std::string::npos);
  c.send("< rawmode >");
  EXPECT_EQ(c.recv_until(">"), "< ok >");
  c.send("< send 123 3 11 >");
  EXPECT_NE(c.recv_until(">").find("LEN 3 but 1"), std::string::npos);
  c.send("< bcmmode >");
  EXPECT_NE(c.recv_until(">").find("unsupported command"), std::string::npos);
  c.send(std::string(1000, '<'));  // 999 broken elements, one error each
  c.send("x>");
  c.send("< send 123 1 7 >");
  const auto deadline = std::chrono::steady_clock::now() + 5s;
  std::size_t n = 0;
  while (n == 0 && std::chrono::steady_clock::now() < deadline) {
    (void)c.recv_once();
    std::lock_guard lock(mutex);
    n = node_rx.size();
  }
  ASSERT_EQ(n, 1u) << "the connection survived and the valid send went onto the bus";
  std::lock_guard lock(mutex);
  EXPECT_EQ(node_rx[0], rig::can::Frame::standard(0x123, {7}));
  EXPECT_GE(on_loop([&] { return server.stats().protocol_errors; }), 5u);
}

TEST_F(ServerThread, ManyClientsEachAPortOnTheBus) {
  std::vector<std::unique_ptr<RawClient>> clients;
  for (int i = 0; i < 8; ++i) {
    clients.push_back(std::make_unique<RawClient>(server.port()));
    auto& c = *clients.back();
    EXPECT_EQ(c.recv_once(), "< hi >");
    c.send("< open vcan0 >");
    EXPECT_EQ(c.recv_once(), "< ok >");
    c.send("< rawmode >");
    EXPECT_EQ(c.recv_once(), "< ok >");
  }
  EXPECT_EQ(on_loop([&] { return hub.port_labels().size(); }), 9u);
  clients[0]->send("< send 321 1 AA >");
  for (int i = 1; i < 8; ++i)
    EXPECT_NE(clients[i]->recv_until(">").find("< frame 321 "), std::string::npos) << i;
  clients.clear();
  const auto deadline = std::chrono::steady_clock::now() + 3s;
  while (on_loop([&] { return hub.port_labels().size(); }) != 1 &&
         std::chrono::steady_clock::now() < deadline)
    std::this_thread::yield();
  EXPECT_EQ(on_loop([&] { return hub.port_labels().size(); }), 1u);
}

TEST(SocketcandServerBind, PortInUseIsAClearError) {
  boost::asio::io_context io;
  rig::sim::VirtualBus hub(io.get_executor());
  rig::sim::SocketcandServer a(io.get_executor(), hub, {.port = 0});
  ASSERT_TRUE(a.start().ok());
  rig::sim::SocketcandServer b(io.get_executor(), hub, {.port = a.port()});
  auto r = b.start();
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message().find("cannot bind"), std::string::npos) << r.error().message();
}

namespace {

// Reads `count` frame elements (or until 5 s pass) and returns them parsed, in arrival order.
std::vector<rig::can::Frame> read_frames(RawClient& c, std::size_t count) {
  std::vector<rig::can::Frame> frames;
  rig::can::socketcand::Framer framer;
  const auto deadline = std::chrono::steady_clock::now() + 5s;
  while (frames.size() < count && std::chrono::steady_clock::now() < deadline) {
    const auto s = c.recv_once();
    if (s == "<closed>") break;
    if (s == "<timeout>") continue;
    framer.feed(s, [&](rig::Result<std::string_view> element) {
      ASSERT_TRUE(element.ok()) << element.error().message();
      auto m = rig::can::socketcand::parse(*element);
      ASSERT_TRUE(m.ok()) << m.error().message();
      ASSERT_EQ(m->kind, rig::can::socketcand::Message::Kind::frame) << *element;
      frames.push_back(m->frame);
    });
  }
  return frames;
}

rig::can::Frame numbered(std::uint32_t i) {
  return rig::can::Frame::standard(
      0x100 + (i % 0x100), {static_cast<std::uint8_t>(i >> 8), static_cast<std::uint8_t>(i), 0x5A,
                            0xA5, 0x01, 0x23, 0x45, 0x67});
}

}  // namespace

TEST_F(ServerThread, FramesQueuedTogetherArriveIntactAndInOrder) {
  RawClient c(server.port());
  join_raw(c);
  constexpr std::uint32_t n = 3000;  // queued in one handler: they leave in gathered writes
  on_loop([&] {
    for (std::uint32_t i = 0; i < n; ++i)
      node->send(numbered(i));
    return 0;
  });
  const auto frames = read_frames(c, n);
  ASSERT_EQ(frames.size(), n);
  for (std::uint32_t i = 0; i < n; ++i)
    ASSERT_EQ(frames[i], numbered(i)) << "frame " << i;
  const auto stats = on_loop([&] { return server.stats(); });
  EXPECT_EQ(stats.frames_to_clients, n);
  EXPECT_EQ(stats.dropped_frames, 0u);
  // A reply queued behind the frames is still its own element, after them.
  c.send("< echo >");
  EXPECT_EQ(c.recv_until(">"), "< echo >");
}

TEST(SocketcandServerQueue, FramesBeyondTheQueueBoundAreDroppedAndCounted) {
  boost::asio::io_context io;
  rig::sim::VirtualBus hub(io.get_executor());
  rig::sim::SocketcandServer server(io.get_executor(), hub,
                                    {.port = 0, .rawmode_grace = 0ms, .max_queue = 100});
  ASSERT_TRUE(server.start().ok());
  auto node = hub.attach("vcan0", "node");
  node->open([](rig::Result<void>) {});
  auto work = boost::asio::make_work_guard(io);
  std::thread thread([&] { io.run(); });
  auto on_loop = [&](auto f) {
    std::promise<decltype(f())> p;
    boost::asio::post(io, [&] { p.set_value(f()); });
    return p.get_future().get();
  };
  {
    RawClient c(server.port());
    join_raw(c);
    on_loop([&] {
      for (std::uint32_t i = 0; i < 500; ++i)
        node->send(numbered(i));
      return 0;
    });
    const auto frames = read_frames(c, 100);
    ASSERT_EQ(frames.size(), 100u);
    for (std::uint32_t i = 0; i < 100; ++i)
      ASSERT_EQ(frames[i], numbered(i)) << "frame " << i;
    const auto deadline = std::chrono::steady_clock::now() + 3s;
    while (on_loop([&] { return server.stats().dropped_frames; }) < 400 &&
           std::chrono::steady_clock::now() < deadline)
      std::this_thread::yield();
    const auto stats = on_loop([&] { return server.stats(); });
    EXPECT_EQ(stats.frames_to_clients, 100u);
    EXPECT_EQ(stats.dropped_frames, 400u);
  }
  boost::asio::post(io, [&] {
    server.stop();
    node->close();
    work.reset();
  });
  thread.join();
}
