// rigd's start from a configuration (rig/daemon/daemon.hpp) and `rigd --check-config`: what it
// refuses at start and says, and the status of devices nobody answers for. The configuration's
// own checks are tests/config/test_config.cpp, on the same fixture.
#include <gtest/gtest.h>

#include <boost/asio/io_context.hpp>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>

#include "rig/base/text_file.hpp"
#include "rig/config/config.hpp"
#include "rig/daemon/daemon.hpp"
#include "rig/daemon/supervisor.hpp"
#include "tests/base/special_files.hpp"
#include "tests/config/config_fixture.hpp"

namespace fs = std::filesystem;
using rig::config::load_config;
using rig::test::ConfigTest;

namespace {

// rigd --check-config prints that summary (and exits 0), and a bad file's error (exit 2).
TEST_F(ConfigTest, RigdCheckConfigPrintsTheSummary) {
  fs::create_directories(dir_ / "mine");
  const fs::path file = dir_ / "rig.yaml";
  std::ofstream(file) << good() << "procedure_dirs: [mine]\n";
  std::string out;
  ASSERT_EQ(run(std::string(RIGD_BIN) + " --check-config '" + file.string() + "' 2>&1", out), 0)
      << out;
  auto cfg = load_config(file);
  ASSERT_TRUE(cfg.ok()) << cfg.error().message();
  EXPECT_EQ(out, rig::config::check_summary(file, *cfg));
  EXPECT_NE(out.find("procedure directories: " + (dir_ / "mine").string()), std::string::npos);
  std::ofstream(file) << good() << "procedure_dirs: [nowhere]\n";
  EXPECT_EQ(run(std::string(RIGD_BIN) + " --check-config '" + file.string() + "' 2>&1", out), 2);
  EXPECT_NE(out.find("procedure_dirs: 'nowhere' is not a directory"), std::string::npos) << out;
}

// The probe's reproducer: `table: {profile: /dev/zero}` ended rigd --check-config with
// std::bad_alloc (exit 134). Now every special file is exit 2 with the message, within seconds.
TEST_F(ConfigTest, RigdCheckConfigRefusesASpecialProfileWithExit2) {
  rig::test::SpecialFiles special(dir_ / "special", rig::file_kind::table_profile.max_bytes + 1);
  const fs::path file = dir_ / "rig.yaml";
  for (const auto& c : special.cases()) {
    std::ofstream(file) << replace(good(), "profile: tables/t.yaml", "profile: " + c.path.string());
    std::string out;
    EXPECT_EQ(
        run("timeout 20 " + std::string(RIGD_BIN) + " --check-config '" + file.string() + "' 2>&1",
            out),
        2)
        << c.name << ": " << out;
    EXPECT_NE(out.find(c.says), std::string::npos) << c.name << ": " << out;
    EXPECT_EQ(out.find("terminate called"), std::string::npos) << out;
  }
}

}  // namespace

namespace {

class StartTest : public ConfigTest {};

// A bench without a table: rigd runs it; status says there is no table (not a fault), and table
// commands say what to do.
TEST_F(StartTest, TableNoneRunsAndRefusesTableCommandsWithWhatToDo) {
  auto bench = parse(replace(table_none(), "port: 1502}", "port: 1}") +
                     "fixtures:\n  surface-plate: {kind: manual}\n");
  ASSERT_TRUE(bench.ok()) << bench.error().message();
  boost::asio::io_context io;
  rig::daemon::Daemon daemon(io, std::move(*bench));
  const auto started = daemon.start();
  ASSERT_TRUE(started.ok()) << started.error().message();
  io.run_for(std::chrono::milliseconds(300));
  const auto s = daemon.status_json();
  EXPECT_EQ(s["table"]["present"], false) << s.dump();
  EXPECT_EQ(s["table"]["state"], "none") << s.dump();
  EXPECT_TRUE(s["table"]["unreachable"].is_null()) << "no table is not an unreachable one";
  EXPECT_FALSE(s["table"].contains("axes")) << s.dump();
  EXPECT_EQ(s["supervisor"]["motion_allowed"], false);
  EXPECT_NE(s["supervisor"]["refusal"].get<std::string>().find("table: none"), std::string::npos)
      << s.dump();
  std::optional<rig::Result<void>> moved, drives;
  daemon.move_axes({10, 0, 0}, {}, [&](rig::Result<void> r) { moved = r; });
  daemon.set_drives(true, [&](rig::Result<void> r) { drives = r; });
  ASSERT_TRUE(moved && drives);
  for (const auto* r : {&*moved, &*drives}) {
    ASSERT_FALSE(r->ok());
    EXPECT_EQ(r->error().message(), rig::daemon::Supervisor::no_table().message());
  }
  bool closed = false;
  daemon.shutdown("test", [&] { closed = true; });
  for (int i = 0; i < 100 && !closed; ++i)
    io.run_for(std::chrono::milliseconds(50));
  EXPECT_TRUE(closed);
}

// A group named in api.allowed_groups that this machine lacks stops rigd at start with the
// file:line of the name and the fix, not only "no group named 'rig'".
TEST_F(StartTest, AnUnknownAllowedGroupNamesItsLineAndTheFix) {
  std::string text = replace(good(), "  mode: \"0660\"\n",
                             "  mode: \"0660\"\n  allowed_groups: [no-such-group-rig12]\n");
  int line = 1;
  for (std::size_t i = 0; i < text.find("allowed_groups"); ++i)
    line += text[i] == '\n';
  auto cfg = parse(text);
  ASSERT_TRUE(cfg.ok()) << cfg.error().message();
  boost::asio::io_context io;
  rig::daemon::Daemon daemon(io, *cfg);
  auto started = daemon.start();
  ASSERT_FALSE(started.ok());
  const std::string& msg = started.error().message();
  EXPECT_EQ(msg.rfind((dir_ / "rig.yaml").string() + ":" + std::to_string(line) + ": ", 0), 0u)
      << msg;
  EXPECT_NE(msg.find("api.allowed_groups: no group named 'no-such-group-rig12'"), std::string::npos)
      << msg;
  EXPECT_NE(msg.find("sudo groupadd no-such-group-rig12"), std::string::npos) << msg;
  EXPECT_NE(msg.find("or remove it from the list"), std::string::npos) << msg;
}

}  // namespace

namespace {

// A table and a relay nobody answers for: rigd starts, and status says which device is
// unreachable, since when and why, instead of guessed values.
TEST_F(StartTest, StatusNamesTheUnreachableDevicesAndSinceWhen) {
  std::string text = good();
  for (int i = 0; i < 2; ++i)
    text = replace(text, "port: 1502}", "port: 1}");
  auto cfg = parse(text);
  ASSERT_TRUE(cfg.ok()) << cfg.error().message();
  boost::asio::io_context io;
  rig::daemon::Daemon daemon(io, *cfg);
  ASSERT_TRUE(daemon.start().ok());
  io.run_for(std::chrono::milliseconds(1500));
  const auto s = daemon.status_json();
  EXPECT_EQ(s["table"]["connected"], false) << s.dump();
  ASSERT_TRUE(s["table"]["unreachable"].is_object()) << s.dump();
  EXPECT_TRUE(s["table"]["unreachable"]["since"].is_string());
  EXPECT_NE(s["table"]["unreachable"]["error"].get<std::string>().find("127.0.0.1:1"),
            std::string::npos)
      << s.dump();
  EXPECT_FALSE(s["table"].contains("interlock_closed")) << "guessed: " << s.dump();
  ASSERT_TRUE(s["power"]["unreachable"].is_object()) << s.dump();
  EXPECT_FALSE(s["power"].contains("on")) << s.dump();
  bool closed = false;
  daemon.shutdown("test", [&] { closed = true; });
  for (int i = 0; i < 100 && !closed; ++i)
    io.run_for(std::chrono::milliseconds(50));
  EXPECT_TRUE(closed);
}

}  // namespace
