// The files rig::config reads by a given name, against the family of hostile files
// (docs/robustness.md): a multi-pose input, a sensor specification, a session read back
// (procedure.yaml, config.yaml, parameters.json). Each special file is refused with its name
// and kind, at once; a duplicate key in a YAML one is refused with both lines.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <future>
#include <string>

#include "rig/base/text_file.hpp"
#include "rig/config/multipose_input.hpp"
#include "rig/config/sensor_spec.hpp"
#include "rig/config/session_inputs.hpp"
#include "tests/base/special_files.hpp"
#include "tests/base/temp_dir.hpp"

namespace fs = std::filesystem;

namespace {

class HostileFiles : public ::testing::Test {
 protected:
  /// Runs `read` on another thread: a FIFO must not block it.
  template <class F>
  auto bounded(F read) {
    auto done = std::async(std::launch::async, read);
    EXPECT_EQ(done.wait_for(std::chrono::seconds(10)), std::future_status::ready);
    return done.get();
  }

  rig::test::TempDir dir_{"rig-config-hostile"};
};

TEST_F(HostileFiles, AMultiPoseInputOrSensorSpecMustBeARegularFile) {
  rig::test::SpecialFiles special(dir_ / "poses", rig::file_kind::multipose_input.max_bytes + 1);
  for (const auto& c : special.cases()) {
    auto input = bounded([&] { return rig::config::load_multipose_input(c.path.string()); });
    ASSERT_FALSE(input) << c.name;
    EXPECT_NE(input.error().message().find("multi-pose input '" + c.path.string() + "'"),
              std::string::npos)
        << input.error().message();
    EXPECT_NE(input.error().message().find(c.says), std::string::npos) << input.error().message();
  }
  rig::test::SpecialFiles spec(dir_ / "spec", rig::file_kind::sensor_spec.max_bytes + 1);
  for (const auto& c : spec.cases()) {
    auto s = bounded([&] { return rig::config::load_sensor_spec(c.path); });
    ASSERT_FALSE(s) << c.name;
    EXPECT_NE(s.error().message().find("sensor specification '" + c.path.string() + "'"),
              std::string::npos)
        << s.error().message();
    EXPECT_NE(s.error().message().find(c.says), std::string::npos) << s.error().message();
  }
  std::ofstream(dir_ / "dup.yaml") << "accel_bias_ug: 10\ngyro_bias_dph: 0.01\naccel_bias_ug: 99\n";
  auto dup = rig::config::load_sensor_spec(dir_ / "dup.yaml");
  ASSERT_FALSE(dup);
  EXPECT_NE(
      dup.error().message().find("dup.yaml:3: duplicate key 'accel_bias_ug' (first at line 1)"),
      std::string::npos)
      << dup.error().message();
}

// A session read back (rigctl replay, the certificate): every file of it is outside input.
TEST_F(HostileFiles, ASessionsFilesAreReadThroughTheOneReader) {
  const std::string procedure = "name: p\nmain:\n  - power: {on: true}\n";
  const std::string config = "ins: {node_id: 16}\n";
  auto session = [&](const std::string& name) {
    const auto s = dir_ / name;
    fs::create_directories(s);
    std::ofstream(s / "procedure.yaml") << procedure;
    std::ofstream(s / "config.yaml") << config;
    std::ofstream(s / "parameters.json") << "{\"overrides\": {}}\n";
    return s;
  };
  ASSERT_TRUE(rig::config::load_session_inputs(session("good")));

  // The table's survey reaches the recomputation (an IMU estimate's poses go through it); a
  // survey beyond reason is refused with its key.
  const auto surveyed = session("surveyed");
  std::ofstream(surveyed / "config.yaml")
      << config << "table: {survey: {base_azimuth_deg: 12.5, base_tilt_roll_deg: 0.01}}\n";
  auto in = rig::config::load_session_inputs(surveyed);
  ASSERT_TRUE(in) << in.error().message();
  EXPECT_EQ(in->options.table.base_azimuth_deg, 12.5);
  EXPECT_EQ(in->options.table.base_tilt_roll_deg, 0.01);
  EXPECT_EQ(in->options.table.base_tilt_pitch_deg, 0);
  std::ofstream(surveyed / "config.yaml")
      << config << "table: {survey: {base_tilt_pitch_deg: 45}}\n";
  auto tilted = rig::config::load_session_inputs(surveyed);
  ASSERT_FALSE(tilted);
  EXPECT_NE(tilted.error().message().find("base_tilt_pitch_deg"), std::string::npos)
      << tilted.error().message();

  const auto dup = session("dup");
  std::ofstream(dup / "config.yaml") << config << "ins: {node_id: 17}\n";
  auto twice = rig::config::load_session_inputs(dup);
  ASSERT_FALSE(twice);
  EXPECT_NE(twice.error().message().find("config.yaml:2: duplicate key 'ins' (first at line 1)"),
            std::string::npos)
      << twice.error().message();

  for (const std::string file : {"procedure.yaml", "config.yaml"}) {
    const auto base = session("special-" + file);
    fs::remove(base / file);
    rig::test::SpecialFiles special(base / "x", rig::file_kind::procedure.max_bytes + 1);
    for (const auto& c : special.cases()) {
      fs::remove_all(base / file);
      if (c.name == "too big" || c.name == "/dev/zero")
        fs::create_symlink(c.path, base / file);
      else
        fs::rename(c.path, base / file);
      auto in = bounded([&] { return rig::config::load_session_inputs(base); });
      ASSERT_FALSE(in) << file << " " << c.name;
      EXPECT_NE(in.error().message().find(c.says), std::string::npos)
          << file << " " << c.name << ": " << in.error().message();
    }
  }
}

}  // namespace
