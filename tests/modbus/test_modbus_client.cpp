// ModbusClient against the simulated controller over loopback: codec, config, every link fault
// seen as the right error within the deadline, and reconnection afterwards.
#include <gtest/gtest.h>
#include <modbus/modbus.h>
#include <yaml-cpp/yaml.h>

#include <cmath>

#include "drivers/modbus/modbus_client.hpp"
#include "rig/base/yaml_input.hpp"
#include "tests/modbus/sim_fixture.hpp"

using namespace std::chrono_literals;
using rig::modbus::ModbusClient;
using rig::modbus::WordOrder;
using rig::test::SimRig;
using rig::test::wait_for;

namespace {

std::chrono::milliseconds elapsed_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now() -
                                                               t0);
}

}  // namespace

TEST(FloatCodec, WordOrdersPlaceTheBytesAsLibmodbusNamesThem) {
  std::uint16_t r[2];
  rig::modbus::encode_float(1.0f, WordOrder::abcd, r);  // 0x3F800000
  EXPECT_EQ(r[0], 0x3F80);
  EXPECT_EQ(r[1], 0x0000);
  rig::modbus::encode_float(1.0f, WordOrder::cdab, r);
  EXPECT_EQ(r[0], 0x0000);
  EXPECT_EQ(r[1], 0x3F80);
  rig::modbus::encode_float(-2.5f, WordOrder::badc, r);  // 0xC0200000
  EXPECT_EQ(r[0], 0x20C0);
  EXPECT_EQ(r[1], 0x0000);
  rig::modbus::encode_float(123.456f, WordOrder::dcba, r);  // 0x42F6E979
  EXPECT_EQ(r[0], 0x79E9);
  EXPECT_EQ(r[1], 0xF642);
  for (auto order : {WordOrder::abcd, WordOrder::cdab, WordOrder::badc, WordOrder::dcba})
    for (float v : {0.0f, 1.0f, -179.999f, 180.0f, 1e-7f, 3.4e38f}) {
      rig::modbus::encode_float(v, order, r);
      EXPECT_EQ(rig::modbus::decode_float(r, order), v);
    }
}

namespace {

// An endpoint read from YAML text, its errors naming `file`.
rig::Result<rig::modbus::ModbusEndpoint> endpoint(const std::string& text,
                                                  const std::string& file) {
  return rig::modbus::load_endpoint(rig::yamlcfg::parse(text, file).value(), file);
}

}  // namespace

TEST(Endpoint, LoadsTcpAndRtuAndNamesTheLineOfAnUnknownKey) {
  auto tcp =
      endpoint("name: table\ntcp: {host: 127.0.0.1, port: 1502}\nunit_id: 1\nword_order: cdab\n",
               "lab.yaml");
  ASSERT_TRUE(tcp) << tcp.error().message();
  EXPECT_EQ(tcp->describe(), "table at 127.0.0.1:1502 unit 1");
  EXPECT_EQ(tcp->word_order, WordOrder::cdab);

  auto rtu = endpoint(
      "name: relay\nrtu: {device: /dev/ttyUSB0, baud: 19200, parity: E}\nunit_id: 2\n", "lab.yaml");
  ASSERT_TRUE(rtu) << rtu.error().message();
  EXPECT_EQ(rtu->describe(), "relay at /dev/ttyUSB0 (19200 8E1) unit 2");

  auto bad = endpoint("name: table\ntcp: {host: 127.0.0.1}\nbaudrate: 9600\n", "lab.yaml");
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message().find("lab.yaml:3"), std::string::npos) << bad.error().message();
  EXPECT_NE(bad.error().message().find("unknown key 'baudrate'"), std::string::npos);

  auto order = endpoint("tcp: {port: 1}\nword_order: abdc\n", "x");
  ASSERT_FALSE(order);
  EXPECT_NE(order.error().message().find("x:2"), std::string::npos) << order.error().message();

  auto both = endpoint("tcp: {port: 1}\nrtu: {device: a}\n", "x");
  EXPECT_FALSE(both);
  auto range = endpoint("tcp: {port: 1}\nunit_id: 300\n", "x");
  ASSERT_FALSE(range);
  EXPECT_NE(range.error().message().find("unit_id must be 1..247"), std::string::npos);
}

class ClientTest : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_TRUE(rig.start()); }
  SimRig rig;
};

TEST_F(ClientTest, ReadsAndWritesEveryRegisterKindAndReportsTransactions) {
  ModbusClient client(rig.endpoint());
  std::vector<rig::modbus::Transaction> log;
  client.set_transaction_observer([&](const rig::modbus::Transaction& t) { log.push_back(t); });

  auto in = client.read_input_registers(48, 4);
  ASSERT_TRUE(in) << in.error().message();
  EXPECT_EQ((*in)[1], 0x0100);  // profile_version
  auto di = client.read_discrete_inputs(0, 5);
  ASSERT_TRUE(di) << di.error().message();
  EXPECT_TRUE((*di)[0]);   // interlock closed
  EXPECT_TRUE((*di)[1]);   // e-stop ok
  EXPECT_FALSE((*di)[2]);  // drives not enabled
  EXPECT_TRUE((*di)[4]);   // remote

  ASSERT_TRUE(client.write_coil(0, true));
  auto coils = client.read_coils(0, 3);
  ASSERT_TRUE(coils);
  EXPECT_EQ(*coils, (std::vector<bool>{true, false, false}));
  EXPECT_TRUE(rig.table.snapshot().drives_enabled);

  const std::uint16_t wd = 750;
  ASSERT_TRUE(client.write_registers(201, std::span(&wd, 1)));
  auto hr = client.read_holding_registers(200, 2);
  ASSERT_TRUE(hr);
  EXPECT_EQ((*hr)[1], 750);
  EXPECT_EQ(rig.table.snapshot().watchdog_ms, 750);
  ASSERT_TRUE(client.write_register(200, 7));
  EXPECT_EQ(rig.table.snapshot().heartbeat_echo, 7);

  ASSERT_EQ(log.size(), 7u);
  EXPECT_EQ(log[0].function, 4);
  EXPECT_EQ(log[0].address, 48);
  EXPECT_EQ(log[0].count, 4);
  EXPECT_EQ(log[0].values[1], 0x0100);
  EXPECT_TRUE(log[0].ok);
  EXPECT_EQ(log[2].function, 5);
  EXPECT_EQ(log[2].values, std::vector<std::uint16_t>{1});
}

TEST_F(ClientTest, SeveralClientsAtOnce) {
  ModbusClient a(rig.endpoint()), b(rig.endpoint(2, "relay"));
  for (int i = 0; i < 5; ++i) {
    ASSERT_TRUE(a.read_input_registers(0, 52));
    ASSERT_TRUE(b.read_coils(0, 1));
  }
  EXPECT_EQ(rig.server.clients_connected(), 2);
}

TEST_F(ClientTest, UnknownUnitIsAnsweredWithGatewayTargetException) {
  ModbusClient client(rig.endpoint(9, "ghost"));
  auto r = client.read_input_registers(0, 1);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code().value(), EMBXGTAR);
  EXPECT_EQ(rig::modbus::classify(r.error().code()), rig::Errc::rejected);
  EXPECT_NE(r.error().message().find("check unit_id"), std::string::npos) << r.error().message();
}

TEST_F(ClientTest, NoReplyTimesOutWithinTheDeadlineThenReconnects) {
  ModbusClient client(rig.endpoint());
  ASSERT_TRUE(client.read_input_registers(0, 8));
  rig.server.set_no_reply(true);
  const auto t0 = std::chrono::steady_clock::now();
  auto r = client.read_input_registers(0, 8);
  const auto took = elapsed_since(t0);
  ASSERT_FALSE(r);
  EXPECT_TRUE(r.error().code() == std::errc::timed_out) << r.error().message();
  EXPECT_EQ(rig::modbus::classify(r.error().code()), rig::Errc::timeout);
  EXPECT_LT(took, client.endpoint().worst_case_call() + 300ms);
  EXPECT_GE(took, 450ms);
  const std::string expected = "table at 127.0.0.1:" + std::to_string(rig.server.port()) +
                               " unit 1: read input registers 0..7: Connection timed out; is the "
                               "controller on and reachable?";
  EXPECT_EQ(r.error().message(), expected);
  EXPECT_FALSE(client.connected());

  rig.server.clear_link_faults();
  const int opened = client.connections_opened();
  EXPECT_TRUE(wait_for([&] { return client.read_input_registers(0, 8).ok(); }));
  EXPECT_GT(client.connections_opened(), opened);
}

TEST_F(ClientTest, ReplyDelayBeyondTheTimeoutIsATimeoutAndAShortOneIsNot) {
  ModbusClient client(rig.endpoint());
  rig.server.set_reply_delay(50ms);
  auto fine = client.read_input_registers(0, 8);
  EXPECT_TRUE(fine) << fine.error().message();
  rig.server.set_reply_delay(1500ms);
  const auto t0 = std::chrono::steady_clock::now();
  auto late = client.read_input_registers(0, 8);
  ASSERT_FALSE(late);
  EXPECT_TRUE(late.error().code() == std::errc::timed_out);
  EXPECT_LT(elapsed_since(t0), client.endpoint().worst_case_call() + 300ms);
  rig.server.clear_link_faults();
  EXPECT_TRUE(wait_for([&] { return client.read_input_registers(0, 8).ok(); }));
}

TEST_F(ClientTest, ExceptionReplyIsRejectedAndKeepsTheLink) {
  ModbusClient client(rig.endpoint());
  ASSERT_TRUE(client.read_input_registers(0, 8));
  rig.server.set_exception_reply(MODBUS_EXCEPTION_SLAVE_OR_SERVER_BUSY);
  auto r = client.read_input_registers(0, 8);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code().value(), EMBXSBUSY);
  EXPECT_EQ(rig::modbus::classify(r.error().code()), rig::Errc::rejected);
  EXPECT_NE(r.error().message().find("busy"), std::string::npos) << r.error().message();
  EXPECT_TRUE(client.connected());
  rig.server.clear_link_faults();
  ASSERT_TRUE(client.read_input_registers(0, 8));
  EXPECT_EQ(client.connections_opened(), 1);
}

TEST_F(ClientTest, GarbageReplyIsAProtocolErrorThenReconnects) {
  ModbusClient client(rig.endpoint());
  rig.server.set_garbage_reply(true);
  const auto t0 = std::chrono::steady_clock::now();
  auto r = client.read_input_registers(0, 8);
  ASSERT_FALSE(r);
  EXPECT_LT(elapsed_since(t0), client.endpoint().worst_case_call() + 300ms);
  EXPECT_EQ(rig::modbus::classify(r.error().code()), rig::Errc::protocol) << r.error().message();
  EXPECT_NE(r.error().message().find("garbled"), std::string::npos) << r.error().message();
  EXPECT_FALSE(client.connected());
  rig.server.clear_link_faults();
  EXPECT_TRUE(wait_for([&] { return client.read_input_registers(0, 8).ok(); }));
  EXPECT_EQ(client.connections_opened(), 2);
}

TEST_F(ClientTest, DroppedConnectionIsDisconnectedThenReconnects) {
  ModbusClient client(rig.endpoint());
  ASSERT_TRUE(client.read_input_registers(0, 8));
  rig.server.set_drop_connection(true);
  const auto t0 = std::chrono::steady_clock::now();
  auto r = client.read_input_registers(0, 8);
  ASSERT_FALSE(r);
  EXPECT_LT(elapsed_since(t0), client.endpoint().worst_case_call() + 300ms);
  EXPECT_EQ(rig::modbus::classify(r.error().code()), rig::Errc::disconnected)
      << r.error().message();
  rig.server.clear_link_faults();
  EXPECT_TRUE(wait_for([&] { return client.read_input_registers(0, 8).ok(); }));
  EXPECT_GE(client.connections_opened(), 2);
}

TEST_F(ClientTest, FaultsCanTargetOneUnit) {
  ModbusClient table(rig.endpoint()), relay(rig.endpoint(2, "relay"));
  rig.server.set_fault_unit(2);
  rig.server.set_no_reply(true);
  EXPECT_TRUE(table.read_input_registers(0, 8));
  EXPECT_FALSE(relay.read_coils(0, 1));
}

TEST(ClientLink, RefusedConnectionSaysSoQuickly) {
  int port = 0;
  {
    SimRig rig;
    ASSERT_TRUE(rig.start());
    port = rig.server.port();
  }  // server gone: nothing listens on the port now
  rig::modbus::ModbusEndpoint ep;
  ep.name = "table";
  ep.link = rig::modbus::TcpLink{"127.0.0.1", port};
  ep.response_timeout = 200ms;
  ModbusClient client(ep);
  const auto t0 = std::chrono::steady_clock::now();
  auto r = client.read_input_registers(0, 8);
  ASSERT_FALSE(r);
  EXPECT_LT(elapsed_since(t0), ep.worst_case_call() + 300ms);
  EXPECT_TRUE(r.error().code() == std::errc::connection_refused) << r.error().message();
  EXPECT_NE(r.error().message().find("connect: Connection refused; is the controller on"),
            std::string::npos)
      << r.error().message();
}
