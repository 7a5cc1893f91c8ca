// ModbusClient against a hostile Modbus TCP server: a scripted raw peer (tests/can/raw_peer.hpp on
// an io thread) first answers wrongly (foreign transaction or protocol id, lying MBAP length or
// byte count, another function or unit, a trickled reply, an endless stream), then correctly.
// Each case must end in an actionable rig::Error within the response timeout plus a margin,
// without unbounded memory, and the next call must succeed on a fresh link.
#include <gtest/gtest.h>
#include <modbus/modbus.h>

#include <atomic>
#include <boost/asio/io_context.hpp>
#include <boost/asio/steady_timer.hpp>
#include <chrono>
#include <cstdint>
#include <fstream>
#include <functional>
#include <memory>
#include <string>
#include <thread>

#include "drivers/modbus/modbus_client.hpp"
#include "tests/can/raw_peer.hpp"
#include "tests/modbus/sim_fixture.hpp"

using namespace std::chrono_literals;
using rig::modbus::ModbusClient;
using rig::test::wait_for;

namespace {

constexpr auto kResponseTimeout = 300ms;
constexpr auto kMargin = 250ms;  // scheduling slack on a loaded 2-core machine

/// One Modbus TCP request as the peer parsed it from the wire.
struct Request {
  std::uint16_t tid = 0;
  std::uint8_t unit = 0;
  std::uint8_t function = 0;
  std::uint16_t address = 0;
  std::uint16_t count = 0;  ///< quantity (FC 1-4, 15, 16) or the value (FC 5, 6)
  std::string pdu;          ///< function code and data
};

std::string be16(unsigned v) {
  return {char((v >> 8) & 0xFF), char(v & 0xFF)};
}

/// An MBAP frame around `pdu`; `length` < 0 means the true length (unit id + PDU).
std::string frame(std::uint16_t tid, const std::string& pdu, std::uint8_t unit, int length = -1,
                  std::uint16_t protocol = 0) {
  return be16(tid) + be16(protocol) +
         be16(length < 0 ? unsigned(pdu.size() + 1) : unsigned(length)) + char(unit) + pdu;
}

/// Register i of a correct read reply holds address + i (tests can tell a real answer).
std::string register_data(const Request& q, int registers) {
  std::string data;
  for (int i = 0; i < registers; ++i)
    data += be16(unsigned(q.address + i));
  return data;
}

/// The correct reply PDU for the request.
std::string good_pdu(const Request& q) {
  const char fc = char(q.function);
  switch (q.function) {
    case 1:
    case 2: {
      std::string bits(std::size_t((q.count + 7) / 8), '\0');
      for (int i = 0; i < q.count; i += 2)
        bits[std::size_t(i / 8)] |= char(1 << (i % 8));
      return std::string{fc, char(bits.size())} + bits;
    }
    case 3:
    case 4:
      return std::string{fc, char(2 * q.count)} + register_data(q, q.count);
    default:  // 5, 6, 15, 16 echo address and value/quantity
      return q.pdu.substr(0, 5);
  }
}

/// A raw TCP Modbus server on 127.0.0.1:0 answering each request per a script. The script runs
/// on the peer's io thread with the request and its index over all connections (0, 1, ...).
class HostilePeer {
 public:
  using Script = std::function<void(HostilePeer&, const Request&, int index)>;

  explicit HostilePeer(Script script)
      : script_(std::move(script)),
        raw_(io_, [this](rig::test::RawPeer& raw, const std::string& rx) { on_data(raw, rx); }),
        thread_([this] { io_.run(); }) {}
  ~HostilePeer() {
    io_.stop();
    thread_.join();
  }

  std::uint16_t port() const { return raw_.port(); }
  int requests() const { return requests_; }
  std::size_t streamed() const { return streamed_; }
  bool stream_ended() const { return stream_ended_; }

  // Actions for scripts (io thread only).
  void send(const std::string& bytes) { raw_.send(bytes); }
  void answer(const Request& q) { send(frame(q.tid, good_pdu(q), q.unit)); }
  /// Sends `bytes` one at a time, `every` apart, while the connection that asked lasts.
  void trickle(std::string bytes, std::chrono::milliseconds every) {
    trickle_from(std::make_shared<std::string>(std::move(bytes)), 0, every, raw_.connections());
  }
  /// Sends `head` then `chunk` over and over until `total` bytes went out or the write fails.
  void stream(const std::string& head, std::string chunk, std::size_t total) {
    streamed_ = 0;
    stream_ended_ = false;
    auto c = std::make_shared<std::string>(std::move(chunk));
    raw_.send(head, [this, c, total](const boost::system::error_code& ec, std::size_t n) {
      streamed_ += n;
      if (ec) return void(stream_ended_ = true);
      stream_more(c, total);
    });
  }

 private:
  void on_data(rig::test::RawPeer& raw, const std::string& rx) {
    std::size_t at = 0;
    while (rx.size() >= at + 8) {
      auto byte = [&](std::size_t i) { return unsigned(std::uint8_t(rx[at + i])); };
      const std::size_t length = (byte(4) << 8) | byte(5);
      if (rx.size() < at + 6 + length) break;
      if (raw.once(std::to_string(at))) {
        Request q;
        q.tid = std::uint16_t((byte(0) << 8) | byte(1));
        q.unit = std::uint8_t(byte(6));
        q.function = std::uint8_t(byte(7));
        q.pdu = rx.substr(at + 7, length - 1);
        if (q.pdu.size() >= 5) {
          q.address = std::uint16_t((byte(8) << 8) | byte(9));
          q.count = std::uint16_t((byte(10) << 8) | byte(11));
        }
        const int index = requests_++;
        script_(*this, q, index);
      }
      at += 6 + length;
    }
  }
  void trickle_from(std::shared_ptr<std::string> bytes, std::size_t i,
                    std::chrono::milliseconds every, int connection) {
    if (i >= bytes->size() || raw_.connections() != connection || !raw_.connected()) return;
    raw_.send(bytes->substr(i, 1), [=, this](const boost::system::error_code& ec, std::size_t) {
      if (ec) return;
      auto timer = std::make_shared<boost::asio::steady_timer>(io_, every);
      timer->async_wait(
          [this, bytes, i, every, connection, timer](const boost::system::error_code& e) {
            if (!e) trickle_from(bytes, i + 1, every, connection);
          });
    });
  }
  void stream_more(std::shared_ptr<std::string> chunk, std::size_t total) {
    if (streamed_ >= total) return void(stream_ended_ = true);
    raw_.send(*chunk, [this, chunk, total](const boost::system::error_code& ec, std::size_t n) {
      streamed_ += n;
      if (ec) return void(stream_ended_ = true);
      stream_more(chunk, total);
    });
  }

  Script script_;
  boost::asio::io_context io_;
  rig::test::RawPeer raw_;
  std::atomic<int> requests_{0};
  std::atomic<std::size_t> streamed_{0};
  std::atomic<bool> stream_ended_{false};
  std::thread thread_;
};

rig::modbus::ModbusEndpoint endpoint(const HostilePeer& peer) {
  rig::modbus::ModbusEndpoint ep;
  ep.name = "table";
  ep.link = rig::modbus::TcpLink{"127.0.0.1", peer.port()};
  ep.unit_id = 1;
  ep.response_timeout = kResponseTimeout;
  ep.attempts = 1;  // each misbehaving reply shows as the call's error
  ep.backoff_initial = 10ms;
  ep.backoff_max = 50ms;
  return ep;
}

/// Peer script: the first `bad` requests get `misbehave`, the rest correct answers.
HostilePeer::Script first(int bad, std::function<void(HostilePeer&, const Request&)> misbehave) {
  return [bad, misbehave](HostilePeer& peer, const Request& q, int index) {
    if (index < bad)
      misbehave(peer, q);
    else
      peer.answer(q);
  };
}

std::chrono::milliseconds since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now() -
                                                               t0);
}

bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

/// The call failed as a protocol error whose message names `what`, within the deadline; then
/// the next read, on a new link, returns the peer's correct data.
void expect_protocol_error_then_recovery(ModbusClient& client,
                                         const std::function<rig::Result<void>()>& call,
                                         const std::string& what) {
  const auto t0 = std::chrono::steady_clock::now();
  auto r = call();
  const auto took = since(t0);
  ASSERT_FALSE(r) << "the hostile reply was accepted";
  EXPECT_EQ(rig::modbus::classify(r.error().code()), rig::Errc::protocol) << r.error().message();
  EXPECT_TRUE(contains(r.error().message(), what)) << r.error().message();
  EXPECT_TRUE(contains(r.error().message(), "table at 127.0.0.1:")) << r.error().message();
  EXPECT_LT(took, kResponseTimeout + kMargin) << r.error().message();
  EXPECT_FALSE(client.connected());

  auto again = client.read_input_registers(10, 3);
  ASSERT_TRUE(again) << again.error().message();
  EXPECT_EQ(*again, (std::vector<std::uint16_t>{10, 11, 12}));
  EXPECT_EQ(client.connections_opened(), 2);
}

rig::Result<void> read_inputs(ModbusClient& c, int address = 0, int count = 8) {
  auto r = c.read_input_registers(address, count);
  if (!r) return r.error();
  return rig::ok();
}

TEST(HostilePeer, CorrectPeerIsReadAsIs) {
  HostilePeer peer(first(0, {}));
  ModbusClient client(endpoint(peer));
  auto regs = client.read_holding_registers(100, 4);
  ASSERT_TRUE(regs) << regs.error().message();
  EXPECT_EQ(*regs, (std::vector<std::uint16_t>{100, 101, 102, 103}));
  auto bits = client.read_coils(0, 3);
  ASSERT_TRUE(bits) << bits.error().message();
  EXPECT_EQ(*bits, (std::vector<bool>{true, false, true}));
  EXPECT_TRUE(client.write_register(200, 7));
  const std::uint16_t block[3] = {1, 2, 3};
  EXPECT_TRUE(client.write_registers(100, block));
  EXPECT_TRUE(client.write_coil(1, true));
  EXPECT_TRUE(client.write_coils(0, {true, false, true}));
  EXPECT_EQ(client.connections_opened(), 1);
}

TEST(HostilePeer, WrongTransactionIdIsRejected) {
  HostilePeer peer(first(1, [](HostilePeer& p, const Request& q) {
    p.send(frame(std::uint16_t(q.tid + 1), good_pdu(q), q.unit));
  }));
  ModbusClient client(endpoint(peer));
  expect_protocol_error_then_recovery(
      client, [&] { return read_inputs(client); }, "transaction id");
}

TEST(HostilePeer, NonZeroProtocolIdIsRejected) {
  for (std::uint16_t protocol : {0x0001, 0x0100, 0xFFFF}) {
    SCOPED_TRACE(protocol);
    HostilePeer peer(first(1, [protocol](HostilePeer& p, const Request& q) {
      p.send(frame(q.tid, good_pdu(q), q.unit, -1, protocol));
    }));
    ModbusClient client(endpoint(peer));
    expect_protocol_error_then_recovery(
        client, [&] { return read_inputs(client); }, "protocol id");
  }
}

TEST(HostilePeer, MbapLengthLongerThanTheReplyFailsWithinTheDeadline) {
  HostilePeer peer(first(1, [](HostilePeer& p, const Request& q) {
    const std::string pdu = good_pdu(q);
    p.send(frame(q.tid, pdu, q.unit, int(pdu.size()) + 1 + 20));
  }));
  ModbusClient client(endpoint(peer));
  expect_protocol_error_then_recovery(
      client, [&] { return read_inputs(client); }, "MBAP length");
}

TEST(HostilePeer, MbapLengthShorterThanTheReplyIsRejected) {
  HostilePeer peer(first(
      1, [](HostilePeer& p, const Request& q) { p.send(frame(q.tid, good_pdu(q), q.unit, 3)); }));
  ModbusClient client(endpoint(peer));
  expect_protocol_error_then_recovery(
      client, [&] { return read_inputs(client); }, "MBAP length");
}

TEST(HostilePeer, ByteCountPromisingMoreThanSentTimesOutWithinTheDeadline) {
  // The MBAP length matches the bytes sent, but the byte count promises 16 data bytes and only
  // 10 come: the client waits for the rest no longer than its response timeout.
  HostilePeer peer(first(1, [](HostilePeer& p, const Request& q) {
    p.send(frame(q.tid, std::string{char(q.function), char(16)} + register_data(q, 5), q.unit));
  }));
  ModbusClient client(endpoint(peer));
  const auto t0 = std::chrono::steady_clock::now();
  auto r = client.read_input_registers(0, 8);
  const auto took = since(t0);
  ASSERT_FALSE(r);
  EXPECT_EQ(rig::modbus::classify(r.error().code()), rig::Errc::timeout) << r.error().message();
  EXPECT_GE(took, kResponseTimeout - 20ms);
  EXPECT_LT(took, kResponseTimeout + kMargin);
  EXPECT_FALSE(client.connected());
  auto again = client.read_input_registers(10, 3);
  ASSERT_TRUE(again) << again.error().message();
  EXPECT_EQ(*again, (std::vector<std::uint16_t>{10, 11, 12}));
}

TEST(HostilePeer, ByteCountDisagreeingWithTheQuantityIsRejected) {
  for (int registers : {4, 10}) {  // fewer and more registers than the 8 asked for
    SCOPED_TRACE(registers);
    HostilePeer peer(first(1, [registers](HostilePeer& p, const Request& q) {
      p.send(frame(q.tid,
                   std::string{char(q.function), char(2 * registers)} + register_data(q, registers),
                   q.unit));
    }));
    ModbusClient client(endpoint(peer));
    expect_protocol_error_then_recovery(
        client,
        [&]() -> rig::Result<void> {
          auto r = client.read_holding_registers(0, 8);
          if (!r) return r.error();
          return rig::ok();
        },
        "byte count");
  }
}

TEST(HostilePeer, OddByteCountIsRejected) {
  HostilePeer peer(first(1, [](HostilePeer& p, const Request& q) {
    p.send(frame(q.tid, std::string{char(q.function), char(15)} + register_data(q, 8).substr(0, 15),
                 q.unit));
  }));
  ModbusClient client(endpoint(peer));
  expect_protocol_error_then_recovery(
      client, [&] { return read_inputs(client); }, "byte count");
}

TEST(HostilePeer, ReplyForAnotherFunctionIsRejected) {
  HostilePeer peer(first(1, [](HostilePeer& p, const Request& q) {
    Request other = q;
    other.function = 3;  // a holding-register answer to an input-register request
    p.send(frame(q.tid, good_pdu(other), q.unit));
  }));
  ModbusClient client(endpoint(peer));
  expect_protocol_error_then_recovery(
      client, [&] { return read_inputs(client); }, "function");
}

TEST(HostilePeer, ExceptionForAnotherFunctionIsRejected) {
  HostilePeer peer(first(1, [](HostilePeer& p, const Request& q) {
    p.send(frame(q.tid, std::string{char(0x83), char(2)}, q.unit));
  }));
  ModbusClient client(endpoint(peer));
  expect_protocol_error_then_recovery(
      client, [&] { return read_inputs(client); }, "function");
}

TEST(HostilePeer, ReplyFromAnotherUnitIsRejected) {
  HostilePeer peer(first(1, [](HostilePeer& p, const Request& q) {
    p.send(frame(q.tid, good_pdu(q), std::uint8_t(q.unit + 6)));
  }));
  ModbusClient client(endpoint(peer));
  expect_protocol_error_then_recovery(
      client, [&] { return read_inputs(client); }, "unit id 7");
}

TEST(HostilePeer, WriteEchoWithAnotherValueIsRejected) {
  HostilePeer peer(first(1, [](HostilePeer& p, const Request& q) {
    std::string echo = q.pdu.substr(0, 5);
    echo[4] = char(echo[4] ^ 0x01);
    p.send(frame(q.tid, echo, q.unit));
  }));
  ModbusClient client(endpoint(peer));
  expect_protocol_error_then_recovery(
      client, [&] { return client.write_register(200, 7); }, "echo");
}

TEST(HostilePeer, SlowLorisReplyTimesOutWithinTheDeadline) {
  // One byte every 40 ms: each byte comes well inside any inter-byte timeout, but the whole
  // 25-byte reply would take a second.
  HostilePeer peer(first(1, [](HostilePeer& p, const Request& q) {
    p.trickle(frame(q.tid, good_pdu(q), q.unit), 40ms);
  }));
  ModbusClient client(endpoint(peer));
  const auto t0 = std::chrono::steady_clock::now();
  auto r = client.read_input_registers(0, 8);
  const auto took = since(t0);
  ASSERT_FALSE(r) << "took " << took.count() << " ms";
  EXPECT_EQ(rig::modbus::classify(r.error().code()), rig::Errc::timeout) << r.error().message();
  EXPECT_TRUE(contains(r.error().message(), "timed out")) << r.error().message();
  EXPECT_LT(took, kResponseTimeout + kMargin);
  EXPECT_FALSE(client.connected());
  auto again = client.read_input_registers(10, 3);
  ASSERT_TRUE(again) << again.error().message();
  EXPECT_EQ(*again, (std::vector<std::uint16_t>{10, 11, 12}));
  EXPECT_EQ(client.connections_opened(), 2);
}

long resident_kib() {
  std::ifstream status("/proc/self/status");
  std::string key;
  while (status >> key) {
    long value = 0;
    if (key == "VmRSS:" && status >> value) return value;
    status.ignore(1 << 12, '\n');
  }
  return -1;
}

TEST(HostilePeer, EndlessStreamIsCutAtOneFrame) {
  // A plausible header (right transaction id, MBAP length 65535) followed by 256 MiB of bytes:
  // the client reads one bounded frame, rejects it, and drops the link, so the peer's writes fail
  // long before the stream ends.
  constexpr std::size_t total = std::size_t(256) << 20;
  HostilePeer peer(first(1, [](HostilePeer& p, const Request& q) {
    p.stream(frame(q.tid, std::string{char(q.function), char(16)}, q.unit, 0xFFFF),
             std::string(64 * 1024, '\x5A'), total);
  }));
  ModbusClient client(endpoint(peer));
  const long rss_before = resident_kib();
  const auto t0 = std::chrono::steady_clock::now();
  auto r = client.read_input_registers(0, 8);
  const auto took = since(t0);
  ASSERT_FALSE(r);
  EXPECT_EQ(rig::modbus::classify(r.error().code()), rig::Errc::protocol) << r.error().message();
  EXPECT_TRUE(contains(r.error().message(), "MBAP length")) << r.error().message();
  EXPECT_LT(took, kResponseTimeout + kMargin);
  EXPECT_FALSE(client.connected());
  ASSERT_TRUE(wait_for([&] { return peer.stream_ended(); }, 10s));
  EXPECT_LT(peer.streamed(), total / 4) << "the client kept reading the stream";
  EXPECT_LT(resident_kib() - rss_before, 32 * 1024) << "resident memory grew with the stream";

  auto again = client.read_input_registers(10, 3);
  ASSERT_TRUE(again) << again.error().message();
  EXPECT_EQ(*again, (std::vector<std::uint16_t>{10, 11, 12}));
}

}  // namespace
