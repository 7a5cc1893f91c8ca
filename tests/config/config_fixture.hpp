#pragma once
// The rig configuration's test fixture (tests/config/test_config.cpp and rigd's start in
// tests/daemon/test_start.cpp): a temporary directory with a table profile, a complete valid
// configuration that a test edits one line of, and the checks of an error's file:line.
//
//   TEST_F(ConfigTest, UnknownKeyNamesItsLine) {
//     expect_error(good() + "extra: 1\n", 34, "unknown key 'extra'");  // file:34: ...
//   }
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <string>

#include "rig/config/config.hpp"
#include "tests/base/temp_dir.hpp"

namespace rig::test {

namespace fs = std::filesystem;

class ConfigTest : public ::testing::Test {
 protected:
  void SetUp() override {
    fs::create_directories(dir_ / "tables");
    // The configuration loads its table profile (the axis count comes from it).
    fs::copy_file(fs::path(RIG_SOURCE_DIR) / "config/tables/generic-3axis.yaml",
                  dir_ / "tables" / "t.yaml", fs::copy_options::overwrite_existing);
  }

  // A complete, valid configuration; tests edit one line of it.
  std::string good() const {
    return R"(table:
  profile: tables/t.yaml
  endpoint: {tcp: {host: 127.0.0.1, port: 1502}, unit_id: 1}
  watchdog_ms: 1000
  heartbeat_ms: 200
  poll_ms: 100
  move: {speed_dps: 20, accel_dps2: 20}
  survey: {base_azimuth_deg: 1.5, base_tilt_roll_deg: 0.01, base_tilt_pitch_deg: -0.02}
relay:
  endpoint: {tcp: {host: 127.0.0.1, port: 1502}, unit_id: 2}
can:
  transport: socketcand
  host: 127.0.0.1
  port: 29536
  bus: vcan0
ins:
  node_id: 0x10
  sdo_timeout_ms: 500
  heartbeat_period_ms: 100
  heartbeat_timeout_ms: 350
limits:
  inner: {travel_deg: continuous, max_rate_dps: 60, max_accel_dps2: 60}
  middle: {travel_deg: [-95, 95], max_rate_dps: 50, max_accel_dps2: 40}
  outer: {travel_deg: continuous, max_rate_dps: 60, max_accel_dps2: 60}
  misalignment_limit_deg: 1.0
sensor:
  accel_bias_ug: 80
  latitude_deg: 48
api:
  socket: rigd.sock
  mode: "0660"
sessions:
  dir: sessions
)";
  }

  // good() with `table: none`: a bench without a table (no table section, no axis limits).
  std::string table_none() {
    std::string text = good();
    text.replace(0, text.find("relay:"), "table: none\n");
    return replace(text,
                   "  inner: {travel_deg: continuous, max_rate_dps: 60, max_accel_dps2: 60}\n"
                   "  middle: {travel_deg: [-95, 95], max_rate_dps: 50, max_accel_dps2: 40}\n"
                   "  outer: {travel_deg: continuous, max_rate_dps: 60, max_accel_dps2: 60}\n",
                   "");
  }

  rig::Result<rig::config::RigConfig> parse(const std::string& text) {
    return rig::config::parse_config(text, dir_ / "rig.yaml");
  }

  std::string replace(std::string text, const std::string& from, const std::string& to) {
    auto at = text.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    return text.replace(at, from.size(), to);
  }

  void expect_error(const std::string& text, int line, const std::string& words) {
    auto cfg = parse(text);
    ASSERT_FALSE(cfg.ok());
    const std::string& msg = cfg.error().message();
    std::string where = (dir_ / "rig.yaml").string() + ":" + std::to_string(line) + ":";
    EXPECT_EQ(msg.rfind(where, 0), 0u) << msg;
    EXPECT_NE(msg.find(words), std::string::npos) << msg;
  }

  // `command`'s exit status (stdout and stderr into `out`); -1 when it did not exit.
  static int run(const std::string& command, std::string& out) {
    out.clear();
    FILE* pipe = ::popen(command.c_str(), "r");
    if (pipe == nullptr) return -1;
    char buf[4096];
    for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, pipe)) > 0;)
      out.append(buf, n);
    const int status = ::pclose(pipe);
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }

  TempDir dir_{"rig-config-test"};
};

}  // namespace rig::test
