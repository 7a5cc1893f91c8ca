// The rig configuration (rig/config/config.hpp): every error names file:line; the shipped
// configurations load.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <future>
#include <string>
#include <utility>
#include <variant>

#include "rig/base/text_file.hpp"
#include "rig/config/config.hpp"
#include "rig/procedure/procedure.hpp"
#include "tests/base/special_files.hpp"
#include "tests/config/config_fixture.hpp"

namespace fs = std::filesystem;
using rig::config::load_config;
using rig::config::parse_config;
using rig::test::ConfigTest;

namespace {

TEST_F(ConfigTest, GoodConfigLoadsEveryValue) {
  auto cfg = parse(good());
  ASSERT_TRUE(cfg.ok()) << cfg.error().message();
  EXPECT_EQ(cfg->table.profile, dir_ / "tables/t.yaml");
  EXPECT_EQ(cfg->table.endpoint.unit_id, 1);
  EXPECT_EQ(cfg->table.endpoint.name, "table");
  EXPECT_EQ(cfg->relay.endpoint.unit_id, 2);
  EXPECT_EQ(cfg->table.heartbeat.count(), 200);
  EXPECT_DOUBLE_EQ(cfg->geometry().base_azimuth_deg, 1.5);
  EXPECT_DOUBLE_EQ(cfg->geometry().base_tilt_pitch_deg, -0.02);
  EXPECT_EQ(cfg->ins.node_id, 0x10);
  EXPECT_FALSE(cfg->limits.axes[0].min_deg.has_value());
  EXPECT_DOUBLE_EQ(*cfg->limits.axes[1].min_deg, -95);
  EXPECT_DOUBLE_EQ(cfg->limits.axes[1].max_rate_dps, 50);
  EXPECT_DOUBLE_EQ(cfg->sensor.accel_bias_ug, 80);
  EXPECT_DOUBLE_EQ(cfg->sensor.latitude_deg, 48);
  EXPECT_EQ(cfg->api.socket, dir_ / "rigd.sock");
  EXPECT_EQ(cfg->api.mode, 0660u);
  EXPECT_EQ(cfg->sessions_dir, dir_ / "sessions");
}

TEST_F(ConfigTest, FixturesAreCheckedWithMessagesThatSayWhatToWrite) {
  auto cfg = parse(good() +
                   "fixtures:\n"
                   "  surface-plate: {kind: manual, flatness_sigma_deg: 0.001, "
                   "reseat_sigma_deg: 0.0005}\n"
                   "  airframe: {kind: manual}\n");
  ASSERT_TRUE(cfg.ok()) << cfg.error().message();
  ASSERT_EQ(cfg->fixtures.size(), 2u);
  EXPECT_EQ(cfg->fixtures.at("surface-plate").flatness_sigma_deg, 0.001);
  EXPECT_EQ(cfg->fixtures.at("surface-plate").reseat_sigma_deg, 0.0005);
  EXPECT_EQ(cfg->fixtures.at("airframe").reseat_sigma_deg, 0);
  const auto limits = cfg->rig_limits();
  ASSERT_TRUE(limits.fixtures);
  EXPECT_EQ(limits.fixtures->count("airframe"), 1u);
  EXPECT_TRUE(limits.has_table);
  EXPECT_TRUE(parse(good())->fixtures.empty());
  const std::pair<const char*, const char*> refused[] = {
      {"plate: {kind: manual, flatness: 0.001}",
       "unknown key 'flatness' (known: kind, flatness_sigma_deg, reseat_sigma_deg)"},
      {"plate: {kind: manual, reseat_sigma_deg: -0.001}",
       "reseat_sigma_deg: -0.001 must be a 1-sigma in degrees, 0 to 1"},
      {"plate: {kind: robot}", "kind: 'robot' is not a fixture kind; the kind there is: manual"},
      {"plate: {flatness_sigma_deg: 0.001}", "missing key 'kind'"},
      {"table: {kind: manual}", "'table' is the rate table's own name"},
      {"\"my plate\": {kind: manual}",
       "is not a fixture name: 1 to 64 letters, digits, '-' or '_'"},
  };
  for (const auto& [fixture, says] : refused)
    expect_error(good() + "fixtures:\n  " + fixture + "\n", 35, says);
}

TEST_F(ConfigTest, TableNoneIsABenchWithoutATable) {
  const std::string text = table_none();
  auto cfg = parse(text + "fixtures:\n  surface-plate: {kind: manual}\n");
  ASSERT_TRUE(cfg.ok()) << cfg.error().message();
  EXPECT_FALSE(cfg->table.present);
  EXPECT_FALSE(cfg->rig_limits().has_table);
  EXPECT_NE(rig::config::check_summary("rig.yaml", *cfg).find("valid (no table; socket"),
            std::string::npos);
  // A procedure by hand validates against it, one on the table is refused with what to do.
  const auto by_hand = rig::procedure::validate_file(
      RIG_SOURCE_DIR "/procedures/method2-surface-plate.yaml", {}, cfg->rig_limits());
  EXPECT_TRUE(by_hand.ok()) << by_hand.message();
  const auto on_table = rig::procedure::validate_file(
      RIG_SOURCE_DIR "/procedures/method2-level-reversal.yaml", {}, cfg->rig_limits());
  EXPECT_NE(on_table.message().find("drives: this procedure needs the table, and the rig has "
                                    "none (table: none in its configuration)"),
            std::string::npos)
      << on_table.message();
  std::string nothing = text;
  expect_error(nothing.replace(0, nothing.find("relay:"), "table: nothing\n"), 1,
               "table: 'nothing' is not a table: give its section (profile, endpoint, ...) or "
               "'none' for a bench without a table");
}

TEST_F(ConfigTest, WebSectionIsOptionalAndResolvesTheTokenFile) {
  auto none = parse(good());
  ASSERT_TRUE(none.ok()) << none.error().message();
  EXPECT_FALSE(none->web.enabled) << "no web section: no dashboard";
  auto local = parse(good() + "web: {}\n");
  ASSERT_TRUE(local.ok()) << local.error().message();
  EXPECT_TRUE(local->web.enabled);
  EXPECT_EQ(local->web.listen, "127.0.0.1:8080") << "loopback by default";
  auto lan = parse(good() + "web: {listen: 0.0.0.0:9000, token_file: web-token}\n");
  ASSERT_TRUE(lan.ok()) << lan.error().message();
  EXPECT_EQ(lan->web.listen, "0.0.0.0:9000");
  EXPECT_EQ(lan->web.token_file, dir_ / "web-token");
  expect_error(good() + "web: {listen: 127.0.0.1:80, tokn: x}\n", 34, "unknown key 'tokn'");
}

TEST_F(ConfigTest, ProcedureDirsDefaultBesideTheConfigurationAndMustExistWhenGiven) {
  // config/rig.yaml finds the procedures/ beside config/, as the source tree's rig-sim.yaml does.
  fs::create_directories(dir_ / "config");
  fs::create_directories(dir_ / "procedures");
  fs::create_directories(dir_ / "mine");
  auto beside = parse_config(replace(good(), "tables/t.yaml", "../tables/t.yaml"),
                             dir_ / "config" / "rig.yaml");
  ASSERT_TRUE(beside.ok()) << beside.error().message();
  ASSERT_EQ(beside->procedure_dirs.size(), 1u);
  EXPECT_EQ(beside->procedure_dirs[0], dir_ / "procedures");
  auto given = parse(good() + "procedure_dirs: [mine, " + (dir_ / "procedures").string() + "]\n");
  ASSERT_TRUE(given.ok()) << given.error().message();
  EXPECT_EQ(given->procedure_dirs, (std::vector<fs::path>{dir_ / "mine", dir_ / "procedures"}));
  expect_error(good() + "procedure_dirs: [mine, nowhere]\n", 34,
               "procedure_dirs: 'nowhere' is not a directory");
  expect_error(good() + "procedure_dirs: []\n", 34, "expected a list of directories");
  expect_error(good() + "procedure_dirs: mine\n", 34, "expected a list of directories");
}

// What `rigd --check-config` prints names the procedure directories, or says there are none.
TEST_F(ConfigTest, CheckSummaryNamesTheProcedureDirectoriesOrSaysThereAreNone) {
  fs::create_directories(dir_ / "mine");
  const fs::path file = dir_ / "rig.yaml";
  auto given = parse(good() + "procedure_dirs: [mine]\n");
  ASSERT_TRUE(given.ok()) << given.error().message();
  EXPECT_EQ(rig::config::check_summary(file, *given),
            file.string() + ": valid (table profile " + (dir_ / "tables/t.yaml").string() +
                ", 3 axes; socket " + (dir_ / "rigd.sock").string() + "; sessions " +
                (dir_ / "sessions").string() +
                ")\nprocedure directories: " + (dir_ / "mine").string() + "\n");

  // No procedure_dirs and no procedures/ beside config/ (the test binary has no installed
  // share/rig): none, and every procedure path would be refused.
  fs::create_directories(dir_ / "config");
  const fs::path inside = dir_ / "config" / "rig.yaml";
  auto none = parse_config(replace(good(), "tables/t.yaml", "../tables/t.yaml"), inside);
  ASSERT_TRUE(none.ok()) << none.error().message();
  ASSERT_TRUE(none->procedure_dirs.empty());
  const std::string said = rig::config::check_summary(inside, *none);
  EXPECT_NE(said.find("\nprocedure directories: none: procedure_dirs is not set and " +
                      (dir_ / "procedures").string() +
                      " does not exist, so rigd refuses every procedure a client names"),
            std::string::npos)
      << said;
  EXPECT_NE(said.find("add procedure_dirs: [DIR, ...] to " + inside.string()), std::string::npos)
      << said;
}

TEST_F(ConfigTest, UnknownKeyNamesItsLine) {
  expect_error(replace(good(), "  poll_ms: 100\n", "  poll_ms: 100\n  pol_ms: 100\n"), 7,
               "unknown key 'pol_ms'");
  expect_error(good() + "extra: 1\n", 34, "unknown key 'extra'");
}

TEST_F(ConfigTest, MissingKeyNamesTheSection) {
  expect_error(replace(good(), "  heartbeat_ms: 200\n", ""), 2, "missing key 'heartbeat_ms'");
  expect_error(replace(good(), "  misalignment_limit_deg: 1.0\n", ""), 22,
               "missing key 'misalignment_limit_deg'");
}

TEST_F(ConfigTest, WrongTypeNamesTheValue) {
  expect_error(replace(good(), "watchdog_ms: 1000", "watchdog_ms: soon"), 4, "expected an integer");
  expect_error(replace(good(), "travel_deg: [-95, 95]", "travel_deg: [-95, x]"), 23,
               "expected a number");
  expect_error(replace(good(), "accel_bias_ug: 80", "accel_bias_ug: lots"), 27, "sensor");
  expect_error(replace(good(), "accel_bias_ug: 80", "accel_bais_ug: 80"), 27, "accel_bais_ug");
}

TEST_F(ConfigTest, BadValuesAreExplained) {
  expect_error(replace(good(), "heartbeat_ms: 200", "heartbeat_ms: 800"), 5, "half of watchdog_ms");
  expect_error(replace(good(), "transport: socketcand", "transport: carrier-pigeon"), 12,
               "not socketcand or socketcan");
  expect_error(replace(good(), "mode: \"0660\"", "mode: \"rw\""), 31, "octal");
  expect_error(replace(good(), "profile: tables/t.yaml", "profile: tables/none.yaml"), 2,
               "no table profile");
}

TEST_F(ConfigTest, PlanTimingIsOptionalAndNamesWhereItCameFrom) {
  auto plain = parse(good());
  ASSERT_TRUE(plain.ok()) << plain.error().message();
  auto o = plain->plan_options();
  EXPECT_DOUBLE_EQ(o.timing.ins_align_s, plain->sensor.alignment_s);  // the spec's, unset
  EXPECT_EQ(o.timing.source["ins_align_s"], "sensor.alignment_s");
  EXPECT_DOUBLE_EQ(o.timing.in_position_s, 0.05 + 0.1);  // default in-position + poll_ms
  EXPECT_DOUBLE_EQ(o.limits.move_speed_dps, 20);
  auto timed =
      parse(replace(replace(good(), "  poll_ms: 100\n", "  poll_ms: 100\n  in_position_ms: 20\n"),
                    "  heartbeat_timeout_ms: 350\n",
                    "  heartbeat_timeout_ms: 350\n  boot_ms: 700\n  align_ms: 5000\n"));
  ASSERT_TRUE(timed.ok()) << timed.error().message();
  o = timed->plan_options();
  EXPECT_DOUBLE_EQ(o.timing.ins_boot_s, 0.7);
  EXPECT_DOUBLE_EQ(o.timing.ins_align_s, 5);
  EXPECT_DOUBLE_EQ(o.timing.in_position_s, 0.12);
  EXPECT_NE(o.timing.source["ins_boot_s"].find("ins.boot_ms in "), std::string::npos);
  expect_error(replace(good(), "  heartbeat_timeout_ms: 350\n",
                       "  heartbeat_timeout_ms: 350\n  align_ms: -5\n"),
               21, "align_ms: must be at least 0 ms");
}

TEST_F(ConfigTest, MaxStepsIsOptionalAndBounded) {
  auto plain = parse(good());
  ASSERT_TRUE(plain.ok()) << plain.error().message();
  EXPECT_EQ(plain->limits.max_steps, rig::procedure::kDefaultMaxSteps);
  EXPECT_EQ(plain->rig_limits().max_steps, 10000u);
  auto raised = parse(replace(good(), "  misalignment_limit_deg: 1.0\n",
                              "  misalignment_limit_deg: 1.0\n  max_steps: 40000\n"));
  ASSERT_TRUE(raised.ok()) << raised.error().message();
  EXPECT_EQ(raised->rig_limits().max_steps, 40000u);
  EXPECT_EQ(raised->plan_options().limits.max_steps, 40000u);
  for (const char* bad : {"0", "100001", "-5", "1e9", "many"})
    expect_error(replace(good(), "  misalignment_limit_deg: 1.0\n",
                         "  misalignment_limit_deg: 1.0\n  max_steps: " + std::string(bad) + "\n"),
                 26, "max_steps");
}

TEST_F(ConfigTest, MissingFileIsNotFound) {
  auto cfg = load_config(dir_ / "absent.yaml");
  ASSERT_FALSE(cfg.ok());
  EXPECT_TRUE(cfg.error() == rig::Errc::not_found);
}

// Hostile files, the families of docs/robustness.md: what the YAML tree would hide, and a name
// that points at something other than a file.
TEST_F(ConfigTest, ADuplicateKeyAnchorOrMergeKeyIsRefusedWithItsLine) {
  expect_error(good() + "table:\n  profile: tables/t.yaml\n", 34,
               "duplicate key 'table' (first at line 1): merge the two sections or remove one");
  expect_error(replace(good(), "  poll_ms: 100\n", "  poll_ms: 100\n  poll_ms: 10\n"), 7,
               "duplicate key 'poll_ms' (first at line 6)");
  expect_error(replace(good(), "unit_id: 2}", "unit_id: 2, unit_id: 3}"), 10,
               "duplicate key 'unit_id'");
  expect_error(replace(good(), "  move: {speed_dps: 20, accel_dps2: 20}\n",
                       "  move: &m {speed_dps: 20, accel_dps2: 20}\n"),
               7, "anchors and aliases");
  expect_error(replace(good(), "  move: {speed_dps: 20, accel_dps2: 20}\n",
                       "  move:\n    <<: {speed_dps: 20}\n    accel_dps2: 20\n"),
               8, "the merge key '<<'");
  expect_error(good() + "---\nweb: {}\n", 34, "a second YAML document");
}

TEST_F(ConfigTest, EveryFileItNamesMustBeARegularFileWithinItsCap) {
  rig::test::SpecialFiles special(dir_ / "special", rig::file_kind::configuration.max_bytes + 1);
  static_assert(rig::file_kind::configuration.max_bytes == rig::file_kind::table_profile.max_bytes);
  for (const auto& c : special.cases()) {
    // The configuration itself (a FIFO must not block: read on another thread, with a deadline).
    auto loaded = std::async(std::launch::async, [&] { return load_config(c.path); });
    ASSERT_EQ(loaded.wait_for(std::chrono::seconds(10)), std::future_status::ready) << c.name;
    auto cfg = loaded.get();
    ASSERT_FALSE(cfg.ok()) << c.name;
    EXPECT_NE(cfg.error().message().find("rig configuration '" + c.path.string() + "' "),
              std::string::npos)
        << cfg.error().message();
    EXPECT_NE(cfg.error().message().find(c.says), std::string::npos) << cfg.error().message();
    // Its table profile.
    const auto with_profile =
        replace(good(), "profile: tables/t.yaml", "profile: " + c.path.string());
    expect_error(with_profile, 2, "table profile '" + c.path.string() + "' ");
    expect_error(with_profile, 2, c.says);
  }
}

TEST_F(ConfigTest, WebHostnamesAreNamesOfThisComputer) {
  auto named =
      parse(good() + "web: {hostnames: [rig-pc, rig-pc.lab.example, 10.0.0.5, \"[fe80::1]\"]}\n");
  ASSERT_TRUE(named.ok()) << named.error().message();
  EXPECT_EQ(named->web.hostnames,
            (std::vector<std::string>{"rig-pc", "rig-pc.lab.example", "10.0.0.5", "[fe80::1]"}));
  EXPECT_TRUE(parse(good() + "web: {}\n")->web.hostnames.empty());
  expect_error(good() + "web: {hostnames: rig-pc}\n", 34,
               "expected a list of this computer's names");
  expect_error(good() + "web: {hostnames: [\"rig pc\"]}\n", 34, "'rig pc' is not a host name");
  expect_error(good() + "web: {hostnames: [\"rig-pc:8080\"]}\n", 34, "without a port");
  expect_error(good() + "web: {hostnames: [\"http://rig-pc\"]}\n", 34, "is not a host name");
}

}  // namespace

namespace {

TEST(ShippedConfig, SimulatorConfigLoadsWithTheSimulatorDefaults) {
  auto cfg = load_config(RIG_SOURCE_DIR "/config/rig-sim.yaml");
  ASSERT_TRUE(cfg.ok()) << cfg.error().message();
  EXPECT_TRUE(std::filesystem::exists(cfg->table.profile));
  EXPECT_EQ(std::get<rig::modbus::TcpLink>(cfg->table.endpoint.link).port, 1502);
  EXPECT_EQ(cfg->relay.endpoint.unit_id, 2);
  EXPECT_EQ(cfg->can.port, 29536);
  EXPECT_EQ(cfg->can.bus, "vcan0");
  EXPECT_EQ(cfg->ins.node_id, 0x10);
}

TEST(ShippedConfig, TheProceduresByHandValidateAgainstTheLabExample) {
  auto cfg = load_config(RIG_SOURCE_DIR "/config/rig-lab.example.yaml");
  ASSERT_TRUE(cfg.ok()) << cfg.error().message();
  EXPECT_EQ(cfg->fixtures.count("surface-plate"), 1u);
  EXPECT_EQ(cfg->fixtures.count("airframe"), 1u);
  for (const char* name : {"method2-surface-plate.yaml", "method3-standing-reversal-by-hand.yaml",
                           "method4-airframe.yaml", "full-calibration-by-hand.yaml"}) {
    const auto v = rig::procedure::validate_file(std::string(RIG_SOURCE_DIR "/procedures/") + name,
                                                 {}, cfg->rig_limits());
    EXPECT_TRUE(v.ok()) << name << ":\n" << v.message();
  }
  // A rig that declares no airframe refuses method 4 by hand, naming the fixture.
  auto limits = cfg->rig_limits();
  limits.fixtures->erase("airframe");
  const auto v =
      rig::procedure::validate_file(RIG_SOURCE_DIR "/procedures/method4-airframe.yaml", {}, limits);
  EXPECT_NE(v.message().find("station on fixture 'airframe': the rig has no such fixture (its "
                             "fixtures: surface-plate)"),
            std::string::npos)
      << v.message();
}

TEST(ShippedConfig, LabExampleLoads) {
  auto cfg = load_config(RIG_SOURCE_DIR "/config/rig-lab.example.yaml");
  ASSERT_TRUE(cfg.ok()) << cfg.error().message();
  EXPECT_EQ(cfg->can.transport, rig::config::CanConfig::Transport::socketcan);
  EXPECT_EQ(cfg->can.interface, "can0");
  EXPECT_TRUE(std::holds_alternative<rig::modbus::RtuLink>(cfg->relay.endpoint.link));
  EXPECT_NE(cfg->table.base_azimuth_deg, 0);
  EXPECT_DOUBLE_EQ(*cfg->limits.axes[1].max_deg, 92);
}

// The bench without a table: the methods by hand validate, those on the table are refused.
TEST(ShippedConfig, BenchExampleHasNoTableAndTakesTheProceduresByHand) {
  auto cfg = load_config(RIG_SOURCE_DIR "/config/rig-bench.example.yaml");
  ASSERT_TRUE(cfg.ok()) << cfg.error().message();
  EXPECT_FALSE(cfg->table.present);
  EXPECT_EQ(cfg->can.interface, "can0");
  EXPECT_TRUE(std::holds_alternative<rig::modbus::RtuLink>(cfg->relay.endpoint.link));
  EXPECT_NE(rig::config::check_summary("rig-bench.example.yaml", *cfg).find("valid (no table;"),
            std::string::npos);
  for (const char* name : {"method2-surface-plate.yaml", "method3-standing-reversal-by-hand.yaml",
                           "method4-airframe.yaml"}) {
    const auto v = rig::procedure::validate_file(std::string(RIG_SOURCE_DIR "/procedures/") + name,
                                                 {}, cfg->rig_limits());
    EXPECT_TRUE(v.ok()) << name << ":\n" << v.message();
  }
  for (const char* name : {"method2-level-reversal.yaml", "full-calibration.yaml"}) {
    const auto v = rig::procedure::validate_file(std::string(RIG_SOURCE_DIR "/procedures/") + name,
                                                 {}, cfg->rig_limits());
    EXPECT_NE(v.message().find("this procedure needs the table, and the rig has none (table: "
                               "none in its configuration)"),
              std::string::npos)
        << name << ":\n"
        << v.message();
  }
}

}  // namespace
