// End to end: rig-sim and rigd as child processes. The full calibration recovers the truth and
// verifies after the re-power; without the upload the verification fails; every fault ends with
// the table stopped, a clear reason, a complete session and nothing half-uploaded.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>

#include <cstdlib>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>
#include <thread>

#include "rig/api/rpc.hpp"
#include "rig/config/config.hpp"
#include "rig/session/session.hpp"
#include "rig/math/table_kinematics.hpp"
#include "rig/procedure/engine.hpp"
#include "rig_harness.hpp"

namespace {

using namespace std::chrono;
using namespace rig::e2e;  // RigHarness, json, fs, read_json

// Setup that every test procedure shares: the INS on, booted, measuring the raw sensor.
const std::string kSetup = R"(setup:
  - drives: {on: true}
  - power: {on: true}
  - wait_ins: {until: booted, timeout_s: 30}
teardown:
  - power: {on: false}
)";

// Two poses with a capture each; faults are injected at the step named in each test.
const std::string kMoves = "name: e2e-moves\n" + kSetup + R"(main:
  - move: {pose: {roll: 0, pitch: 0, heading: 0}, speed_dps: 30, accel_dps2: 30}
  - wait_ins: {until: aligned, timeout_s: 120}
  - capture: {name: c0, duration_s: 8}
  - move: {pose: {roll: 180, pitch: 0, heading: 0}, speed_dps: 5, accel_dps2: 5}
  - wait_ins: {until: aligned, timeout_s: 120}
  - capture: {name: c1, duration_s: 2}
)";

// The checks every faulted run must pass.
void expect_clean_end(RigHarness& rig, const json& end, const std::string& outcome,
                      const std::string& reason_words) {
  EXPECT_EQ(end.value("outcome", ""), outcome) << end.dump();
  EXPECT_NE(end.value("reason", "").find(reason_words), std::string::npos) << end.dump();
  EXPECT_TRUE(rig.wait_table_stopped(seconds(20))) << "the table was left moving";
  fs::path session = end.value("path", "");
  ASSERT_FALSE(session.empty());
  auto manifest = rig::daemon::verify_manifest(session);
  EXPECT_TRUE(manifest.ok()) << manifest.error().message();
  EXPECT_FALSE(fs::exists(session / "running"));
  auto result = read_json(session / "result.json");
  ASSERT_TRUE(result.is_object());
  EXPECT_EQ(result.value("outcome", ""), outcome);
  EXPECT_TRUE(fs::exists(session / "report.md"));
  EXPECT_TRUE(fs::exists(session / "can.log"));
  EXPECT_TRUE(fs::exists(session / "modbus.log"));
}

json start(RigHarness& rig, const std::string& text) {
  auto sub = rig.api().call("subscribe", {{"streams", {"progress"}}});
  EXPECT_TRUE(sub.ok());
  auto run = rig.api().call("procedure.run", {{"path", rig.write_procedure("p.yaml", text)}});
  EXPECT_TRUE(run.ok()) << (run.ok() ? "" : run.error().message());
  return run.ok() ? *run : json();
}

TEST(EndToEnd, FullCalibrationRecoversTheTruthAndVerifiesAfterRepower) {
  RigHarness rig;
  ASSERT_TRUE(rig.ok()) << rig.failure();
  auto run = rig.api().call("procedure.run",
                            {{"path", RIG_SOURCE_DIR "/procedures/full-calibration.yaml"}});
  ASSERT_TRUE(run.ok()) << run.error().message();
  auto end = rig.wait_procedure_end(seconds(240));
  ASSERT_TRUE(end.has_value());
  expect_clean_end(rig, *end, "pass", "");
  auto result = read_json(fs::path((*end)["path"].get<std::string>()) / "result.json");
  auto truth = rig.sim({{"cmd", "truth"}});
  auto cfg = rig::config::load_config(RIG_SOURCE_DIR "/config/rig-sim.yaml");
  ASSERT_TRUE(cfg.ok());
  // The bound: the sensor-limited verification bound, plus the error of the table's pose that the
  // rig cannot know (the simulator's survey, encoder, axis and fixture errors at the roll = 180
  // pose that method 1 uses).
  const json& t = truth["table"];
  rig::math::TableGeometry true_table;
  true_table.base_azimuth_deg = t["base_azimuth_deg"];
  true_table.base_tilt_roll_deg = t["base_tilt_roll_deg"];
  true_table.base_tilt_pitch_deg = t["base_tilt_pitch_deg"];
  true_table.encoder_offset_deg = {t["encoder_offset_deg"]["inner"],
                                   t["encoder_offset_deg"]["middle"],
                                   t["encoder_offset_deg"]["outer"]};
  true_table.inner_middle_nonorthogonality_deg = t["inner_middle_nonorthogonality_deg"];
  true_table.middle_outer_nonorthogonality_deg = t["middle_outer_nonorthogonality_deg"];
  true_table.fixture_error = {t["fixture_error_deg"]["roll"], t["fixture_error_deg"]["pitch"],
                              t["fixture_error_deg"]["heading"]};
  double pose_error =
      rig::math::rotation_angle_deg(rig::math::housing_attitude(true_table, {180, 0, 0}),
                                    rig::math::housing_attitude(cfg->geometry(), {180, 0, 0}));
  Eigen::Vector3d bound = rig::procedure::default_verify_tolerance(cfg->sensor);
  const char* axes[3] = {"roll", "pitch", "yaw"};
  for (int k = 0; k < 3; ++k) {
    double measured = result["misalignment_deg"][axes[k]];
    double truth_k = truth["ins"]["misalignment_deg"][k];
    EXPECT_NEAR(measured, truth_k, bound[k] + pose_error) << axes[k];
  }
  EXPECT_TRUE(result["verify"]["pass"].get<bool>());
  // The best result is uploaded (the multi-pose estimate on rig-sim), method 1 stays reported.
  EXPECT_EQ(result["best"]["chosen"], "multipose") << result["best"].dump();
  EXPECT_EQ(result["upload"]["from"], "multipose");
  EXPECT_EQ(result["final"], "multipose");
  EXPECT_TRUE(result["methods"].contains("m1"));
  // Uploaded whole: stored, active after the re-power, CRC as expected.
  const json& upload = result["upload"];
  EXPECT_TRUE(upload["stored"].get<bool>()) << upload.dump();
  EXPECT_EQ(upload["crc"], upload["expected_crc"]);
  EXPECT_EQ(upload["active"], upload["written"]);
  // Every capture records the precision of its mean, its length and the INS alignment it
  // belongs to, in the same summary as its session file.
  std::map<std::string, std::uint64_t> alignment;
  for (const auto& c : result["captures"]) {
    const std::string name = c["name"];
    ASSERT_TRUE(c["alignment"].is_number_unsigned()) << c.dump();
    alignment[name] = c["alignment"].get<std::uint64_t>();
    EXPECT_GE(alignment[name], 1u) << name;
    ASSERT_TRUE(c["mean_sigma_deg"].is_object()) << c.dump();
    for (const char* axis : {"roll", "pitch", "yaw"})
      EXPECT_GT(c["mean_sigma_deg"][axis].get<double>(), 0) << name;
    EXPECT_NEAR(c["duration_s"].get<double>(), 3.0, 0.5) << name;
    EXPECT_EQ(
        read_json(fs::path((*end)["path"].get<std::string>()) / "captures" / (name + ".json")), c)
        << name;
  }

  // The INS aligned once for the main stations and once more after the upload's re-power:
  // method 4 (h0, roll180) knows its readings share an alignment, and its sigma is the mount's
  // and the captures' own, not the two gyrocompassings' (0.05 deg in yaw).
  EXPECT_EQ(alignment["h0"], alignment["roll180"]);
  EXPECT_EQ(alignment["h0"], alignment["x_down"]);
  EXPECT_GT(alignment["verify_roll180"], alignment["roll180"]);
  EXPECT_EQ(alignment["verify_roll180"], alignment["verify_level_h90"]);
  const json& m4 = result["methods"]["m4"];
  EXPECT_EQ(m4["details"]["alignment"]["same"], true) << m4.dump();
  EXPECT_GT(m4["details"]["alignment"]["seconds_apart"].get<double>(), 10) << m4.dump();
  EXPECT_LT(m4["uncertainty_deg"]["yaw"].get<double>(), 0.005) << m4.dump();
  EXPECT_LT(m4["uncertainty_deg"]["pitch"].get<double>(), 0.005) << m4.dump();
  EXPECT_GT(m4["uncertainty_deg"]["yaw"].get<double>(), cfg->sensor.table_mount_deg()) << m4.dump();

  // Reproducible from the session alone: rigctl replay recomputes the same result from can.log,
  // and notices when the raw data is not what was measured.
  std::string session = (*end)["path"];
  EXPECT_EQ(std::system((std::string(RIGCTL_BIN) + " replay " + session + " >/dev/null").c_str()),
            0);
  fs::path copy = rig.dir() / "tampered";
  fs::copy(session, copy, fs::copy_options::recursive);
  {
    std::ifstream in(copy / "can.log");
    std::string text((std::istreambuf_iterator<char>(in)), {}), out, line;
    std::istringstream lines(text);
    while (std::getline(lines, line)) {
      auto at = line.find(" 390#");  // qw, qx of node 0x10: change a byte of qw
      if (at != std::string::npos) line[at + 7] = line[at + 7] == '0' ? '1' : '0';
      out += line + "\n";
    }
    std::ofstream(copy / "can.log") << out;
  }
  int tampered =
      std::system((std::string(RIGCTL_BIN) + " replay " + copy.string() + " >/dev/null").c_str());
  EXPECT_EQ(WEXITSTATUS(tampered), 1);
}

// Until precise enough on the simulator (white noise, 0.002 deg on heading at 100 Hz): a capture
// that asks for 0.0003 deg ends at its min_s; one that asks for the impossible fails at its max_s
// with the sigma it reached. Each capture's summary is the same in the captures stream, the
// session file and result.json.
TEST(EndToEnd, CaptureUntilPreciseEnoughEndsEarlyOrFailsAtMax) {
  RigHarness rig;
  ASSERT_TRUE(rig.ok()) << rig.failure();
  ASSERT_TRUE(rig.api().call("subscribe", {{"streams", {"captures"}}}).ok());
  const std::string text = "name: e2e-until\n" + kSetup + R"(main:
  - wait_ins: {until: aligned, timeout_s: 120}
  - capture: {name: precise, until_sigma_deg: 0.0003, max_s: 20, min_s: 1}
  - capture: {name: fixed, duration_s: 1}
  - capture: {name: too_precise, until_sigma_deg: 0.000001, max_s: 1.5}
)";
  auto run = rig.api().call("procedure.run", {{"path", rig.write_procedure("until.yaml", text)}});
  ASSERT_TRUE(run.ok()) << run.error().message();
  std::map<std::string, json> streamed;
  std::optional<json> end;
  auto drain = [&] {
    for (;;) {
      auto n = rig.api().next_notification(milliseconds(100));
      if (!n || !*n) return;
      if ((*n)->method == "captures") streamed[(*n)->params.value("name", "")] = (*n)->params;
    }
  };
  for (auto deadline = steady_clock::now() + seconds(120);
       !end && steady_clock::now() < deadline;) {
    drain();
    auto s = rig.api().call("procedure.status");
    if (s && s->value("running", true) == false) end = *s;
  }
  drain();
  ASSERT_TRUE(end.has_value());
  EXPECT_EQ(end->value("outcome", ""), "fail") << end->dump();
  EXPECT_NE(end->value("reason", "")
                .find("capture too_precise: the standard error of the mean "
                      "reached roll "),
            std::string::npos)
      << end->dump();
  EXPECT_NE(end->value("reason", "").find("raise max_s, or check the rig for vibration"),
            std::string::npos)
      << end->dump();
  const fs::path session = end->value("path", "");
  auto result = read_json(session / "result.json");
  std::map<std::string, json> recorded;
  for (const auto& c : result["captures"])
    recorded[c["name"]] = c;
  ASSERT_EQ(recorded.size(), 3u) << result["captures"].dump();
  const json& precise = recorded["precise"];
  EXPECT_LE(precise["mean_sigma_deg"]["yaw"].get<double>(), 0.0003) << precise.dump();
  EXPECT_GE(precise["duration_s"].get<double>(), 1.0) << precise.dump();
  EXPECT_LT(precise["duration_s"].get<double>(), 5.0) << precise.dump();
  EXPECT_GE(precise["samples"].get<int>(), 90) << precise.dump();
  EXPECT_TRUE(recorded["fixed"]["mean_sigma_deg"].is_object());
  EXPECT_NEAR(recorded["too_precise"]["duration_s"].get<double>(), 1.5, 0.2);
  EXPECT_GT(recorded["too_precise"]["mean_sigma_deg"]["yaw"].get<double>(), 0.000001);
  for (const auto& [name, c] : recorded) {
    EXPECT_EQ(read_json(session / "captures" / (name + ".json")), c) << name;
    EXPECT_EQ(streamed[name], c) << name;
  }
}

// A rigctl command's exit code and everything it printed, ended after 60 s (exit 124) if it
// hangs.
std::pair<int, std::string> rigctl_said(const std::string& args) {
  const fs::path out = fs::temp_directory_path() / ("rigctl-said-" + std::to_string(::getpid()));
  const int rc = std::system(
      ("timeout 60 " + std::string(RIGCTL_BIN) + " " + args + " >" + out.string() + " 2>&1")
          .c_str());
  std::ifstream in(out);
  std::string said((std::istreambuf_iterator<char>(in)), {});
  fs::remove(out);
  return {WEXITSTATUS(rc), said};
}

// rigctl replay's output and exit code.
std::pair<int, std::string> replay(const fs::path& session) {
  const fs::path out = session.parent_path() / (session.filename().string() + ".replay.txt");
  int rc = std::system(
      (std::string(RIGCTL_BIN) + " replay " + session.string() + " >" + out.string()).c_str());
  std::ifstream in(out);
  return {WEXITSTATUS(rc), std::string((std::istreambuf_iterator<char>(in)), {})};
}

TEST(EndToEnd, ReplayRecountsTheSamplesLostInACapture) {
  RigHarness rig;
  ASSERT_TRUE(rig.ok()) << rig.failure();
  start(rig, "name: e2e-lost\n" + kSetup + R"(main:
  - wait_ins: {until: aligned, timeout_s: 120}
  - capture: {name: c0, duration_s: 3, max_lost_fraction: 0.1}
)");
  ASSERT_TRUE(rig.wait_progress("capture c0", seconds(120)));
  // Frame 1 (0x290) of three samples never reaches rigd, nor its can.log.
  ASSERT_FALSE(rig.sim({{"cmd", "can.drop"}, {"next", 3}, {"id_min", 0x290}, {"id_max", 0x290}})
                   .contains("error"));
  auto end = rig.wait_procedure_end(seconds(60));
  ASSERT_TRUE(end.has_value());
  ASSERT_EQ(end->value("outcome", ""), "pass") << end->dump();
  const fs::path session = end->value("path", "");
  auto result = read_json(session / "result.json");
  const json& recorded = result["captures"][0];
  ASSERT_GE(recorded.value("lost", 0), 3) << recorded.dump();

  auto [rc, out] = replay(session);
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("identical"), std::string::npos) << out;

  // One more sample lost in the middle of the capture: replay tells.
  auto capture = rig::procedure::capture_from_json(recorded);
  ASSERT_TRUE(capture.ok()) << capture.error().message();
  const auto middle = capture->started + (capture->finished - capture->started) / 2;
  const double middle_s = duration<double>(middle.time_since_epoch()).count();
  fs::path copy = rig.dir() / "one-more-lost";
  fs::copy(session, copy, fs::copy_options::recursive);
  {
    std::ifstream in(copy / "can.log");
    std::string line, text;
    bool removed = false;
    while (std::getline(in, line)) {
      if (!removed && line.find(" 190#") != std::string::npos &&
          std::stod(line.substr(1)) >= middle_s) {
        removed = true;
        continue;
      }
      text += line + "\n";
    }
    ASSERT_TRUE(removed);
    std::ofstream(copy / "can.log") << text;
  }
  auto [rc2, out2] = replay(copy);
  EXPECT_EQ(rc2, 1) << out2;
  EXPECT_NE(out2.find("capture c0: recorded " + std::to_string(recorded.value("lost", 0)) +
                      " lost samples, can.log shows"),
            std::string::npos)
      << out2;

  // A session read back is outside input (docs/robustness.md): a can.log that is a FIFO, a
  // directory or /dev/zero ends replay with exit 2 and the file named, at once; a capture that
  // is a FIFO leaves the certificate without its plot and its manifest check says why.
  const std::vector<std::pair<std::string, std::function<void(const fs::path&)>>> specials = {
      {"is a FIFO", [](const fs::path& f) { ::mkfifo(f.c_str(), 0600); }},
      {"is a directory", [](const fs::path& f) { fs::create_directory(f); }},
      {"is a character device", [](const fs::path& f) { fs::create_symlink("/dev/zero", f); }},
  };
  int n = 0;
  for (const auto& [says, make] : specials) {
    const fs::path bad = rig.dir() / ("special-" + std::to_string(n++));
    fs::copy(session, bad, fs::copy_options::recursive);
    fs::remove(bad / "can.log");
    make(bad / "can.log");
    auto [code, said] = rigctl_said("replay " + bad.string());
    EXPECT_EQ(code, 2) << said;
    EXPECT_NE(said.find("CAN log '" + (bad / "can.log").string() + "' " + says), std::string::npos)
        << said;
    fs::remove_all(bad / "can.log");
    fs::copy_file(session / "can.log", bad / "can.log");
    fs::remove(bad / "captures" / "c0.csv");
    make(bad / "captures" / "c0.csv");
    auto [report_code, report_said] =
        rigctl_said("report " + bad.string() + " --html " + (bad / "cert.html").string());
    EXPECT_EQ(report_code, 0) << report_said;
    std::ifstream html(bad / "cert.html");
    const std::string page((std::istreambuf_iterator<char>(html)), {});
    EXPECT_NE(page.find("does not match its manifest"), std::string::npos);
    EXPECT_NE(page.find(says), std::string::npos) << says;
  }
}

TEST(EndToEnd, VerificationFailsWhenTheUploadIsSkipped) {
  RigHarness rig;
  ASSERT_TRUE(rig.ok()) << rig.failure();
  start(rig, "name: e2e-no-upload\n" + kSetup + R"(main:
  - move: {pose: {roll: 180, pitch: 0, heading: 0}, speed_dps: 60, accel_dps2: 60}
  - wait_ins: {until: aligned, timeout_s: 120}
  - settle: {spread_deg: 0.01, window_s: 0.5, timeout_s: 30}
  - capture: {name: roll180, duration_s: 2}
  - compute: {method: rate-table, name: m1, capture: roll180}
  - capture: {name: verify_roll180, duration_s: 2}
  - verify: {name: roll180, capture: verify_roll180, tolerance_deg: {roll: 0.03, pitch: 0.03, yaw: 0.2}}
)");
  auto end = rig.wait_procedure_end(seconds(180));
  ASSERT_TRUE(end.has_value());
  EXPECT_NE((*end).value("outcome", ""), "pass") << end->dump();
  auto result = read_json(fs::path((*end)["path"].get<std::string>()) / "result.json");
  EXPECT_FALSE(result["verify"].value("pass", true)) << result["verify"].dump();
  EXPECT_TRUE(rig::daemon::verify_manifest((*end)["path"].get<std::string>()).ok());
}

TEST(EndToEnd, TableFaultMidMoveStopsTheRun) {
  RigHarness rig;
  ASSERT_TRUE(rig.ok()) << rig.failure();
  start(rig, kMoves);
  ASSERT_TRUE(rig.wait_progress("move pose roll 180", seconds(120)));
  ASSERT_FALSE(rig.sim({{"cmd", "table.fault"}, {"axis", "inner"}, {"code", 4}}).contains("error"));
  auto end = rig.wait_procedure_end(seconds(60));
  ASSERT_TRUE(end.has_value());
  expect_clean_end(rig, *end, "error", "fault");
  auto status = rig.api().call("status");
  ASSERT_TRUE(status.ok());
  EXPECT_NE((*status)["supervisor"]["last_stop_reason"].dump().find("fault"), std::string::npos)
      << (*status)["supervisor"].dump();
}

TEST(EndToEnd, InterlockOpenedMidMoveStopsTheRun) {
  RigHarness rig;
  ASSERT_TRUE(rig.ok()) << rig.failure();
  start(rig, kMoves);
  ASSERT_TRUE(rig.wait_progress("move pose roll 180", seconds(120)));
  ASSERT_FALSE(rig.sim({{"cmd", "table.interlock"}, {"closed", false}}).contains("error"));
  auto end = rig.wait_procedure_end(seconds(60));
  ASSERT_TRUE(end.has_value());
  expect_clean_end(rig, *end, "error", "interlock");
  // Motion stays refused, with the reason, until the door is closed.
  auto moved = rig.api().call("table.move", {{"axes", {{"inner", 0}, {"middle", 0}, {"outer", 0}}}},
                              seconds(20));
  ASSERT_FALSE(moved.ok());
  EXPECT_EQ(rig::api::rpc_code(moved.error()), 1002);
}

TEST(EndToEnd, ManualMoveThatMissesItsTimeoutStopsTheTable) {
  RigHarness rig;
  ASSERT_TRUE(rig.ok()) << rig.failure();
  ASSERT_TRUE(rig.api().call("table.enable", {{"on", true}}, seconds(10)).ok());
  const auto began = steady_clock::now();
  // 90 deg at 5 deg/s takes 19 s; the move is given 1 s.
  auto moved = rig.api().call("table.move",
                              {{"axes", {{"inner", 90}, {"middle", 0}, {"outer", 0}}},
                               {"speed_dps", 5},
                               {"accel_dps2", 5},
                               {"timeout_s", 1}},
                              seconds(30));
  ASSERT_FALSE(moved.ok());
  EXPECT_EQ(rig::api::rpc_code(moved.error()), 1003) << moved.error().message();
  EXPECT_NE(moved.error().message().find("did not reach its position within 1.0 s (table stopped)"),
            std::string::npos)
      << moved.error().message();
  EXPECT_LT(steady_clock::now() - began, seconds(10));
  EXPECT_TRUE(rig.wait_table_stopped(seconds(5))) << "the table was left moving";
  auto state = rig.sim({{"cmd", "state"}});
  EXPECT_LT(std::abs(state["table"]["axes"][0].value("position_deg", 99.0)), 20.0) << state.dump();
  EXPECT_EQ(state["table"].value("stop_reason", ""), "stop coil") << state.dump();
}

TEST(EndToEnd, CanLostDuringACaptureStopsTheRun) {
  RigHarness rig;
  ASSERT_TRUE(rig.ok()) << rig.failure();
  start(rig, kMoves);
  ASSERT_TRUE(rig.wait_progress("capture c0", seconds(120)));
  ASSERT_FALSE(rig.sim({{"cmd", "can.drop"}, {"probability", 1.0}}).contains("error"));
  auto end = rig.wait_procedure_end(seconds(60));
  ASSERT_TRUE(end.has_value());
  expect_clean_end(rig, *end, "error", "c0");
  auto status = rig.api().call("status");
  ASSERT_TRUE(status.ok());
  EXPECT_FALSE((*status)["supervisor"]["last_stop_reason"].is_null());
}

TEST(EndToEnd, StoreFailureLeavesTheInsAsItWas) {
  RigHarness rig;
  ASSERT_TRUE(rig.ok()) << rig.failure();
  ASSERT_FALSE(rig.sim({{"cmd", "ins.fail_next_store"}}).contains("error"));
  start(rig, "name: e2e-store\n" + kSetup + R"(main:
  - move: {pose: {roll: 180, pitch: 0, heading: 0}, speed_dps: 60, accel_dps2: 60}
  - wait_ins: {until: aligned, timeout_s: 120}
  - capture: {name: roll180, duration_s: 2}
  - compute: {method: rate-table, name: m1, capture: roll180}
  - upload: {from: m1, off_s: 1, boot_timeout_s: 30}
)");
  auto end = rig.wait_procedure_end(seconds(180));
  ASSERT_TRUE(end.has_value());
  expect_clean_end(rig, *end, "fail", "stor");
  auto result = read_json(fs::path((*end)["path"].get<std::string>()) / "result.json");
  EXPECT_FALSE(result["upload"].value("stored", true)) << result["upload"].dump();
  auto truth = rig.sim({{"cmd", "truth"}});
  EXPECT_TRUE(truth["ins"]["stored_set_valid"].get<bool>());
  // Power the INS again: what it applies is still the neutral set it booted with.
  ASSERT_TRUE(rig.power_ins_and_wait_boot(seconds(30)));
  auto params = rig.api().call("ins.parameters", json::object(), seconds(10));
  ASSERT_TRUE(params.ok()) << params.error().message();
  EXPECT_FALSE((*params)["active"]["enabled"].get<bool>()) << params->dump();
}

TEST(EndToEnd, InsRestorePutsBackTheSetARunReplaced) {
  RigHarness rig;
  ASSERT_TRUE(rig.ok()) << rig.failure();
  start(rig, "name: e2e-restore\n" + kSetup + R"(main:
  - move: {pose: {roll: 180, pitch: 0, heading: 0}, speed_dps: 60, accel_dps2: 60}
  - wait_ins: {until: aligned, timeout_s: 120}
  - capture: {name: roll180, duration_s: 2}
  - compute: {method: rate-table, name: m1, capture: roll180}
  - upload: {from: m1, off_s: 1, boot_timeout_s: 30}
)");
  auto end = rig.wait_procedure_end(seconds(180));
  ASSERT_TRUE(end.has_value());
  ASSERT_EQ(end->value("outcome", ""), "pass") << end->dump();
  auto session = (*end)["session"].get<std::string>();
  auto result = read_json(fs::path((*end)["path"].get<std::string>()) / "result.json");
  ASSERT_TRUE(result["upload"].value("stored", false)) << result["upload"].dump();
  ASSERT_TRUE(result["upload"]["written"].value("enabled", false));

  auto missing =
      rig.api().call("ins.restore", {{"session", "20261213T004725Z-no-such-session"}}, seconds(10));
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(rig::api::rpc_code(missing.error()), 1004) << missing.error().message();
  auto not_an_id = rig.api().call("ins.restore", {{"session", "no-such-session"}}, seconds(10));
  ASSERT_FALSE(not_an_id.ok());
  EXPECT_EQ(rig::api::rpc_code(not_an_id.error()), -32602) << not_an_id.error().message();

  // The run replaced the neutral set the simulated INS was built with: restore puts it back,
  // stored and active after a re-power, with its CRC.
  ASSERT_TRUE(rig.power_ins_and_wait_boot(seconds(30)));
  auto restored = rig.api().call("ins.restore", {{"session", session}}, seconds(60));
  ASSERT_TRUE(restored.ok()) << restored.error().message();
  EXPECT_FALSE((*restored)["restored"].value("enabled", true)) << restored->dump();
  // The restore is an audited session of its own: who asked, from which session, the as-found
  // and as-left sets, listed like any run.
  auto record = rig.api().call("sessions.show", {{"id", (*restored)["session"]}}, seconds(10));
  ASSERT_TRUE(record.ok()) << record.error().message();
  EXPECT_EQ(record->value("procedure", ""), "ins-restore");
  EXPECT_EQ((*record)["restore"].value("from_session", ""), session) << record->dump();
  EXPECT_NE((*record)["restore"].value("requested_by", "").find("client"), std::string::npos);
  ASSERT_EQ((*record)["uploads"].size(), 1u);
  EXPECT_TRUE((*record)["uploads"][0]["previous"]["active"].value("enabled", false))
      << "as-found: the calibration's set";
  EXPECT_FALSE((*record)["uploads"][0]["active"].value("enabled", true)) << "as-left";
  auto listed = rig.api().call("sessions.list", json::object(), seconds(10));
  ASSERT_TRUE(listed.ok());
  bool found = false;
  for (const auto& s : (*listed)["sessions"])
    found = found || s["id"] == (*restored)["session"];
  EXPECT_TRUE(found) << listed->dump();
  auto params = rig.api().call("ins.parameters", json::object(), seconds(10));
  ASSERT_TRUE(params.ok()) << params.error().message();
  for (const char* axis : {"roll", "pitch", "yaw"})
    EXPECT_EQ((*params)["active"].value(axis, 1.0), 0.0) << params->dump();
  EXPECT_FALSE((*params)["active"].value("enabled", true)) << params->dump();
  EXPECT_EQ((*params)["active_crc"], (*params)["stored_crc"]) << params->dump();
  auto truth = rig.sim({{"cmd", "truth"}});
  EXPECT_TRUE(truth["ins"].value("stored_set_valid", false)) << truth.dump();

  // SIGTERM while a restore re-powers the INS: rigd lets it finish whole, answers, then exits.
  std::optional<rig::Result<json>> again;
  std::thread restoring([&] {
    again = rig.api().call("ins.restore", {{"session", session}}, seconds(60));
  });
  auto deadline = steady_clock::now() + seconds(20);
  bool off = false;
  while (!off && steady_clock::now() < deadline) {
    off = !rig.sim({{"cmd", "state"}})["relay"].value("coil", true);
    std::this_thread::sleep_for(milliseconds(5));
  }
  EXPECT_TRUE(off) << "the restore never switched the INS off";
  EXPECT_EQ(rig.stop_rigd(SIGTERM), 0);
  restoring.join();
  ASSERT_TRUE(again.has_value());
  EXPECT_TRUE(again->ok()) << again->error().message();
  EXPECT_TRUE(rig.sim({{"cmd", "truth"}})["ins"].value("stored_set_valid", false));
}

TEST(EndToEnd, SigtermMidProcedureAbortsAndCompletesTheSession) {
  RigHarness rig;
  ASSERT_TRUE(rig.ok()) << rig.failure();
  auto run = start(rig, kMoves);
  ASSERT_TRUE(rig.wait_progress("capture c0", seconds(120)));
  // Another client's manual move is refused because the procedure runs (1007), not as "busy"
  // although the run's client owns motion.
  auto other = rig::api::Client::connect((rig.dir() / "rigd.sock").string(), seconds(5));
  ASSERT_TRUE(other.ok()) << other.error().message();
  auto move = other->call("table.move", {{"axes", {{"inner", 10}, {"outer", 0}}}}, seconds(10));
  ASSERT_FALSE(move.ok());
  EXPECT_EQ(rig::api::rpc_code(move.error()), 1007) << move.error().message();
  EXPECT_NE(move.error().message().find("procedure e2e-moves is running: abort it first"),
            std::string::npos)
      << move.error().message();
  EXPECT_EQ(rig.stop_rigd(SIGTERM), 0);
  fs::path session = run.value("path", "");
  EXPECT_TRUE(rig.wait_table_stopped(seconds(20)));
  auto manifest = rig::daemon::verify_manifest(session);
  EXPECT_TRUE(manifest.ok()) << manifest.error().message();
  auto result = read_json(session / "result.json");
  EXPECT_EQ(result.value("outcome", ""), "aborted");
  EXPECT_EQ(result.value("reason", ""), "SIGTERM");
  // Replay recomputes what the aborted run reached and says where it ended.
  const fs::path out = rig.dir() / "replay.out";
  const int replay = std::system(
      (std::string(RIGCTL_BIN) + " replay " + session.string() + " > " + out.string() + " 2>&1")
          .c_str());
  std::ifstream in(out);
  std::string said((std::istreambuf_iterator<char>(in)), {});
  EXPECT_EQ(WEXITSTATUS(replay), 0) << said;
  EXPECT_NE(said.find("the run ended (aborted) before capture 'c0'"), std::string::npos) << said;
  EXPECT_EQ(said.find("not among the captures"), std::string::npos) << said;
}

TEST(EndToEnd, ValidationErrorsReachTheClientWithFileAndLine) {
  RigHarness rig;
  ASSERT_TRUE(rig.ok()) << rig.failure();
  auto path = rig.write_procedure("bad.yaml",
                                  "name: bad\nmain:\n  - power: {on: true}\n"
                                  "  - wobble: {hard: true}\n");
  auto run = rig.api().call("procedure.run", {{"path", path}});
  ASSERT_FALSE(run.ok());
  EXPECT_EQ(rig::api::rpc_code(run.error()), 1005);
  const auto& errors = rig.api().last_error_data()["errors"];
  ASSERT_TRUE(errors.is_array() && !errors.empty()) << rig.api().last_error_data().dump();
  EXPECT_EQ(errors[0]["file"], path);
  EXPECT_EQ(errors[0]["line"], 4);
  EXPECT_NE(run.error().message().find("bad.yaml:4:"), std::string::npos) << run.error().message();
}

}  // namespace

namespace {

// status's ins section once `pred` holds for it (status is polled; nullopt on the deadline).
std::optional<json> ins_status_when(RigHarness& rig, const std::function<bool(const json&)>& pred,
                                    seconds timeout) {
  auto deadline = steady_clock::now() + timeout;
  while (steady_clock::now() < deadline) {
    auto s = rig.api().call("status");
    if (s && pred(*s)) return *s;
    (void)rig.api().next_notification(milliseconds(50));
  }
  return std::nullopt;
}

std::string capture_refusal(RigHarness& rig) {
  auto c = rig.api().call("capture", {{"duration_s", 0.5}}, seconds(20));
  EXPECT_FALSE(c.ok()) << "a capture was taken: " << (c ? c->dump() : "");
  return c ? std::string() : c.error().message();
}

}  // namespace

// A manual session: the INS off, powered, started (aligned), stopped, off again. A capture is
// refused with the INS's real state each time it is not ready, and status says what is true.
TEST(EndToEnd, ManualSessionStartsTheInsAndStatusSaysWhatIsTrue) {
  RigHarness rig;
  ASSERT_TRUE(rig.ok()) << rig.failure();
  auto off = ins_status_when(
      rig, [](const json& s) { return s["power"].value("connected", false); }, seconds(20));
  ASSERT_TRUE(off) << "the relay never connected";
  EXPECT_EQ((*off)["ins"]["state"], "off") << off->dump();
  EXPECT_NE(capture_refusal(rig).find("the INS is powered off: switch it on (rigctl power on)"),
            std::string::npos);
  auto start_refused = rig.api().call("ins.start", json::object(), seconds(20));
  ASSERT_FALSE(start_refused.ok());
  EXPECT_NE(start_refused.error().message().find("powered off"), std::string::npos);

  ASSERT_TRUE(rig.power_ins_and_wait_boot(seconds(30)));
  auto pre = ins_status_when(
      rig, [](const json& s) { return s["ins"]["state"] == "pre-operational"; }, seconds(10));
  ASSERT_TRUE(pre) << "the INS did not report pre-operational after its boot-up";
  EXPECT_TRUE((*pre)["ins"]["aligned"].is_null()) << pre->dump();
  EXPECT_NE(capture_refusal(rig).find("pre-operational"), std::string::npos);

  auto started = rig.api().call("ins.start", {{"until", "aligned"}}, seconds(60));
  ASSERT_TRUE(started.ok()) << started.error().message();
  EXPECT_EQ((*started)["state"], "ready");
  auto capture = rig.api().call("capture", {{"duration_s", 0.5}, {"name", "manual"}}, seconds(20));
  ASSERT_TRUE(capture.ok()) << capture.error().message();
  EXPECT_GT((*capture)["samples"].get<int>(), 10);
  EXPECT_FALSE(capture->contains("sigma_reached")) << "only for until_sigma_deg";

  // Until precise enough, as a procedure's capture step (the simulator's heading noise is about
  // 0.002 deg at 100 Hz): 0.0003 deg ends soon after min_s; the impossible ends at max_s.
  auto precise = rig.api().call(
      "capture", {{"until_sigma_deg", 0.0003}, {"max_s", 10}, {"min_s", 1}, {"name", "precise"}},
      seconds(30));
  ASSERT_TRUE(precise.ok()) << precise.error().message();
  EXPECT_EQ((*precise)["sigma_reached"], true) << precise->dump();
  EXPECT_LE((*precise)["mean_sigma_deg"]["yaw"].get<double>(), 0.0003) << precise->dump();
  EXPECT_GE((*precise)["duration_s"].get<double>(), 1.0) << precise->dump();
  EXPECT_LT((*precise)["duration_s"].get<double>(), 5.0) << precise->dump();
  auto too_precise =
      rig.api().call("capture", {{"until_sigma_deg", 0.000001}, {"max_s", 1.2}}, seconds(30));
  ASSERT_TRUE(too_precise.ok()) << too_precise.error().message();
  EXPECT_EQ((*too_precise)["sigma_reached"], false) << too_precise->dump();
  EXPECT_NEAR((*too_precise)["duration_s"].get<double>(), 1.2, 0.2) << too_precise->dump();
  // The length is checked as the loader checks a capture step's, before anything is captured.
  for (const auto& [params, says] : std::vector<std::pair<json, std::string>>{
           {{{"until_sigma_deg", 0.001}}, "'until_sigma_deg' needs max_s"},
           {{{"until_sigma_deg", 0}, {"max_s", 1}}, "until_sigma_deg must be above 0"},
           {{{"until_sigma_deg", 1.5}, {"max_s", 1}}, "'until_sigma_deg' must be <= 1"},
           {{{"until_sigma_deg", 0.001}, {"max_s", 1}, {"min_s", 2}},
            "min_s 2 s is above max_s 1 s"},
           {{{"duration_s", 1}, {"max_s", 2}}, "'max_s' applies only with until_sigma_deg"},
           {{{"duration_s", 1}, {"until_sigma_deg", 0.001}, {"max_s", 2}},
            "give exactly one of duration_s and until_sigma_deg"},
           {{{"name", "x"}}, "give exactly one of duration_s and until_sigma_deg"}}) {
    auto refused = rig.api().call("capture", params, seconds(10));
    ASSERT_FALSE(refused.ok()) << params.dump() << " was taken";
    EXPECT_NE(refused.error().message().find(says), std::string::npos)
        << params.dump() << ": " << refused.error().message();
  }
  // rigctl capture --until-sigma: exit 0 when reached, 1 when it ended at --max.
  ASSERT_TRUE(rig.api().call("release").ok());
  const std::string rigctl =
      std::string(RIGCTL_BIN) + " --socket " + (rig.dir() / "rigd.sock").string() + " capture ";
  EXPECT_EQ(WEXITSTATUS(std::system(
                (rigctl + "--until-sigma 0.0003 --max 10 --min 1 >/dev/null 2>&1").c_str())),
            0);
  EXPECT_EQ(
      WEXITSTATUS(std::system((rigctl + "--until-sigma 0.000001 --max 1 >/dev/null 2>&1").c_str())),
      1);
  EXPECT_EQ(WEXITSTATUS(std::system((rigctl + "--until-sigma 0.001 >/dev/null 2>&1").c_str())), 2);

  auto stopped = rig.api().call("ins.stop", json::object(), seconds(10));
  ASSERT_TRUE(stopped.ok()) << stopped.error().message();
  EXPECT_EQ((*stopped)["state"], "pre-operational");
  EXPECT_NE(capture_refusal(rig).find("pre-operational"), std::string::npos);

  // Powered off: not "lost, aligned, compensated" with the old attitude, and the INS falling
  // silent is not reported as a wiring fault.
  ASSERT_TRUE(rig.api().call("subscribe", {{"streams", {"events"}}}).ok());
  ASSERT_TRUE(rig.api().call("ins.power", {{"on", false}}, seconds(10)).ok());
  std::string silent;
  for (auto deadline = steady_clock::now() + seconds(10);
       silent.empty() && steady_clock::now() < deadline;) {
    auto n = rig.api().next_notification(milliseconds(100));
    if (n && *n && (*n)->method == "events" && (*n)->params.value("kind", "") == "ins")
      silent = (*n)->params.value("message", "");
  }
  EXPECT_NE(silent.find("switched its power off (expected)"), std::string::npos) << silent;
  EXPECT_EQ(silent.find("check the CAN wiring"), std::string::npos) << silent;
  auto dark = ins_status_when(
      rig,
      [](const json& s) {
        return s["ins"].value("node_state", "").rfind("lost", 0) == 0;  // "lost (no heartbeat)"
      },
      seconds(10));
  ASSERT_TRUE(dark) << "the INS's heartbeat did not stop after the power off";
  EXPECT_EQ((*dark)["ins"]["state"], "off");
  EXPECT_TRUE((*dark)["ins"]["aligned"].is_null());
  EXPECT_TRUE((*dark)["ins"]["attitude_deg"].is_null());
  EXPECT_TRUE((*dark)["ins"]["last_attitude_deg"].is_object());
}
