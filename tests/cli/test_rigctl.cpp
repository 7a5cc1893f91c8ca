// Runs the built rigctl binary and checks its output formats and every bad-input case.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include "rig/records/store.hpp"
#include "rig/session/session_record.hpp"

namespace {

struct Outcome {
  int exit_code = -1;
  std::string out, err;
};

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// rigctl run with `args`, its output caught in files named after `base`; `in_source`: run in the
// source tree (examples name procedures/..., config/...), without a daemon.
Outcome run_rigctl(const std::vector<std::string>& args, const std::string& base, bool in_source) {
  const std::string out_path = base + ".out", err_path = base + ".err";
  const pid_t pid = fork();
  if (pid == 0) {
    if (in_source) {
      if (chdir(RIG_SOURCE_DIR) != 0) _exit(126);
      setenv("RIGD_SOCKET", "/nonexistent/rigd.sock", 1);
    }
    const int out = open(out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
    const int err = open(err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
    dup2(out, 1);
    dup2(err, 2);
    std::vector<std::string> copy = args;
    std::vector<char*> argv{const_cast<char*>(RIGCTL_PATH)};
    for (auto& a : copy)
      argv.push_back(a.data());
    argv.push_back(nullptr);
    execv(RIGCTL_PATH, argv.data());
    _exit(127);
  }
  int status = 0;
  waitpid(pid, &status, 0);
  Outcome r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  r.out = slurp(out_path);
  r.err = slurp(err_path);
  unlink(out_path.c_str());
  unlink(err_path.c_str());
  return r;
}

Outcome rigctl(const std::vector<std::string>& args) {
  static int counter = 0;
  return run_rigctl(
      args,
      testing::TempDir() + "rigctl_" + std::to_string(getpid()) + "_" + std::to_string(counter++),
      false);
}

int lines(const std::string& s) {
  int n = 0;
  for (char c : s)
    n += c == '\n';
  return n;
}

// Exit 2, exactly one line on stderr that names the argument and says what is wrong.
void expect_bad_input(const std::vector<std::string>& args, const std::string& argument,
                      const std::string& what) {
  const Outcome r = rigctl(args);
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_EQ(lines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find(argument), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(what), std::string::npos) << r.err;
  EXPECT_TRUE(r.out.empty()) << r.out;
}

std::string write_file(const std::string& name, const std::string& text) {
  const std::string path = testing::TempDir() + name;
  std::ofstream(path) << text;
  return path;
}

}  // namespace

TEST(Rigctl, Version) {
  const Outcome r = rigctl({"--version"});
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.out.find("0.1.0"), std::string::npos) << r.out;
}

TEST(Rigctl, RateTableJsonIsTheSpecifiedObject) {
  const Outcome r = rigctl(
      {"compute", "rate-table", "--pose", "180,0,0", "--measured", "179.9,0.05,359.98", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(r.err.empty()) << r.err;
  EXPECT_EQ(lines(r.out), 1);
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j.size(), 4u);
  EXPECT_EQ(j.at("method"), "rate-table");
  // SciPy reference values (see tests/math/test_independent.cpp).
  EXPECT_NEAR(j.at("misalignment_deg").at("roll").get<double>(), 0.099982578741, 1e-9);
  EXPECT_NEAR(j.at("misalignment_deg").at("pitch").get<double>(), 0.050034827379, 1e-9);
  EXPECT_NEAR(j.at("misalignment_deg").at("yaw").get<double>(), -0.019912710724, 1e-9);
  EXPECT_EQ(j.at("raw_deg").at("roll"), j.at("misalignment_deg").at("roll"));
  EXPECT_GT(j.at("uncertainty_deg").at("yaw").get<double>(), 0.04);
}

// `rigctl history SERIAL --imu`: the sensors' own errors of a unit from the results database,
// one line per parameter and session; --csv one row each.
TEST(RigctlHistory, ImuListsEveryParameterOfEverySessionNewestFirst) {
  const std::string db =
      testing::TempDir() + "rigctl_history_" + std::to_string(getpid()) + ".sqlite";
  std::filesystem::remove(db);
  {
    auto store = rig::records::Store::open({rig::records::Target::Kind::sqlite, db});
    ASSERT_TRUE(store.ok()) << store.error().message();
    auto parameter = [](double value, double sigma, const char* unit, nlohmann::json tolerance,
                        bool pass) {
      return nlohmann::json{{"value", value}, {"sigma", sigma},         {"expanded", 2 * sigma},
                            {"unit", unit},   {"tolerance", tolerance}, {"pass", pass}};
    };
    for (const auto& [id, started, sf] : {std::tuple{"S1", "2026-01-01T10:00:00.000Z", -20.0},
                                          std::tuple{"S2", "2026-02-01T10:00:00.000Z", -130.25}}) {
      nlohmann::json result = {
          {"outcome", "pass"},
          {"started", started},
          {"ins", {{"serial", 777}}},
          {"imu_estimates",
           {{{"name", "imu"},
             {"model", "imu-multiposition"},
             {"parameters",
              {{"accel_bias_x", parameter(152.125, 4.5, "ug", 300.0, true)},
               {"accel_sf_y", parameter(sf, 6.0, "ppm", 100.0, std::abs(sf) <= 100)},
               {"misalignment_roll", parameter(0.25, 0.001, "deg", nullptr, true)}}}}}}};
      auto rec = rig::records::parse_session(id, "/s", result.dump(), "", "", "");
      ASSERT_TRUE(rec.ok()) << rec.error().message();
      ASSERT_TRUE(store->record(*rec).ok());
    }
    nlohmann::json plain = {{"outcome", "pass"}, {"ins", {{"serial", 778}}}};
    ASSERT_TRUE(
        store->record(*rig::records::parse_session("S3", "/s", plain.dump(), "", "", "")).ok());
  }
  auto text = rigctl({"history", "777", "--imu", "--db", db});
  ASSERT_EQ(text.exit_code, 0) << text.err;
  std::vector<std::string> lines;
  std::istringstream in(text.out);
  for (std::string line; std::getline(in, line);)
    lines.push_back(line);
  ASSERT_EQ(lines.size(), 7u) << text.out;  // a header and 3 parameters of 2 sessions
  EXPECT_NE(lines[0].find("parameter"), std::string::npos) << lines[0];
  EXPECT_NE(lines[0].find("decision"), std::string::npos) << lines[0];
  EXPECT_EQ(lines[1].rfind("2026-02-01T10:00:00.000Z", 0), 0u) << lines[1];  // newest first
  EXPECT_NE(lines[2].find("accel_sf_y"), std::string::npos) << lines[2];
  EXPECT_NE(lines[2].find("-130.25"), std::string::npos) << lines[2];
  EXPECT_NE(lines[2].find("FAIL"), std::string::npos) << lines[2];
  EXPECT_NE(lines[3].find("not judged"), std::string::npos) << lines[3];
  EXPECT_NE(lines[5].find("-20 ppm"), std::string::npos) << lines[5];
  EXPECT_NE(lines[5].find(" pass"), std::string::npos) << lines[5];

  auto csv = rigctl({"history", "777", "--imu", "--csv", "--db", db});
  ASSERT_EQ(csv.exit_code, 0) << csv.err;
  EXPECT_EQ(csv.out.rfind("started,session,serial,estimate,model,parameter,sensor,kind,term,"
                          "value,unit,sigma,expanded,tolerance,decision\n",
                          0),
            0u)
      << csv.out;
  EXPECT_NE(csv.out.find("2026-02-01T10:00:00.000Z,S2,777,imu,imu-multiposition,accel_sf_y,"
                         "accel,scale_factor,y,-130.25,ppm,6,12,100,fail\n"),
            std::string::npos)
      << csv.out;
  EXPECT_NE(csv.out.find(",misalignment_roll,,misalignment,roll,0.25,deg,0.001,0.002,,\n"),
            std::string::npos)
      << csv.out;

  auto none = rigctl({"history", "778", "--imu", "--db", db});
  EXPECT_EQ(none.exit_code, 0) << none.err;
  EXPECT_NE(none.out.find("no estimates of the sensors' own errors recorded for 778"),
            std::string::npos)
      << none.out;
  auto both = rigctl({"history", "777", "--imu", "--drift", "--db", db});
  EXPECT_EQ(both.exit_code, 2) << both.out;
  for (const char* end : {"", "-wal", "-shm"})
    std::filesystem::remove(db + end);
}

TEST(Rigctl, HeadingsInAnyRange) {
  const Outcome a = rigctl(
      {"compute", "rate-table", "--pose", "180,0,360", "--measured", "179.9,0.05,-0.02", "--json"});
  const Outcome b = rigctl({"compute", "rate-table", "--pose", "180,0,-720", "--measured",
                            "179.9,0.05,719.98", "--json"});
  ASSERT_EQ(a.exit_code, 0) << a.err;
  ASSERT_EQ(b.exit_code, 0) << b.err;
  const auto ja = nlohmann::json::parse(a.out), jb = nlohmann::json::parse(b.out);
  EXPECT_NEAR(ja["misalignment_deg"]["yaw"].get<double>(), -0.019912710724, 1e-9);
  EXPECT_NEAR(jb["misalignment_deg"]["yaw"].get<double>(), -0.019912710724, 1e-9);
}

TEST(Rigctl, HumanOutputIsAnAlignedTable) {
  const Outcome r = rigctl(
      {"compute", "level-reversal", "--before", "0.12,-0.05,10", "--after", "0.08,-0.01,190"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("misalignment_deg"), std::string::npos);
  std::istringstream in(r.out);
  std::string line, header, roll, pitch, yaw;
  std::getline(in, line);
  std::getline(in, header);
  std::getline(in, roll);
  std::getline(in, pitch);
  std::getline(in, yaw);
  EXPECT_EQ(header.size(), roll.size());
  EXPECT_EQ(roll.size(), yaw.size());
  EXPECT_NE(roll.find("-0.100000"), std::string::npos) << roll;
  EXPECT_NE(pitch.find("0.030000"), std::string::npos) << pitch;
  EXPECT_NE(yaw.find('-'), std::string::npos) << yaw;  // unobservable
  EXPECT_NE(r.out.find("plate_tilt_roll_deg"), std::string::npos);
}

TEST(Rigctl, ReversalJsonHasNullForUnobservableAxes) {
  const Outcome l = rigctl({"compute", "level-reversal", "--before", "0.12,-0.05,10", "--after",
                            "0.08,-0.01,190", "--json"});
  ASSERT_EQ(l.exit_code, 0) << l.err;
  const auto jl = nlohmann::json::parse(l.out);
  EXPECT_EQ(jl["method"], "level-reversal");
  EXPECT_TRUE(jl["misalignment_deg"]["yaw"].is_null());
  EXPECT_TRUE(jl["uncertainty_deg"]["yaw"].is_null());
  EXPECT_NEAR(jl["misalignment_deg"]["roll"].get<double>(), -0.10, 1e-12);
  EXPECT_NEAR(jl["raw_deg"]["roll"].get<double>(), 0.10, 1e-12);

  const Outcome r = rigctl(
      {"compute", "roll-reversal", "--before", "0,0.1,20", "--after", "180,-0.1,19.8", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto jr = nlohmann::json::parse(r.out);
  EXPECT_EQ(jr["method"], "roll-reversal");
  EXPECT_TRUE(jr["misalignment_deg"]["roll"].is_null());
  EXPECT_NEAR(jr["misalignment_deg"]["pitch"].get<double>(), -0.1, 1e-9);
  EXPECT_NEAR(jr["misalignment_deg"]["yaw"].get<double>(), -0.1, 1e-9);

  // Standing, x up, sensor y raised by 0.2 deg in both readings: yaw = +0.2.
  // q = Rz(h) Ry(90) Rx(0.2 deg)... built by hand: Ry(90) = (cos45, 0, sin45, 0).
  const Outcome s = rigctl({"compute", "standing-reversal", "--before-quat",
                            "0.7071067811865476,0,0.7071067811865476,0", "--after-quat",
                            "0,-0.7071067811865476,0,0.7071067811865476", "--json"});
  ASSERT_EQ(s.exit_code, 0) << s.err;
  const auto js = nlohmann::json::parse(s.out);
  EXPECT_EQ(js["method"], "standing-reversal");
  EXPECT_TRUE(js["misalignment_deg"]["roll"].is_null());
  EXPECT_TRUE(js["misalignment_deg"]["pitch"].is_null());
  EXPECT_NEAR(js["misalignment_deg"]["yaw"].get<double>(), 0.0, 1e-9);
}

TEST(Rigctl, CompensateJson) {
  const Outcome r = rigctl({"compensate", "--misalignment", "0.1,0.05,-0.02", "--measured",
                            "179.9,0.05,359.98", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j.size(), 1u);
  const auto& a = j.at("attitude_deg");
  EXPECT_NEAR(std::abs(a.at("roll").get<double>()), 180.0, 1e-3);
  EXPECT_NEAR(a.at("pitch").get<double>(), 0.0, 1e-3);
  const double h = a.at("heading").get<double>();
  EXPECT_TRUE(h < 1e-3 || h > 360 - 1e-3) << h;
  const Outcome table =
      rigctl({"compensate", "--misalignment", "0.1,0.05,-0.02", "--measured", "179.9,0.05,359.98"});
  ASSERT_EQ(table.exit_code, 0);
  EXPECT_NE(table.out.find("heading"), std::string::npos);
}

TEST(Rigctl, SensorSpecChangesTheUncertainty) {
  const std::string spec = write_file("rigctl_sensor.yaml", "accel_bias_ug: 1000\n");
  const Outcome r = rigctl({"compute", "level-reversal", "--before", "0,0,0", "--after", "0,0,180",
                            "--json", "--sensor", spec});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_GT(nlohmann::json::parse(r.out)["uncertainty_deg"]["roll"].get<double>(), 0.057);
  const std::string bad = write_file("rigctl_sensor_bad.yaml", "accel_bias_ug: 1\nbogus: 2\n");
  expect_bad_input(
      {"compute", "level-reversal", "--before", "0,0,0", "--after", "0,0,180", "--sensor", bad},
      "--sensor", ":2: unknown key 'bogus'");
  expect_bad_input({"compute", "level-reversal", "--before", "0,0,0", "--after", "0,0,180",
                    "--sensor", bad + ".missing"},
                   "--sensor", "no such file");
}

TEST(Rigctl, BadInputWrongCount) {
  expect_bad_input({"compute", "rate-table", "--pose", "180,0", "--measured", "1,2,3"}, "--pose",
                   "expected 3");
  expect_bad_input({"compute", "rate-table", "--pose", "180,0,0", "--measured", "1,2,3,4"},
                   "--measured", "expected 3");
  expect_bad_input(
      {"compute", "standing-reversal", "--before-quat", "1,0,0", "--after-quat", "0,0,0,1"},
      "--before-quat", "expected 4");
  expect_bad_input({"compensate", "--misalignment", "0.1,0.1", "--measured", "1,2,3"},
                   "--misalignment", "expected 3");
}

TEST(Rigctl, BadInputNotANumber) {
  expect_bad_input({"compute", "rate-table", "--pose", "180,x,0", "--measured", "1,2,3"}, "--pose",
                   "'x' is not a number");
  expect_bad_input({"compute", "level-reversal", "--before", "1,,3", "--after", "1,2,3"},
                   "--before", "is not a number");
  expect_bad_input({"compensate", "--misalignment", "0.1,0.1,1e", "--measured", "1,2,3"},
                   "--misalignment", "not a number");
}

TEST(Rigctl, BadInputNanAndInf) {
  expect_bad_input({"compute", "rate-table", "--pose", "180,0,nan", "--measured", "1,2,3"},
                   "--pose", "not a finite number");
  expect_bad_input({"compute", "roll-reversal", "--before", "0,0,0", "--after", "inf,0,0"},
                   "--after", "not a finite number");
  expect_bad_input({"compensate", "--misalignment", "0.1,-INF,0", "--measured", "1,2,3"},
                   "--misalignment", "not a finite number");
}

TEST(Rigctl, BadInputPitchBeyond90) {
  expect_bad_input({"compute", "rate-table", "--pose", "180,95,0", "--measured", "1,2,3"}, "--pose",
                   "pitch 95 is outside [-90, 90]");
  expect_bad_input({"compensate", "--misalignment", "0,0,0", "--measured", "1,-90.5,3"},
                   "--measured", "outside [-90, 90]");
}

TEST(Rigctl, BadInputQuaternion) {
  expect_bad_input(
      {"compute", "standing-reversal", "--before-quat", "0,0,0,0", "--after-quat", "0,0,0,1"},
      "--before-quat", "not a unit quaternion");
  // Not standing: x axis horizontal.
  expect_bad_input(
      {"compute", "standing-reversal", "--before-quat", "1,0,0,0", "--after-quat", "0,0,0,1"},
      "--before-quat", "from the vertical");
}

TEST(Rigctl, ReversalWarnsBeyond2AndRefusesBeyond10) {
  // 3 deg off a half turn: result with one warning line.
  const Outcome w =
      rigctl({"compute", "level-reversal", "--before", "0,0,10", "--after", "0,0,187", "--json"});
  EXPECT_EQ(w.exit_code, 0);
  EXPECT_EQ(lines(w.err), 1) << w.err;
  EXPECT_NE(w.err.find("warning"), std::string::npos);
  EXPECT_NE(w.err.find("--after"), std::string::npos);
  EXPECT_NO_THROW(nlohmann::json::parse(w.out));
  // Thresholds are options.
  const Outcome quiet = rigctl(
      {"compute", "level-reversal", "--before", "0,0,10", "--after", "0,0,187", "--warn-deg", "5"});
  EXPECT_EQ(quiet.exit_code, 0);
  EXPECT_TRUE(quiet.err.empty()) << quiet.err;
  // 15 deg off: refused.
  expect_bad_input({"compute", "level-reversal", "--before", "0,0,10", "--after", "0,0,175"},
                   "--after", "refusing beyond 10");
  expect_bad_input({"compute", "level-reversal", "--before", "0,0,10", "--after", "0,0,187",
                    "--refuse-deg", "2.5", "--warn-deg", "1"},
                   "--after", "refusing beyond 2.5");
  // Rolled instead of turned about the vertical, and the reverse for roll reversal.
  expect_bad_input({"compute", "level-reversal", "--before", "0,0,0", "--after", "180,0,0"},
                   "--after", "about the vertical");
  expect_bad_input({"compute", "roll-reversal", "--before", "0,0,0", "--after", "0,0,180"},
                   "--after", "about the housing x axis");
  // Standing pair not turned.
  expect_bad_input(
      {"compute", "standing-reversal", "--before-quat", "0.7071067811865476,0,0.7071067811865476,0",
       "--after-quat", "0.7071067811865476,0,0.7071067811865476,0"},
      "--after-quat", "refusing");
  expect_bad_input({"compute", "level-reversal", "--before", "0,0,0", "--after", "0,0,180",
                    "--refuse-deg", "1", "--warn-deg", "2"},
                   "--refuse-deg", ">= --warn-deg");
}

TEST(Rigctl, MisalignmentAboveLimitIsRefused) {
  expect_bad_input({"compute", "rate-table", "--pose", "180,0,0", "--measured", "178.5,0,0"},
                   "--limit-deg", "roll misalignment 1.500 deg exceeds the limit of 1 deg");
  const Outcome allowed = rigctl({"compute", "rate-table", "--pose", "180,0,0", "--measured",
                                  "178.5,0,0", "--limit-deg", "2"});
  EXPECT_EQ(allowed.exit_code, 0) << allowed.err;
  expect_bad_input({"compute", "level-reversal", "--before", "0,1.2,0", "--after", "0,1.2,180"},
                   "--limit-deg", "pitch misalignment");
  expect_bad_input({"compensate", "--misalignment", "0,0,3", "--measured", "1,2,3"},
                   "--misalignment", "yaw misalignment 3.000");
  expect_bad_input(
      {"compute", "rate-table", "--pose", "180,0,0", "--measured", "180,0,0", "--limit-deg", "-1"},
      "--limit-deg", "positive");
}

TEST(Rigctl, UsageErrorsAreOneLineExit2) {
  expect_bad_input({"compute", "rate-table", "--pose", "180,0,0"}, "--measured", "required");
  expect_bad_input({"compute", "bogus"}, "bogus", "");
  expect_bad_input({"compute"}, "compute", "give a method");
  expect_bad_input(
      {"compute", "rate-table", "--pose", "1,2,3", "--measured", "1,2,3", "--limit-deg", "abc"},
      "--limit-deg", "");
}

TEST(Rigctl, UnknownCommandsAreNamed) {
  expect_bad_input({"compute", "bogus"}, "bogus", "not expected");
  expect_bad_input({"frobnicate"}, "frobnicate", "not expected");
  expect_bad_input({}, "command", "rigctl --help");
}

// Readings computed independently with SciPy (tests/math/fixtures/independent_fixtures.py,
// section 5): six gravity poses, true misalignment (0.1, -0.2, 0.15) deg, no bias, no tilt.
const char* const kSixPoseCsv =
    "# six gravity poses\n"
    "pose_roll_deg,pose_pitch_deg,pose_heading_deg,measured_qw,measured_qx,measured_qy,measured_"
    "qz\n"
    "0,0,30,-0.966262344634965,0.001296561977737,-0.001458299303731,-0.257552467723993\n"
    "180,0,100,0.000773717245532,-0.641781919543882,-0.766884711046419,-0.001791388133639\n"
    "0,90,200,0.122269984811299,0.697308555492509,0.124523508401276,-0.695201211957109\n"
    "0,-90,250,0.405020190960466,-0.578039426659623,-0.405123555868332,-0.581123025375832\n"
    "90,0,310,0.641544922382147,0.641206751595692,-0.296616322615126,-0.298818960964771\n"
    "-90,0,10,-0.703986010046133,0.705057133322770,0.061376686266510,-0.059422544483941\n";

TEST(Rigctl, MultiPoseCsvRecoversTheScipyTruth) {
  const std::string path = write_file("rigctl_six.csv", kSixPoseCsv);
  const Outcome r = rigctl({"compute", "multi-pose", "--input", path, "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["method"], "multi-pose");
  EXPECT_NEAR(j["misalignment_deg"]["roll"].get<double>(), 0.1, 1e-6);
  EXPECT_NEAR(j["misalignment_deg"]["pitch"].get<double>(), -0.2, 1e-6);
  EXPECT_NEAR(j["misalignment_deg"]["yaw"].get<double>(), 0.15, 1e-6);
  EXPECT_GT(j["uncertainty_deg"]["yaw"].get<double>(), 0);
  const Outcome table = rigctl({"compute", "multi-pose", "--input", path});
  ASSERT_EQ(table.exit_code, 0) << table.err;
  EXPECT_NE(table.out.find("accel_bias_x_ug"), std::string::npos);
}

TEST(Rigctl, MultiPoseJsonWithUnobservableYaw) {
  const std::string path = write_file("rigctl_level.json", R"({"level_sigma_deg": 0.001,
    "poses": [{"pose_deg": [0, 0, 0], "measured_deg": [0.1, -0.05, 0]},
              {"pose_deg": [180, 0, 0], "measured_deg": [-179.9, 0.05, 0]},
              {"pose_deg": [0, 0, 90], "measured_deg": [0.1, -0.05, 90]},
              {"pose_deg": [180, 0, 270], "measured_deg": [-179.9, 0.05, 270]}]})");
  const Outcome r = rigctl({"compute", "multi-pose", "--input", path, "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_TRUE(j["misalignment_deg"]["yaw"].is_null());
  EXPECT_TRUE(j["uncertainty_deg"]["yaw"].is_null());
  EXPECT_FALSE(j["misalignment_deg"]["roll"].is_null());
  // With headings (sigma from the command line) yaw is observable.
  const Outcome h =
      rigctl({"compute", "multi-pose", "--input", path, "--json", "--heading-sigma-deg", "0.05"});
  ASSERT_EQ(h.exit_code, 0) << h.err;
  EXPECT_FALSE(nlohmann::json::parse(h.out)["misalignment_deg"]["yaw"].is_null());
}

TEST(Rigctl, MultiPoseBadInput) {
  const std::string bad_row = write_file(
      "rigctl_bad.csv",
      "pose_roll_deg,pose_pitch_deg,pose_heading_deg,measured_roll_deg,measured_pitch_deg,"
      "measured_heading_deg\n0,0,0,1,2\n");
  expect_bad_input({"compute", "multi-pose", "--input", bad_row}, "--input", "rigctl_bad.csv:2:");
  const std::string bad_json =
      write_file("rigctl_bad.json", R"({"poses": [{"pose_deg": [0, 0]}]})");
  expect_bad_input({"compute", "multi-pose", "--input", bad_json}, "--input", "poses[0].pose_deg");
  expect_bad_input({"compute", "multi-pose", "--input", bad_json + ".missing"}, "--input",
                   "no such file");
  const std::string one = write_file(
      "rigctl_one.json", R"({"poses": [{"pose_deg": [0, 0, 0], "measured_deg": [0, 0, 0]}]})");
  expect_bad_input({"compute", "multi-pose", "--input", one}, "--input", "at least 2 poses");
}

// ---- Every example of every --help works as written ----------------------------------------

// rigctl run in the source tree (examples name procedures/..., config/...), without a daemon.
Outcome rigctl_in_source(const std::vector<std::string>& args) {
  return run_rigctl(args, testing::TempDir() + "rigctl_src_" + std::to_string(getpid()), true);
}

std::vector<std::string> words(const std::string& s) {
  std::vector<std::string> out;
  std::istringstream in(s);
  for (std::string w; in >> w;)
    out.push_back(w);
  return out;
}

// The subcommands a --help lists (CLI11: a "SUBCOMMANDS:" heading, then "  name  summary").
std::vector<std::string> subcommands_of(const std::string& help) {
  std::vector<std::string> out;
  std::istringstream in(help);
  bool listing = false;
  for (std::string line; std::getline(in, line);) {
    std::string upper = line;
    for (auto& c : upper)
      c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    if (upper.rfind("SUBCOMMANDS:", 0) == 0) {
      listing = true;
      continue;
    }
    if (!listing) continue;
    if (line.empty() || line[0] != ' ') {
      listing = false;
      continue;
    }
    if (line.size() > 2 && line[2] == ' ') continue;  // a description's continuation line
    const auto w = words(line);
    if (!w.empty() && std::isalpha(static_cast<unsigned char>(w[0][0]))) out.push_back(w[0]);
  }
  return out;
}

// Each "rigctl ..." command of the examples: pipes, &&, redirections and comments removed.
std::vector<std::vector<std::string>> examples_of(const std::string& help) {
  std::vector<std::vector<std::string>> out;
  std::istringstream in(help);
  bool examples = false;
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("Example", 0) == 0) {
      examples = true;
      continue;
    }
    if (!examples || line.rfind("  ", 0) != 0) continue;
    if (auto hash = line.find(" #"); hash != std::string::npos) line.erase(hash);
    std::vector<std::string> segment;
    auto flush = [&] {
      if (!segment.empty() && segment[0] == "rigctl") out.push_back(segment);
      segment.clear();
    };
    const auto w = words(line);
    for (std::size_t i = 0; i < w.size(); ++i) {
      if (w[i] == "|" || w[i] == "&&") {
        flush();
        continue;
      }
      if (w[i] == ">") {  // a redirection: skip its target
        ++i;
        continue;
      }
      if (segment.empty() && w[i].find('=') != std::string::npos) continue;  // VAR=value
      segment.push_back(w[i]);
    }
    flush();
  }
  return out;
}

bool looks_like_session_id(const std::string& s) {
  static const std::regex id(R"(^[0-9]{8}T[0-9]{6}Z-[a-z0-9-]+-[0-9]+$)");
  return std::regex_match(s, id);
}

TEST(RigctlHelp, EveryExampleOfEveryHelpParsesNamesRealFilesAndValidates) {
  std::vector<std::vector<std::string>> commands{{}};
  std::size_t examples = 0;
  for (std::size_t k = 0; k < commands.size(); ++k) {
    auto args = commands[k];
    args.push_back("--help");
    const Outcome help = rigctl_in_source(args);
    ASSERT_EQ(help.exit_code, 0) << "rigctl " << ::testing::PrintToString(args) << help.err;
    for (const auto& sub : subcommands_of(help.out)) {
      auto next = commands[k];
      next.push_back(sub);
      commands.push_back(next);
    }
    for (const auto& example : examples_of(help.out)) {
      ++examples;
      std::string text;
      for (const auto& w : example)
        text += w + " ";
      SCOPED_TRACE(text);
      const std::vector<std::string> args_of(example.begin() + 1, example.end());
      for (const auto& a : args_of) {
        if (a.find('/') != std::string::npos && a[0] != '/' && a[0] != '.') {
          EXPECT_TRUE(std::filesystem::exists(std::string(RIG_SOURCE_DIR) + "/" + a))
              << a << " does not exist";
        }
        const std::string last = std::filesystem::path(a).filename().string();
        const bool dated = last.size() > 16 && last.find(',') == std::string::npos &&
                           std::all_of(last.begin(), last.begin() + 8, [](char c) {
                             return std::isdigit(static_cast<unsigned char>(c));
                           });
        if (dated) {
          EXPECT_TRUE(looks_like_session_id(last)) << a << " is not a session id's form";
        }
      }
      // Their session or database is an example of the form, not a file of the source tree.
      if (args_of.empty() || args_of[0] == "replay" || args_of[0] == "report" ||
          args_of[0] == "history")
        continue;
      // As written: an offline command succeeds; a daemon command gets as far as connecting.
      const Outcome r = rigctl_in_source(args_of);
      const bool offline = args_of[0] == "compute" || args_of[0] == "compensate" ||
                           args_of[0] == "plan" ||
                           (args_of[0] == "validate" &&
                            std::find(args_of.begin(), args_of.end(), "--daemon") == args_of.end());
      if (offline) {
        EXPECT_EQ(r.exit_code, 0) << r.err;
      } else {
        EXPECT_EQ(r.exit_code, 3) << r.err;
        EXPECT_NE(r.err.find("rigd is not running"), std::string::npos) << r.err;
      }
      // A run's file and --set values are those of a valid procedure.
      if (args_of[0] == "run") {
        std::vector<std::string> validate{"validate"};
        for (std::size_t i = 1; i < args_of.size(); ++i) {
          if (args_of[i] == "--no-wait" || args_of[i] == "--json") continue;
          validate.push_back(args_of[i]);
        }
        const Outcome v = rigctl_in_source(validate);
        EXPECT_EQ(v.exit_code, 0) << v.err;
      }
    }
  }
  EXPECT_GT(commands.size(), 20u);
  EXPECT_GT(examples, 30u);
}

TEST(RigctlPlan, FullCalibrationPrintsDurationAndSigmas) {
  const Outcome text = rigctl_in_source(
      {"plan", "procedures/full-calibration.yaml", "--config", "config/rig-sim.yaml"});
  ASSERT_EQ(text.exit_code, 0) << text.err;
  for (const char* words : {"Duration (predicted)", "total ", "Predicted 1-sigma", "multipose",
                            "What each pose contributes",
                            "m1 not computable without it (roll, pitch, yaw unobservable)"})
    EXPECT_NE(text.out.find(words), std::string::npos) << words << "\n" << text.out;
  const Outcome j = rigctl_in_source({"plan", "procedures/full-calibration.yaml", "--config",
                                      "config/rig-sim.yaml", "--order", "--json"});
  ASSERT_EQ(j.exit_code, 0) << j.err;
  const auto plan = nlohmann::json::parse(j.out);
  // rig-sim ran it in 72.8 s (docs/procedures.md, Planning).
  EXPECT_NEAR(plan["total_s"].get<double>(), 72.8, 7.28);
  EXPECT_GT(plan["sigma_deg"]["multipose"]["yaw"].get<double>(), 0);
  EXPECT_TRUE(plan["sigma_deg"]["m2"]["yaw"].is_null());
  EXPECT_EQ(plan["best"], "multipose");
  ASSERT_EQ(plan["order"].size(), 1u);
  EXPECT_GE(plan["order"][0]["saving_s"].get<double>(), 0);
}

TEST(RigctlPlan, AnInvalidProcedureGivesFileLineErrorsAndExit2) {
  const std::string file = testing::TempDir() + "rigctl_plan_bad.yaml";
  std::ofstream(file) << "name: bad\nmain:\n  - drives: {on: true}\n  - move: {pose: {roll: 0, "
                         "pitch: 120, heading: 0}}\n";
  const Outcome r = rigctl_in_source({"plan", file});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(file + ":4:"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("nothing was planned"), std::string::npos) << r.err;
  const Outcome set = rigctl_in_source({"plan", "procedures/full-calibration.yaml", "--set", "x"});
  EXPECT_EQ(set.exit_code, 2) << set.err;
}

TEST(Rigctl, ZeroIsNeverPrintedNegative) {
  for (const auto& args : std::vector<std::vector<std::string>>{
           {"compute", "standing-reversal", "--before-quat",
            "0.7071067811865476,0,0.7071067811865476,0", "--after-quat",
            "0,-0.7071067811865476,0,0.7071067811865476"},
           {"compute", "level-reversal", "--before", "-0.0000001,0,10", "--after",
            "0,0.0000001,190"},
           {"compensate", "--misalignment", "0,0,0", "--measured", "-0.0000001,0,0"}}) {
    const Outcome r = rigctl(args);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(r.out.find("-0.000000"), std::string::npos) << r.out;
  }
}

// Issue 12 item 2: the shipped procedures run on the lab example rig (20 deg/s, 10 deg/s^2),
// and a limit that still bites names the --set that fixes it.
TEST(Rigctl, ShippedProceduresValidateOnTheLabExampleRig) {
  const std::string src = RIG_SOURCE_DIR;
  for (const char* name :
       {"full-calibration", "method1-rate-table", "method2-level-reversal",
        "method3-standing-reversal", "method4-roll-reversal", "multi-pose", "verify-only"}) {
    const Outcome r = rigctl({"validate", src + "/procedures/" + name + ".yaml", "--config",
                              src + "/config/rig-lab.example.yaml"});
    EXPECT_EQ(r.exit_code, 0) << name << ": " << r.out << r.err;
  }
  const std::string fast = write_file(
      "rigctl_fast.yaml",
      "name: fast\nparameters:\n  speed_dps: {default: 60, type: number}\nsetup:\n"
      "  - drives: {on: true}\nmain:\n"
      "  - move: {pose: {roll: 180, pitch: 0, heading: 0}, speed_dps: \"${speed_dps}\"}\n");
  const Outcome r = rigctl({"validate", fast, "--config", src + "/config/rig-lab.example.yaml"});
  EXPECT_EQ(r.exit_code, 2) << r.out << r.err;
  EXPECT_NE(r.err.find("rigctl_fast.yaml:7: move: speed_dps 60 is outside (0, 20]"),
            std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("run with --set speed_dps=20"), std::string::npos) << r.err;
  const Outcome fixed = rigctl({"validate", fast, "--config", src + "/config/rig-lab.example.yaml",
                                "--set", "speed_dps=20"});
  EXPECT_EQ(fixed.exit_code, 0) << fixed.err;
}
