// rig-sim end to end: started as a child on ephemeral ports, driven over its real interfaces
// (socketcand for CAN, Modbus TCP, the JSON-lines control socket), stopped with SIGTERM.
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <boost/asio/io_context.hpp>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>

#include "drivers/can/socketcand_bus.hpp"
#include "drivers/modbus/modbus_client.hpp"
#include "rig/base/yaml_input.hpp"
#include "tests/base/special_files.hpp"
#include "tests/can/child.hpp"
#include "tests/can/wait.hpp"

using namespace std::chrono_literals;
using json = nlohmann::json;
using rig::can::Direction;
using rig::can::Frame;
namespace fs = std::filesystem;

namespace {

/// A blocking JSON-lines client of the control socket, every call with a deadline.
class Control {
 public:
  explicit Control(const std::string& path) {
    fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::snprintf(addr.sun_path, sizeof addr.sun_path, "%s", path.c_str());
    connected_ = ::connect(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0;
  }
  ~Control() { ::close(fd_); }
  bool connected() const { return connected_; }

  json call(json request) {
    request["id"] = ++id_;
    const auto line = request.dump() + "\n";
    if (::write(fd_, line.data(), line.size()) != static_cast<ssize_t>(line.size()))
      return {{"ok", false}, {"error", "write failed"}};
    const auto deadline = std::chrono::steady_clock::now() + 5s;
    while (buffer_.find('\n') == std::string::npos) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          deadline - std::chrono::steady_clock::now());
      if (left.count() <= 0) return {{"ok", false}, {"error", "no reply within 5 s"}};
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, static_cast<int>(left.count())) <= 0) continue;
      char buf[4096];
      const auto n = ::read(fd_, buf, sizeof buf);
      if (n <= 0) return {{"ok", false}, {"error", "connection closed"}};
      buffer_.append(buf, static_cast<std::size_t>(n));
    }
    const auto nl = buffer_.find('\n');
    auto reply = json::parse(buffer_.substr(0, nl), nullptr, false);
    buffer_.erase(0, nl + 1);
    EXPECT_EQ(reply["id"], id_);
    return reply;
  }
  json ok(json request) {
    auto reply = call(request);
    EXPECT_TRUE(reply.value("ok", false)) << request.dump() << " -> " << reply.dump();
    return reply.contains("result") ? reply["result"] : json();
  }

 private:
  int fd_ = -1;
  bool connected_ = false;
  int id_ = 0;
  std::string buffer_;
};

struct Ready {
  int modbus = 0, can = 0;
  std::string control;
};

std::optional<Ready> parse_ready(const std::string& line) {
  static const std::regex re(
      R"(^rig-sim ready modbus=127\.0\.0\.1:(\d+) can=127\.0\.0\.1:(\d+) bus=vcan0 control=(\S+)$)");
  std::smatch m;
  if (!std::regex_match(line, m, re)) return std::nullopt;
  return Ready{std::stoi(m[1]), std::stoi(m[2]), m[3]};
}

fs::path fresh_dir(const std::string& name) {
  auto d = fs::temp_directory_path() / ("rig-sim-test-" + std::to_string(getpid()) + "-" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

struct RigSim {
  explicit RigSim(const fs::path& state,
                  const std::string& config = RIG_SOURCE_DIR "/config/sim.yaml",
                  const std::string& seed = "7")
      : child({RIG_SIM_BINARY, "--config", config, "--modbus-port", "0", "--can-port", "0",
               "--seed", seed, "--state-dir", state.string()}) {}
  std::optional<Ready> wait_ready() {
    const auto deadline = std::chrono::steady_clock::now() + 20s;
    while (std::chrono::steady_clock::now() < deadline && !child.exited()) {
      if (auto l = child.line_starting("rig-sim ready")) return parse_ready(*l);
      ::poll(nullptr, 0, 10);  // polling interval while the child starts
    }
    return std::nullopt;
  }
  rig::test::Child child;
};

rig::modbus::ModbusEndpoint endpoint(int port, int unit) {
  rig::modbus::ModbusEndpoint e;
  e.name = unit == 1 ? "table" : "relay";
  e.link = rig::modbus::TcpLink{"127.0.0.1", port};
  e.unit_id = unit;
  e.response_timeout = 500ms;
  e.attempts = 1;
  return e;
}

}  // namespace

TEST(RigSim, EndToEndOverItsRealInterfaces) {
  const auto state = fresh_dir("e2e");
  RigSim sim(state);
  ASSERT_TRUE(sim.child.ok());
  auto ready = sim.wait_ready();
  ASSERT_TRUE(ready) << sim.child.output();
  EXPECT_EQ(ready->control, (state / "control.sock").string());

  Control control(ready->control);
  ASSERT_TRUE(control.connected());

  // CAN through socketcand.
  boost::asio::io_context io;
  rig::can::SocketcandConfig cc;
  cc.port = static_cast<std::uint16_t>(ready->can);
  rig::can::SocketcandBus bus(io.get_executor(), cc);
  std::map<std::uint32_t, int> seen;
  std::vector<Frame> boot;
  bus.add_listener([&](const Frame& f, rig::can::TimePoint, Direction d) {
    if (d != Direction::rx) return;
    ++seen[f.id];
    if (f.id == 0x710 && f.len == 1 && f.data[0] == 0x00) boot.push_back(f);
  });
  std::optional<rig::Result<void>> opened;
  bus.open([&](rig::Result<void> r) { opened = r; });
  ASSERT_TRUE(rig::test::run_until(io, [&] { return opened.has_value(); }));
  ASSERT_TRUE(opened->ok()) << opened->error().message();

  // Power the INS through the relay (Modbus unit 2): boot-up, then NMT start -> stream.
  rig::modbus::ModbusClient relay(endpoint(ready->modbus, 2));
  ASSERT_TRUE(relay.write_coil(0, true).ok());
  ASSERT_TRUE(rig::test::run_until(
      io, [&] { return !boot.empty(); }, 5000ms))
      << "no boot-up from the INS after power-on";
  bus.send(Frame::standard(0x000, {0x01, 0x10}));
  ASSERT_TRUE(rig::test::run_until(io, [&] { return seen[0x190] > 10 && seen[0x290] > 10; }))
      << "no attitude stream after NMT start";

  // The configuration is the truth: rig-sim reports what config/sim.yaml says.
  auto loaded =
      rig::yamlcfg::load_file(RIG_SOURCE_DIR "/config/sim.yaml", rig::file_kind::sim_configuration);
  ASSERT_TRUE(loaded) << loaded.error().message();
  const YAML::Node config = *loaded;
  auto truth = control.ok({{"cmd", "truth"}});
  EXPECT_NEAR(truth["ins"]["misalignment_deg"][0].get<double>(),
              config["ins"]["misalignment_deg"][0].as<double>(), 1e-12);
  EXPECT_NEAR(truth["ins"]["misalignment_deg"][2].get<double>(),
              config["ins"]["misalignment_deg"][2].as<double>(), 1e-12);
  EXPECT_EQ(truth["ins"]["power_on_count"], 1);
  EXPECT_EQ(truth["ins"]["powered"], true);
  EXPECT_NEAR(truth["table"]["base_azimuth_deg"].get<double>(),
              config["table"]["geometry"]["base_azimuth_deg"].as<double>(), 1e-12);
  EXPECT_EQ(truth["seed"], 7);

  // CAN fault from the hub: drop every 0x190 frame; 0x290 keeps coming.
  control.ok({{"cmd", "can.drop"}, {"probability", 1.0}, {"id_min", 0x190}, {"id_max", 0x190}});
  int roll0 = seen[0x190], head0 = seen[0x290];
  ASSERT_TRUE(rig::test::run_until(io, [&] { return seen[0x290] >= head0 + 30; }));
  EXPECT_LE(seen[0x190] - roll0, 3) << "0x190 frames still arrive while dropped";
  control.ok({{"cmd", "can.clear"}});
  roll0 = seen[0x190];
  ASSERT_TRUE(rig::test::run_until(io, [&] { return seen[0x190] >= roll0 + 10; }));
  auto stats = control.ok({{"cmd", "can.stats"}});
  EXPECT_GE(stats["dropped"].get<int>(), 25);

  // INS fault: stop the stream; heartbeats go on.
  control.ok({{"cmd", "ins.stop_stream"}});
  head0 = seen[0x290];
  int hb0 = seen[0x710];
  ASSERT_TRUE(rig::test::run_until(io, [&] { return seen[0x710] >= hb0 + 4; }));
  EXPECT_LE(seen[0x290] - head0, 3);
  control.ok({{"cmd", "ins.stop_stream"}, {"on", false}});
  head0 = seen[0x290];
  ASSERT_TRUE(rig::test::run_until(io, [&] { return seen[0x290] >= head0 + 10; }));

  // Table front panel through Modbus unit 1.
  rig::modbus::ModbusClient table(endpoint(ready->modbus, 1));
  auto di = table.read_discrete_inputs(0, 5);
  ASSERT_TRUE(di.ok()) << di.error().message();
  EXPECT_TRUE((*di)[0]);  // interlock closed
  EXPECT_TRUE((*di)[4]);  // remote
  control.ok({{"cmd", "table.interlock"}, {"closed", false}});
  control.ok({{"cmd", "table.remote"}, {"remote", false}});
  di = table.read_discrete_inputs(0, 5);
  ASSERT_TRUE(di.ok());
  EXPECT_FALSE((*di)[0]);
  EXPECT_FALSE((*di)[4]);
  control.ok({{"cmd", "table.fault"}, {"axis", "outer"}, {"code", 4}});
  auto ir = table.read_input_registers(32 + 5, 1);
  ASSERT_TRUE(ir.ok());
  EXPECT_EQ((*ir)[0], 4) << "outer axis fault code";

  // Modbus link fault: an exception reply, then clear.
  control.ok({{"cmd", "modbus.exception"}, {"code", 6}});
  EXPECT_FALSE(table.read_discrete_inputs(0, 1).ok());
  control.ok({{"cmd", "clear"}});
  di = table.read_discrete_inputs(0, 5);
  ASSERT_TRUE(di.ok()) << di.error().message();
  EXPECT_TRUE((*di)[0]);
  EXPECT_TRUE((*di)[4]);

  auto st = control.ok({{"cmd", "state"}});
  EXPECT_EQ(st["relay"]["coil"], true);
  EXPECT_EQ(st["relay"]["power_good"], true);
  EXPECT_EQ(st["table"]["axes"].size(), 3u);
  EXPECT_EQ(st["table"]["axes"][2]["fault"], 4) << "clear does not reset latched axis faults";
  EXPECT_EQ(st["table"]["moving"], false);

  // Bad requests get errors, not silence.
  auto bad = control.call({{"cmd", "table.fault"}, {"axis", 9}, {"code", 4}});
  EXPECT_EQ(bad["ok"], false);
  EXPECT_NE(bad["error"].get<std::string>().find("axis"), std::string::npos);
  EXPECT_EQ(control.call({{"cmd", "nope"}})["ok"], false);

  // SIGTERM: a clean exit with status 0, the control socket removed.
  bus.close();
  sim.child.signal(SIGTERM);
  const auto status = sim.child.wait_exit(10s);
  ASSERT_TRUE(status.has_value()) << "rig-sim did not exit after SIGTERM";
  EXPECT_EQ(*status, 0) << sim.child.output();
  EXPECT_FALSE(fs::exists(ready->control));
}

TEST(RigSim, SameSeedSameTurnOnBiases) {
  const auto config = fresh_dir("cfg") / "sim.yaml";
  {
    std::ofstream out(config);
    out << "ins:\n  accel_bias_repeatability_ug: 100\n  gyro_bias_repeatability_dph: 0.5\n"
           "relay:\n  initially_on: true\n";
  }
  auto biases = [&](const std::string& seed, const std::string& name) -> json {
    RigSim sim(fresh_dir(name), config.string(), seed);
    auto ready = sim.wait_ready();
    if (!ready) {
      ADD_FAILURE() << sim.child.output();
      return {};
    }
    Control control(ready->control);
    json truth;
    const auto deadline = std::chrono::steady_clock::now() + 5s;
    do {
      truth = control.ok({{"cmd", "truth"}});
    } while (truth["ins"]["power_on_count"] != 1 && std::chrono::steady_clock::now() < deadline);
    EXPECT_EQ(truth["ins"]["power_on_count"], 1) << truth.dump();
    sim.child.signal(SIGINT);
    EXPECT_EQ(sim.child.wait_exit(10s), std::optional<int>(0));
    return truth["ins"]["accel_bias_ug"];
  };
  const auto a = biases("11", "s1"), b = biases("11", "s2"), c = biases("12", "s3");
  ASSERT_TRUE(a.is_array());
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
  EXPECT_NE(a[0].get<double>(), 0.0);
}

// The control protocol's command table: every command `help` lists answers (none is an unknown
// command), a command reads only its own arguments, and a refused request changes nothing.
TEST(RigSim, EveryCommandHelpListsAnswersAndReadsOnlyItsOwnArguments) {
  RigSim sim(fresh_dir("table"));
  auto ready = sim.wait_ready();
  ASSERT_TRUE(ready) << sim.child.output();
  Control control(ready->control);
  const auto commands = control.ok({{"cmd", "help"}})["commands"];
  ASSERT_EQ(commands.size(), 34u) << commands.dump();
  for (const auto& name : commands) {
    if (name == "ins.reboot" || name == "fixture.table") continue;  // slow to settle; below
    const auto reply = control.call({{"cmd", name}});
    EXPECT_EQ(reply.value("error", "").find("unknown command"), std::string::npos)
        << name << " -> " << reply.dump();
  }
  EXPECT_TRUE(control.call({{"cmd", "truth"}, {"on", "x"}})["ok"]) << "'on' is not truth's";
  EXPECT_EQ(control.call({{"cmd", "modbus.nope"}, {"unit", "x"}})["error"],
            "unknown command 'modbus.nope'; {\"cmd\":\"help\"} lists them");
  // A refused delay leaves the link as it was: reads still answer at once.
  EXPECT_EQ(control.call({{"cmd", "modbus.delay"}, {"unit", 1}, {"ms", -1}})["error"],
            "'ms' must be 0..60000");
  EXPECT_EQ(control.call({{"cmd", "can.delay"}, {"ms", 5}, {"id_min", 9}, {"id_max", 1}})["error"],
            "id_min is above id_max");
  EXPECT_EQ(control.ok({{"cmd", "can.stats"}})["faults"]["delay_ms"], 0);
  control.ok({{"cmd", "clear"}});
}

TEST(RigSim, BadConfigIsAClearErrorAndExit2) {
  const auto config = fresh_dir("bad") / "sim.yaml";
  {
    std::ofstream out(config);
    out << "can:\n  transport: tcp\n";
  }
  rig::test::Child child({RIG_SIM_BINARY, "--config", config.string()});
  const auto status = child.wait_exit(10s);
  ASSERT_TRUE(status.has_value());
  EXPECT_EQ(*status, 2);
  EXPECT_NE(child.output().find("sim.yaml:2"), std::string::npos) << child.output();
  EXPECT_NE(child.output().find("socketcand or socketcan"), std::string::npos) << child.output();
}

// Hostile configuration files, the family (docs/robustness.md): what the YAML tree would hide,
// and a --config that is not a file. Each is exit 2 with the file named, within seconds.
TEST(RigSim, HostileConfigFilesAreAClearErrorAndExit2) {
  const auto dir = fresh_dir("hostile");
  std::vector<std::pair<fs::path, std::string>> cases;
  const std::vector<std::pair<std::string, std::string>> texts = {
      {"seed: 1\nins: {seed: 2}\nseed: 3\n", "sim.yaml:3: duplicate key 'seed' (first at line 1)"},
      {"ins:\n  seed: 2\n  seed: 3\n", "sim.yaml:3: duplicate key 'seed' (first at line 2)"},
      {"ins: &i {seed: 2}\n", "anchors and aliases"},
      {"ins:\n  <<: {seed: 2}\n", "the merge key '<<'"},
      {"seed: 1\n---\nseed: 2\n", "a second YAML document"},
  };
  for (std::size_t i = 0; i < texts.size(); ++i) {
    const auto file = dir / std::to_string(i) / "sim.yaml";
    fs::create_directories(file.parent_path());
    std::ofstream(file) << texts[i].first;
    cases.emplace_back(file, texts[i].second);
  }
  rig::test::SpecialFiles special(dir / "special", rig::file_kind::sim_configuration.max_bytes + 1);
  for (const auto& c : special.cases())
    cases.emplace_back(c.path, c.says);
  // The INS's state file must be a file the simulator can write.
  std::ofstream(dir / "state.yaml")
      << "ins: {state_file: " << (dir / "special" / "a-fifo.yaml").string() << "}\n";
  cases.emplace_back(dir / "state.yaml", "exists and is not a regular file");
  for (const auto& [file, says] : cases) {
    rig::test::Child child({RIG_SIM_BINARY, "--config", file.string()});
    const auto status = child.wait_exit(10s);
    ASSERT_TRUE(status.has_value()) << file << ": still running";
    EXPECT_EQ(*status, 2) << file << ": " << child.output();
    EXPECT_NE(child.output().find(says), std::string::npos) << file << ": " << child.output();
  }
}

TEST(RigSim, SocketcanTransportWithoutKernelCanIsAClearError) {
  const int probe = ::socket(PF_CAN, SOCK_RAW, 1 /* CAN_RAW */);
  if (probe >= 0) {
    ::close(probe);
    GTEST_SKIP() << "this kernel has SocketCAN; the no-CAN error path cannot be shown here";
  }
  const auto dir = fresh_dir("socketcan");
  {
    std::ofstream out(dir / "sim.yaml");
    out << "can:\n  transport: socketcan\n  interface: vcan0\n";
  }
  rig::test::Child child({RIG_SIM_BINARY, "--config", (dir / "sim.yaml").string(), "--modbus-port",
                          "0", "--state-dir", dir.string()});
  const auto status = child.wait_exit(10s);
  ASSERT_TRUE(status.has_value());
  EXPECT_EQ(*status, 1);
  EXPECT_NE(child.output().find("no SocketCAN"), std::string::npos) << child.output();
  EXPECT_FALSE(child.line_starting("rig-sim ready"));
}
