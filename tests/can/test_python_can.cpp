// Interop with a stock client: python-can's socketcand interface (Debian python3-can) joins the
// virtual bus served by the simulator's socketcand server, in both directions.
#include <gtest/gtest.h>
#include <unistd.h>

#include <boost/asio/io_context.hpp>
#include <boost/asio/steady_timer.hpp>
#include <cstdlib>

#include "sim/can/socketcand_server.hpp"
#include "tests/can/child.hpp"
#include "tests/can/wait.hpp"

using namespace std::chrono_literals;
using rig::can::Direction;
using rig::can::Frame;

namespace {
bool python_can_available() {
  return access("/usr/bin/python3", X_OK) == 0 &&
         std::system("/usr/bin/python3 -c 'import can.interfaces.socketcand' 2>/dev/null") == 0;
}
}  // namespace

TEST(PythonCanInterop, StockClientJoinsTheVirtualBus) {
  if (!python_can_available())
    GTEST_SKIP() << "/usr/bin/python3 with python3-can (socketcand interface) is not installed; "
                    "run scripts/deps";
  boost::asio::io_context io;
  rig::sim::VirtualBus hub(io.get_executor(), 1);
  rig::sim::SocketcandServer server(io.get_executor(), hub, {.port = 0});
  ASSERT_TRUE(server.start().ok());
  auto node = hub.attach("vcan0", "node");
  std::vector<Frame> from_python;
  node->add_listener([&](const Frame& f, rig::can::TimePoint, Direction d) {
    if (d == Direction::rx) from_python.push_back(f);
  });
  node->open([](rig::Result<void>) {});

  rig::test::Child py({"/usr/bin/python3", RIG_TESTS_CAN_DIR "/python_can_peer.py", "127.0.0.1",
                       std::to_string(server.port())});
  ASSERT_TRUE(py.ok());
  ASSERT_TRUE(rig::test::run_until(
      io, [&] { return py.line_starting("joined") || py.exited(); }, 15000ms))
      << py.output();
  ASSERT_TRUE(py.line_starting("joined")) << py.output();

  // Python -> bus.
  ASSERT_TRUE(rig::test::run_until(
      io, [&] { return !from_python.empty(); }, 10000ms))
      << py.output();
  EXPECT_EQ(from_python[0], Frame::standard(0x321, {1, 2, 3}));

  // Bus -> python: repeat the frame until python reports it (it may have joined inside the
  // server's rawmode grace window, whose frames are not forwarded).
  boost::asio::steady_timer tick(io);
  std::function<void()> send_again = [&] {
    node->send(Frame::standard(0x190, {1, 2, 3, 4, 5, 6, 7, 8}));
    tick.expires_after(50ms);
    tick.async_wait([&](const boost::system::error_code& ec) {
      if (!ec) send_again();
    });
  };
  send_again();
  ASSERT_TRUE(rig::test::run_until(
      io, [&] { return py.exited().has_value(); }, 15000ms))
      << py.output();
  tick.cancel();
  EXPECT_EQ(*py.exited(), 0) << py.output();
  EXPECT_TRUE(py.line_starting("got 190 0102030405060708")) << py.output();
}
