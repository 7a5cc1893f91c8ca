#include <gtest/gtest.h>

#include <filesystem>

#include "rig/base/yaml_input.hpp"
#include "sim/ins/sim_ins_config.hpp"
#include "tests/base/special_files.hpp"

namespace {

using rig::sim::load_sim_ins_config;

/// `text` through the one YAML entry, as rig-sim reads its configuration.
YAML::Node yaml(const std::string& text) {
  auto node = rig::yamlcfg::parse(text, "sim.yaml");
  EXPECT_TRUE(node) << node.error().message();
  return node ? *node : YAML::Node();
}

TEST(SimInsConfig, NullGivesDefaults) {
  auto c = load_sim_ins_config(YAML::Node(), "sim.yaml");
  ASSERT_TRUE(c);
  EXPECT_EQ(c->node_id, 0x10);
  EXPECT_EQ(c->boot_delay, std::chrono::milliseconds(500));
  EXPECT_EQ(c->period_ms, 10);
  EXPECT_EQ(c->heartbeat_ms, 100);
  EXPECT_TRUE(c->state_file.empty());
}

TEST(SimInsConfig, ShippedExampleLoads) {
  const auto file = rig::yamlcfg::load_file(
      std::string(RIG_SOURCE_DIR) + "/config/ins/sim_ins.yaml", rig::file_kind::sim_configuration);
  ASSERT_TRUE(file) << file.error().message();
  auto c = load_sim_ins_config((*file)["ins"], "config/ins/sim_ins.yaml");
  ASSERT_TRUE(c) << c.error().message();
  EXPECT_EQ(c->node_id, 0x10);
  EXPECT_EQ(c->align_time, std::chrono::milliseconds(2000));
  EXPECT_EQ(c->identity.vendor_id, 0x52Au);
  EXPECT_EQ(c->identity.serial, 12345u);
  EXPECT_DOUBLE_EQ(c->misalignment_deg.y(), -0.05);
  EXPECT_DOUBLE_EQ(c->accel_bias_ug.x(), 40);
  EXPECT_DOUBLE_EQ(c->gyro_bias_dph.y(), 0.01);
  EXPECT_DOUBLE_EQ(c->level_noise_deg, 0.0005);
  EXPECT_DOUBLE_EQ(c->heading_noise_deg, 0.002);
  EXPECT_DOUBLE_EQ(c->heading_drift_dph, 0.001);
  EXPECT_EQ(c->seed, 1u);
  EXPECT_EQ(c->raw_period_ms, 0);  // off at boot, as ICD B has it
  EXPECT_DOUBLE_EQ(c->gyro_scale_factor_ppm.x(), 60);
  EXPECT_DOUBLE_EQ(c->gyro_scale_asymmetry_ppm.y(), -2);
  EXPECT_DOUBLE_EQ(c->gyro_misalignment_urad[3], 150);  // yz
  EXPECT_DOUBLE_EQ(c->gyro_arw_deg_rthr, 0.002);
  EXPECT_DOUBLE_EQ(c->accel_scale_factor_ppm.z(), 80);
  EXPECT_DOUBLE_EQ(c->accel_nonorthogonality_urad.z(), 90);  // zy
  EXPECT_DOUBLE_EQ(c->accel_vrw_ug_rthz, 30);
  // config/sim.yaml (what rig-sim runs by default) loads too.
  const auto sim = YAML::LoadFile(std::string(RIG_SOURCE_DIR) + "/config/sim.yaml");
  auto s = load_sim_ins_config(sim["ins"], "config/sim.yaml");
  ASSERT_TRUE(s) << s.error().message();
  EXPECT_EQ(s->accel_nonorthogonality_urad, Eigen::Vector3d::Zero());
}

// Without the sensor keys, the errors beyond the biases are 0: the attitude model as before.
TEST(SimInsConfig, SensorErrorsDefaultToNone) {
  auto c = load_sim_ins_config(YAML::Load("accel_bias_ug: [1, 2, 3]\n"), "sim.yaml");
  ASSERT_TRUE(c);
  EXPECT_EQ(c->gyro_scale_factor_ppm, Eigen::Vector3d::Zero());
  EXPECT_EQ(c->accel_scale_factor_ppm, Eigen::Vector3d::Zero());
  EXPECT_EQ(c->gyro_g_sensitivity_dph_per_g, Eigen::Matrix3d::Zero());
  EXPECT_EQ(c->gyro_arw_deg_rthr, 0);
  EXPECT_EQ(c->lever_arm_m, Eigen::Vector3d::Zero());
  auto g = load_sim_ins_config(YAML::Load("gyro: {g_sensitivity_dph_per_g: [0, 0, 0, 0, 0, 0, "
                                          "0.5, 0, 0]}\n"),
                               "sim.yaml");
  ASSERT_TRUE(g) << g.error().message();
  EXPECT_EQ(g->gyro_g_sensitivity_dph_per_g(2, 0), 0.5);
}

TEST(SimInsConfig, ErrorsNameTheKeyAndLine) {
  const std::pair<const char*, const char*> bad[] = {
      {"node_id: 0\n", "sim.yaml:1: ins.node_id: 0 is outside [1, 127]"},
      {"node_id: 200\n", "outside"},
      {"period_ms: 0\n", "ins.period_ms"},
      {"boot_delay_s: -1\n", "ins.boot_delay_s"},
      {"misalignment_deg: [1, 2]\n", "three numbers"},
      {"misalignment_deg: [1, 2, nope]\n",
       "ins.misalignment_deg[2]: expected a number, got 'nope'"},
      {"misalignment_deg: [6, 0, 0]\n", "outside"},
      {"accel_bias_ug: [0, .nan, 0]\n", "ins.accel_bias_ug[1]: nan is outside"},
      {"latitude_deg: 91\n", "ins.latitude_deg"},
      {"seed: -3\n", "ins.seed"},
      {"heading_accel_term: maybe\n", "true or false"},
      {"noise: {level: 1}\n", "ins.noise: unknown key 'level'"},
      {"noise: {level_deg: 11}\n", "ins.noise.level_deg: 11 is outside [0, 10]"},
      {"identity: {vendor: 1}\n", "ins.identity: unknown key 'vendor'"},
      {"identity: {serial: 0x100000000}\n", "ins.identity.serial"},
      {"state_file: [a]\n", "ins.state_file: expected a string"},
      {"x: 1\nalign_tme_s: 2\n", "sim.yaml:1: ins: unknown key 'x'"},
      {"- 1\n", "expected a mapping"},
      {"{seed: 1}: 2\n", "a key must be a plain name"},
      {"noise: {[level_deg]: 1}\n", "ins.noise"},
      {"identity: {{serial: 1}: 2}\n", "ins.identity"},
      {"raw_period_ms: 1001\n", "ins.raw_period_ms: 1001 is outside [0, 1000]"},
      {"gyro: {scale_factor: [1, 2, 3]}\n", "ins.gyro: unknown key 'scale_factor'"},
      {"gyro: {misalignment_urad: [1, 2, 3]}\n", "six numbers, [xy, xz, yx, yz, zx, zy]"},
      {"gyro: {arw_deg_rthr: -1}\n", "ins.gyro.arw_deg_rthr"},
      {"gyro: {g_sensitivity_dph_per_g: [1]}\n", "nine numbers"},
      {"accel: {nonorthogonality_urad: [1, 2]}\n", "three numbers, [yx, zx, zy]"},
      {"accel: {vrw_ug_rthz: .inf}\n", "ins.accel.vrw_ug_rthz"},
      {"lever_arm_m: [0, 0, 2]\n", "ins.lever_arm_m[2]: 2 is outside"},
  };
  for (auto [text, words] : bad) {
    auto c = load_sim_ins_config(yaml(text), "sim.yaml");
    ASSERT_FALSE(c) << text;
    EXPECT_EQ(c.error(), rig::Errc::invalid_argument);
    EXPECT_NE(c.error().message().find(words), std::string::npos)
        << text << " -> " << c.error().message();
  }
}

// The INS's state file is read and written at every store: one that exists and is not a regular
// file is refused with the configuration, not found out at the first store.
TEST(SimInsConfig, AStateFileThatIsNotARegularFileIsRefused) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("rig-sim-ins-state-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  rig::test::SpecialFiles special(dir, 1);
  for (const auto& c : special.cases()) {
    if (c.name == "too big") continue;  // a regular file: the simulator rewrites it
    auto cfg = load_sim_ins_config(yaml("state_file: " + c.path.string() + "\n"), "sim.yaml");
    ASSERT_FALSE(cfg) << c.name;
    EXPECT_NE(cfg.error().message().find("sim.yaml:1: ins.state_file: '" + c.path.string() +
                                         "' exists and is not a regular file"),
              std::string::npos)
        << cfg.error().message();
  }
  EXPECT_TRUE(
      load_sim_ins_config(yaml("state_file: " + (dir / "new.nv").string() + "\n"), "sim.yaml"));
  std::filesystem::remove_all(dir);
}

}  // namespace
