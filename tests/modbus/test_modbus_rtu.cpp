// Modbus RTU over a socat pseudo-terminal pair: the simulator serves one end, the client the
// other. Skips when socat is not installed.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <modbus/modbus.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>

#include "drivers/modbus/modbus_client.hpp"
#include "tests/modbus/sim_fixture.hpp"

extern char** environ;

using namespace std::chrono_literals;

namespace {

class SocatPair {
 public:
  SocatPair() {
    dir_ = std::filesystem::temp_directory_path() /
           ("rig-rtu-" + std::to_string(getpid()) + "-" + std::to_string(counter_++));
    std::filesystem::create_directories(dir_);
    a_ = (dir_ / "a").string();
    b_ = (dir_ / "b").string();
    const std::string pa = "pty,raw,echo=0,link=" + a_, pb = "pty,raw,echo=0,link=" + b_;
    const char* argv[] = {"socat", "-d", "-d", pa.c_str(), pb.c_str(), nullptr};
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 2, "/dev/null", O_WRONLY, 0);
    if (posix_spawnp(&pid_, "socat", &fa, nullptr, const_cast<char**>(argv), environ) != 0)
      pid_ = -1;
    posix_spawn_file_actions_destroy(&fa);
  }
  ~SocatPair() {
    if (pid_ > 0) {
      kill(pid_, SIGTERM);
      waitpid(pid_, nullptr, 0);
    }
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  bool ready() {
    return pid_ > 0 &&
           rig::test::wait_for(
               [&] { return std::filesystem::exists(a_) && std::filesystem::exists(b_); }, 5s);
  }
  const std::string& a() const { return a_; }
  const std::string& b() const { return b_; }

 private:
  static inline int counter_ = 0;
  std::filesystem::path dir_;
  std::string a_, b_;
  pid_t pid_ = -1;
};

bool have_socat() {
  return std::system("command -v socat >/dev/null 2>&1") == 0;
}

class RtuTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!have_socat()) GTEST_SKIP() << "socat is not installed (apt-get install socat)";
    pair_ = std::make_unique<SocatPair>();
    ASSERT_TRUE(pair_->ready()) << "socat did not create the pty pair";
    server_ = std::make_unique<rig::sim::ModbusSimServer>(
        rig::sim::SimServerConfig{.link = rig::modbus::RtuLink{pair_->a(), 115200, 'N', 8, 1}},
        table_, &relay_);
    auto r = server_->start();
    ASSERT_TRUE(r) << r.error().message();
  }
  rig::modbus::ModbusEndpoint endpoint(int unit) {
    rig::modbus::ModbusEndpoint ep;
    ep.name = unit == 1 ? "table" : "relay";
    ep.link = rig::modbus::RtuLink{pair_->b(), 115200, 'N', 8, 1};
    ep.unit_id = unit;
    ep.response_timeout = 500ms;
    ep.attempts = 1;
    ep.backoff_initial = 10ms;
    ep.backoff_max = 50ms;
    return ep;
  }

  rig::sim::SimTable table_{rig::sim::SimTableConfig{}};
  rig::sim::SimRelay relay_;
  std::unique_ptr<SocatPair> pair_;
  std::unique_ptr<rig::sim::ModbusSimServer> server_;
};

}  // namespace

TEST_F(RtuTest, ServesTheTableAndTheRelayOnOneLine) {
  rig::modbus::ModbusClient table(endpoint(1));
  auto in = table.read_input_registers(48, 4);
  ASSERT_TRUE(in) << in.error().message();
  EXPECT_EQ((*in)[1], 0x0100);
  ASSERT_TRUE(table.write_coil(0, true));
  EXPECT_TRUE(table_.snapshot().drives_enabled);
  std::uint16_t block[8] = {2, 0, 0, 0, 0, 0, 0, 1};
  table.encode_float(10.0f, &block[3]);
  table.encode_float(100.0f, &block[5]);
  ASSERT_TRUE(table.write_registers(100, block));
  EXPECT_EQ(table_.snapshot().axes[0].ack_seq, 1);
  EXPECT_EQ(table_.snapshot().axes[0].state, rig::table::AxisState::rate);

  rig::modbus::ModbusClient relay(endpoint(2));
  ASSERT_TRUE(relay.write_coil(0, true));
  EXPECT_TRUE(relay_.coil());
  auto coil = relay.read_coils(0, 1);
  ASSERT_TRUE(coil) << coil.error().message();
  EXPECT_TRUE((*coil)[0]);
}

TEST_F(RtuTest, UnknownUnitIsSilentAndBadCrcIsAProtocolError) {
  rig::modbus::ModbusClient ghost(endpoint(7));
  auto r = ghost.read_input_registers(0, 1);
  ASSERT_FALSE(r);
  EXPECT_TRUE(r.error().code() == std::errc::timed_out) << r.error().message();

  rig::modbus::ModbusClient table(endpoint(1));
  server_->set_garbage_reply(true);
  auto g = table.read_input_registers(0, 8);
  ASSERT_FALSE(g);
  EXPECT_EQ(g.error().code().value(), EMBBADCRC) << g.error().message();
  server_->clear_link_faults();
  EXPECT_TRUE(rig::test::wait_for([&] { return table.read_input_registers(0, 8).ok(); }));
}
