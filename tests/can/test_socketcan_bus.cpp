// SocketCanBus through an injected socketpair(AF_UNIX, SOCK_SEQPACKET) carrying struct can_frame
// (the kernel here has no AF_CAN), and a real-interface test that skips where there is none.
#include <gtest/gtest.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <sys/socket.h>
#include <unistd.h>

#include <boost/asio/io_context.hpp>
#include <cstring>

#include "drivers/can/socketcan_bus.hpp"
#include "tests/can/wait.hpp"

using namespace rig::can;
using rig::test::run_until;

namespace {

struct PairFixture : ::testing::Test {
  boost::asio::io_context io;
  int kernel_side = -1;
  std::unique_ptr<SocketCanBus> bus;
  std::vector<Frame> rx, tx;
  std::vector<BusEvent> events;

  void SetUp() override {
    int fds[2];
    ASSERT_EQ(socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0, fds), 0);
    kernel_side = fds[1];
    bus = SocketCanBus::adopt(io.get_executor(), fds[0], AF_UNIX, 0, "vcan0");
    bus->add_listener([this](const Frame& f, TimePoint, Direction d) {
      (d == Direction::rx ? rx : tx).push_back(f);
    });
    bus->add_event_listener([this](const BusEvent& e) { events.push_back(e); });
    std::optional<rig::Result<void>> r;
    bus->open([&](rig::Result<void> res) { r = res; });
    ASSERT_TRUE(run_until(io, [&] { return r.has_value(); }));
    ASSERT_TRUE(r->ok()) << r->error().message();
  }
  void TearDown() override {
    if (kernel_side >= 0) close(kernel_side);
  }
  void kernel_writes(canid_t id, std::initializer_list<std::uint8_t> data) {
    can_frame cf{};
    cf.can_id = id;
    cf.can_dlc = static_cast<std::uint8_t>(data.size());
    std::copy(data.begin(), data.end(), cf.data);
    ASSERT_EQ(write(kernel_side, &cf, sizeof cf), static_cast<ssize_t>(sizeof cf));
  }
  std::optional<can_frame> kernel_reads() {
    can_frame cf{};
    const auto n = recv(kernel_side, &cf, sizeof cf, MSG_DONTWAIT);
    if (n != static_cast<ssize_t>(sizeof cf)) return std::nullopt;
    return cf;
  }
  int count(BusEvent::Kind k) const {
    int n = 0;
    for (const auto& e : events)
      n += e.kind == k;
    return n;
  }
};

}  // namespace

TEST(SocketCanCodec, EncodeDecode) {
  Frame x = Frame::standard(0x1ABCDEF, {1, 2});
  x.extended = true;
  const auto raw = encode_can_frame(x);
  can_frame cf{};
  std::memcpy(&cf, raw.data(), 16);
  EXPECT_EQ(cf.can_id, 0x1ABCDEFu | CAN_EFF_FLAG);
  EXPECT_EQ(cf.can_dlc, 2);
  EXPECT_EQ(decode_can_frame(raw), x);
  Frame r = Frame::standard(0x123, {});
  r.remote = true;
  r.len = 4;
  EXPECT_EQ(decode_can_frame(encode_can_frame(r)), r);
  Frame e;
  e.error = true;
  e.id = CAN_ERR_CRTL;
  EXPECT_EQ(decode_can_frame(encode_can_frame(e)), e);
}

TEST_F(PairFixture, ReceivesStandardExtendedRemoteAndErrorFrames) {
  EXPECT_EQ(bus->name(), "vcan0");
  kernel_writes(0x190, {1, 2, 3, 4, 5, 6, 7, 8});
  kernel_writes(0x12345678 | CAN_EFF_FLAG, {0xAA});
  kernel_writes(0x7FF | CAN_RTR_FLAG, {});
  kernel_writes(CAN_ERR_FLAG | CAN_ERR_CRTL, {0, CAN_ERR_CRTL_RX_WARNING, 0, 0, 0, 0, 0, 0});
  ASSERT_TRUE(run_until(io, [&] { return rx.size() == 4; }));
  EXPECT_EQ(rx[0], Frame::standard(0x190, {1, 2, 3, 4, 5, 6, 7, 8}));
  EXPECT_TRUE(rx[1].extended);
  EXPECT_EQ(rx[1].id, 0x12345678u);
  EXPECT_TRUE(rx[2].remote);
  EXPECT_EQ(rx[2].id, 0x7FFu);
  EXPECT_TRUE(rx[3].error);
  EXPECT_EQ(rx[3].id, static_cast<std::uint32_t>(CAN_ERR_CRTL));
  EXPECT_EQ(rx[3].data[1], CAN_ERR_CRTL_RX_WARNING);
  EXPECT_EQ(bus->counters().rx_frames, 3u);
  EXPECT_EQ(bus->counters().error_frames, 1u);
  EXPECT_EQ(count(BusEvent::Kind::error_frame), 1);
}

TEST_F(PairFixture, SendsCanFrames) {
  bus->send(Frame::standard(0x610, {0x40, 0x00, 0x10, 0x00}));
  Frame x = Frame::standard(0x1F, {9});
  x.extended = true;
  bus->send(x);
  std::vector<can_frame> got;
  ASSERT_TRUE(run_until(io, [&] {
    if (auto cf = kernel_reads()) got.push_back(*cf);
    return got.size() == 2 && tx.size() == 2;
  }));
  EXPECT_EQ(got[0].can_id, 0x610u);
  EXPECT_EQ(got[0].can_dlc, 4);
  EXPECT_EQ(got[0].data[0], 0x40);
  EXPECT_EQ(got[1].can_id, 0x1Fu | CAN_EFF_FLAG);
  EXPECT_EQ(bus->counters().tx_frames, 2u);
}

TEST_F(PairFixture, SoftwareFiltersWhenTheSocketHasNoCanRawFilter) {
  bus->set_filters({{.id = 0x580, .mask = 0x780}, {.id = 0x10, .mask = 0xFF, .extended = true}});
  EXPECT_FALSE(bus->kernel_filters()) << "an AF_UNIX socket cannot take CAN_RAW_FILTER";
  kernel_writes(0x590, {1});
  kernel_writes(0x190, {2});
  kernel_writes(0x110 | CAN_EFF_FLAG, {3});
  kernel_writes(0x110, {4});  // standard: the extended filter does not match
  kernel_writes(0x58F, {5});
  ASSERT_TRUE(run_until(io, [&] { return rx.size() == 3; }));
  EXPECT_EQ(rx[0].data[0], 1);
  EXPECT_EQ(rx[1].data[0], 3);
  EXPECT_EQ(rx[2].data[0], 5);
}

TEST_F(PairFixture, MalformedDatagramIsCountedNotFatal) {
  const char junk[5] = {1, 2, 3, 4, 5};
  ASSERT_EQ(write(kernel_side, junk, sizeof junk), 5);
  kernel_writes(0x123, {1});
  ASSERT_TRUE(run_until(io, [&] { return rx.size() == 1; }));
  EXPECT_EQ(bus->counters().rx_dropped, 1u);
  EXPECT_EQ(count(BusEvent::Kind::protocol_error), 1);
  EXPECT_TRUE(bus->is_open());
}

TEST_F(PairFixture, PeerCloseIsLinkDownAndReopenFails) {
  close(kernel_side);
  kernel_side = -1;
  ASSERT_TRUE(run_until(io, [&] { return count(BusEvent::Kind::link_down) == 1; }));
  EXPECT_FALSE(bus->is_open());
  bus->send(Frame::standard(1, {}));
  EXPECT_EQ(bus->counters().tx_dropped, 1u);
  std::optional<rig::Result<void>> r;
  bus->open([&](rig::Result<void> res) { r = res; });
  ASSERT_TRUE(run_until(io, [&] { return r.has_value(); }));
  EXPECT_FALSE(r->ok());
  EXPECT_EQ(r->error(), rig::Errc::disconnected);
}

TEST(SocketCanRealInterface, OpensVcan0WhereTheKernelHasCan) {
  const int probe = socket(PF_CAN, SOCK_RAW, CAN_RAW);
  if (probe < 0)
    GTEST_SKIP() << "socket(PF_CAN, SOCK_RAW, CAN_RAW) failed (" << std::strerror(errno)
                 << "): this kernel has no SocketCAN; the socketpair tests cover the code path";
  close(probe);
  boost::asio::io_context io;
  SocketCanBus bus(io.get_executor(), {.interface = "vcan0"});
  std::optional<rig::Result<void>> r;
  bus.open([&](rig::Result<void> res) { r = res; });
  ASSERT_TRUE(run_until(io, [&] { return r.has_value(); }));
  if (!r->ok()) GTEST_SKIP() << r->error().message() << " (create it: ip link add vcan0 type vcan)";
  bus.set_filters({{.id = 0x123, .mask = 0x7FF}});
  EXPECT_TRUE(bus.kernel_filters());
  // A second socket on vcan0 sends; the first receives through its kernel filter.
  SocketCanBus other(io.get_executor(), {.interface = "vcan0"});
  other.open([](rig::Result<void>) {});
  std::vector<Frame> rx;
  bus.add_listener([&](const Frame& f, TimePoint, Direction d) {
    if (d == Direction::rx) rx.push_back(f);
  });
  ASSERT_TRUE(run_until(io, [&] { return other.is_open(); }));
  other.send(Frame::standard(0x124, {1}));
  other.send(Frame::standard(0x123, {2}));
  ASSERT_TRUE(run_until(io, [&] { return rx.size() == 1; }));
  EXPECT_EQ(rx[0].data[0], 2);
}
