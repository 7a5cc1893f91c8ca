// Reading a session's files into its record (rig/session/session_record.hpp): the estimates of
// the sensors' own errors, read back value for value and refused with the file and key when
// hostile; a parameter's name split into sensor, kind and term.
#include <gtest/gtest.h>

#include <functional>
#include <nlohmann/json.hpp>

#include "rig/procedure/engine.hpp"
#include "rig/session/session_record.hpp"
#include "tests/session/session_fixtures.hpp"

namespace {

using nlohmann::json;
using rig::test::imu_estimates;
namespace rp = rig::procedure;

// result.json as something other than rigd may have left it: every wrong value ends in an error
// that names the file and the key, never in a throw or a record with made-up numbers.
TEST(RecordsImu, AHostileImuEstimateIsAnErrorNamingTheFileAndKey) {
  auto parse = [](const json& estimates) {
    json result = {{"outcome", "pass"}, {"imu_estimates", estimates}};
    return rig::records::parse_session("S", "/s/S", result.dump(), "", "", "");
  };
  auto error_of = [&](const json& estimates) {
    auto r = parse(estimates);
    return r.ok() ? std::string("(parsed)") : r.error().message();
  };
  json good = imu_estimates(1);
  ASSERT_TRUE(parse(good).ok()) << parse(good).error().message();
  auto with = [&](const std::function<void(json&)>& change) {
    json e = good;
    change(e);
    return error_of(e);
  };
  auto contains = [](const std::string& message, const std::string& part) {
    return message.find(part) != std::string::npos;
  };
  std::string m = error_of(json("many"));
  EXPECT_TRUE(contains(m, "result.json: imu_estimates: expected an array")) << m;
  m = with([](json& e) { e[0] = 42; });
  EXPECT_TRUE(contains(m, "result.json: imu_estimates[0]: expected an object")) << m;
  m = with([](json& e) { e[0]["parameters"]["accel_bias_x"]["sigma"] = "4.5"; });
  EXPECT_TRUE(contains(m,
                       "result.json: imu_estimates[0].parameters.accel_bias_x.sigma: expected "
                       "a number"))
      << m;
  m = with([](json& e) { e[0]["parameters"]["accel_bias_x"]["value"] = nullptr; });
  EXPECT_TRUE(contains(m, "imu_estimates[0].parameters.accel_bias_x.value: missing")) << m;
  m = with([](json& e) { e[0]["parameters"]["accel_bias_x"]["sigma"] = -1; });
  EXPECT_TRUE(contains(m, "imu_estimates[0].parameters.accel_bias_x.sigma")) << m;
  m = with([](json& e) { e[0]["parameters"]["accel_bias_x"]["pass"] = "yes"; });
  EXPECT_TRUE(contains(m, "imu_estimates[0].parameters.accel_bias_x.pass")) << m;
  m = with([](json& e) { e[1]["parameters"] = json::array({1, 2}); });
  EXPECT_TRUE(contains(m, "result.json: imu_estimates[1].parameters: expected an object")) << m;
  m = with([](json& e) { e[0]["parameters"]["Bad Name\n<x>"] = e[0]["parameters"]["accel_sf_y"]; });
  EXPECT_TRUE(contains(m,
                       "imu_estimates[0].parameters: key 'Bad Name\\n<x>' is not a "
                       "parameter name"))
      << m;
  m = with([](json& e) { e[0]["captures"] = 3; });
  EXPECT_TRUE(contains(m, "imu_estimates[0].captures: expected an array")) << m;
  m = with([](json& e) { e[0]["dof"] = 1.5; });
  EXPECT_TRUE(contains(m, "imu_estimates[0].dof")) << m;
  // Huge: refused by their count, linear in the text.
  m = error_of(json(std::vector<json>(65, good[1])));
  EXPECT_TRUE(contains(m, "result.json: imu_estimates: 65 estimates, more than 64")) << m;
  m = with([](json& e) {
    for (int i = 0; i < 1025; ++i)
      e[1]["parameters"]["gyro_p" + std::to_string(i)] = e[1]["parameters"]["gyro_asym_y"];
  });
  EXPECT_TRUE(contains(m, "imu_estimates[1].parameters: 1026 parameters, more than 1024")) << m;
  // Not JSON at all (NaN is no JSON number): the parser's error, naming the file.
  auto nan = rig::records::parse_session(
      "S", "/s/S",
      R"({"outcome": "pass", "imu_estimates": [{"parameters": {"accel_bias_x": )"
      R"({"value": NaN, "sigma": 1}}}]})",
      "", "", "");
  ASSERT_FALSE(nan.ok());
  EXPECT_TRUE(contains(nan.error().message(), "result.json: not JSON")) << nan.error().message();
  // Absent or null: no estimates.
  auto none = parse(nullptr);
  ASSERT_TRUE(none.ok()) << none.error().message();
  EXPECT_TRUE(none->imu_estimates.empty());
}

// What the engine writes (to_result_json) is what the records read: the writer and the reader
// of result.json's imu_estimates agree, every parameter the estimators name included.
TEST(RecordsImu, TheEnginesResultJsonReadsBackValueForValue) {
  rp::RunRecord record;
  record.outcome = rp::Outcome::pass;
  rp::ImuEstimateRecord e;
  e.name = "imu";
  e.model = "imu-multiposition";
  e.captures = {"p00", "p01", "p02", "p03", "p04", "p05"};
  auto parameter = [](std::string name, std::string unit, double value, double sigma,
                      std::optional<double> tolerance, bool pass, bool near_limit) {
    rp::ImuParameterRecord p;
    p.name = std::move(name);
    p.unit = std::move(unit);
    p.value = value;
    p.sigma = sigma;
    p.tolerance = tolerance;
    p.pass = pass;
    p.near_limit = near_limit;
    return p;
  };
  e.parameters = {parameter("accel_bias_x", "ug", 40.5, 2.5, 42.0, true, true),
                  parameter("gyro_bias_y", "deg/h", 0.0031, 0.0045, 0.0025, false, false),
                  parameter("table_middle_zero", "deg", 0.0012, 0.0004, std::nullopt, true, false),
                  parameter("gyro_box_zy", "urad", -12.5, 1.25, std::nullopt, true, false)};
  e.chi2 = 30.5;
  e.dof = 40;
  e.sigma0 = 0.87;
  e.worst_residual = "p03 specific_force y";
  e.worst_residual_sigma = 0.3;
  e.pass = false;
  record.imu_estimates = {e};
  auto rec =
      rig::records::parse_session("S", "/s/S", rp::to_result_json(record).dump(), "", "", "");
  ASSERT_TRUE(rec.ok()) << rec.error().message();
  ASSERT_EQ(rec->imu_estimates.size(), 1u);
  const auto& got = rec->imu_estimates[0];
  EXPECT_EQ(got.name, "imu");
  EXPECT_EQ(got.captures, 6);
  EXPECT_EQ(got.chi2, 30.5);
  EXPECT_EQ(got.dof, 40);
  EXPECT_EQ(got.sigma0, 0.87);
  EXPECT_EQ(got.worst_residual, "p03 specific_force y");
  EXPECT_EQ(got.max_residual_sigma, 5.0);
  EXPECT_EQ(got.pass, false);
  ASSERT_EQ(got.parameters.size(), 4u);  // by name
  const auto& bias = got.parameters[0];
  EXPECT_EQ(bias.parameter, "accel_bias_x");
  EXPECT_EQ(bias.value, 40.5);
  EXPECT_EQ(bias.sigma, 2.5);
  EXPECT_EQ(bias.expanded, 5.0);
  EXPECT_EQ(bias.tolerance, 42.0);
  EXPECT_EQ(bias.pass, true);
  EXPECT_TRUE(bias.near_limit);
  EXPECT_EQ(got.parameters[1].parameter, "gyro_bias_y");
  EXPECT_EQ(got.parameters[1].pass, false);
  EXPECT_EQ(got.parameters[2].kind, "housing_misalignment");
  EXPECT_EQ(got.parameters[2].term, "zy");
  EXPECT_EQ(got.parameters[3].sensor, "");
  EXPECT_FALSE(got.parameters[3].pass.has_value());  // no tolerance: not judged
}

TEST(RecordsImu, AParameterNameSplitsIntoSensorKindAndTerm) {
  auto split = [](std::string_view name) {
    auto s = rig::records::split_imu_parameter(name);
    return s.sensor + "|" + s.kind + "|" + s.term;
  };
  EXPECT_EQ(split("accel_bias_x"), "accel|bias|x");
  EXPECT_EQ(split("accel_sf_z"), "accel|scale_factor|z");
  EXPECT_EQ(split("accel_nonorth_yx"), "accel|nonorthogonality|yx");
  EXPECT_EQ(split("gyro_bias_y"), "gyro|bias|y");
  EXPECT_EQ(split("gyro_sf_x"), "gyro|scale_factor|x");
  EXPECT_EQ(split("gyro_asym_z"), "gyro|scale_factor_asymmetry|z");
  EXPECT_EQ(split("gyro_box_xz"), "gyro|housing_misalignment|xz");
  EXPECT_EQ(split("gyro_misalignment_zy"), "gyro|misalignment|zy");
  EXPECT_EQ(split("gyro_bias_oz_down_x"), "gyro|bias_oz_down|x");
  EXPECT_EQ(split("misalignment_roll"), "|misalignment|roll");
  EXPECT_EQ(split("base_tilt_north"), "|base_tilt|north");
  EXPECT_EQ(split("table_middle_zero"), "|table_middle_zero|");
  EXPECT_EQ(split("gyro_g_sensitivity_xz"), "gyro|g_sensitivity|xz");  // a kind not known here
  EXPECT_EQ(split("gyro_x"), "gyro|x|");  // no kind left: the name is the kind
  EXPECT_EQ(split("x"), "|x|");
}

// The one reader beside the writer: a run record written by to_result_json reads back field for
// field through from_result_json (the INS, the outcome, the uploads' sets and CRCs, the checks).
TEST(FromResultJson, TheWritersResultJsonReadsBackFieldForField) {
  rp::RunRecord record;
  record.procedure = "full-calibration";
  record.outcome = rp::Outcome::pass;
  record.reason = "all checks passed";
  record.ins =
      rig::ins::Identity{.vendor_id = 0x1234, .product_code = 7, .revision = 3, .serial = 12345};
  rp::UploadRecord u;
  u.from = "m1";
  u.written = {.roll_deg = 0.1, .pitch_deg = -0.05, .yaw_deg = 0.2, .enabled = true};
  u.active = u.written;
  u.previous_active = rig::ins::ParameterSet{};
  u.stored_crc = 0xdeadbeef;
  u.expected_crc = 0xdeadbeef;
  u.stored = true;
  u.pass = true;
  record.uploads.push_back(u);
  rp::VerifyRecord v;
  v.name = "v0";
  v.capture = "v0";
  v.residual_deg = {0.001, -0.002, 0.003};
  v.tolerance_deg = {0.01, 0.01, 0.05};
  v.pass = true;
  record.verifies.push_back(v);
  auto r = rig::records::from_result_json(rp::to_result_json(record), "S/result.json");
  ASSERT_TRUE(r.ok()) << r.error().message();
  EXPECT_EQ(r->procedure, "full-calibration");
  EXPECT_EQ(r->outcome, "pass");
  EXPECT_EQ(r->reason, "all checks passed");
  EXPECT_EQ(r->ins_serial, 12345);
  EXPECT_EQ(r->ins_vendor, 0x1234);
  EXPECT_EQ(r->ins_product, 7);
  EXPECT_EQ(r->ins_revision, 3);
  ASSERT_EQ(r->uploads.size(), 1u);
  EXPECT_EQ(r->uploads[0].from, "m1");
  EXPECT_EQ(r->uploads[0].crc, 0xdeadbeefLL);
  EXPECT_EQ(r->uploads[0].expected_crc, 0xdeadbeefLL);
  EXPECT_TRUE(r->uploads[0].stored);
  ASSERT_NE(r->as_left(), nullptr);
  EXPECT_DOUBLE_EQ(*r->as_left()->deg.yaw, 0.2);
  ASSERT_NE(r->as_found(), nullptr);
  EXPECT_DOUBLE_EQ(*r->as_found()->deg.roll, 0.0);
  ASSERT_EQ(r->verifications.size(), 1u);
  EXPECT_DOUBLE_EQ(*r->verifications[0].residual_deg.yaw, 0.003);
  EXPECT_TRUE(r->session_id.empty());  // not result.json's to say
}

// Older sessions' forms: a CRC as an integer; keys it does not know are ignored.
TEST(FromResultJson, OlderFormsAndUnknownKeysStillRead) {
  json doc = {{"outcome", "pass"},
              {"a_key_of_tomorrow", {{"nested", json::array({1, 2})}}},
              {"uploads", json::array({{{"crc", 3735928559LL}, {"expected_crc", "0xdeadbeef"}}})}};
  auto r = rig::records::from_result_json(doc, "result.json");
  ASSERT_TRUE(r.ok()) << r.error().message();
  EXPECT_EQ(r->uploads.at(0).crc, 0xdeadbeefLL);
  EXPECT_EQ(r->uploads.at(0).expected_crc, 0xdeadbeefLL);
}

// A hostile result.json ends in an error naming the file and the key, never in a throw.
TEST(FromResultJson, AHostileResultJsonIsAnErrorNamingTheFileAndKey) {
  auto error_of = [](const json& doc) {
    auto r = rig::records::from_result_json(doc, "S/result.json");
    return r.ok() ? std::string("(parsed)") : r.error().message();
  };
  auto has = [](const std::string& m, const std::string& part) {
    return m.find(part) != std::string::npos;
  };
  std::string m = error_of(json::array());
  EXPECT_TRUE(has(m, "S/result.json")) << m;
  m = error_of(json::object());
  EXPECT_TRUE(has(m, "S/result.json") && has(m, "outcome")) << m;
  m = error_of({{"outcome", 7}});
  EXPECT_TRUE(has(m, "outcome")) << m;
  m = error_of({{"outcome", "pass"}, {"ins", {{"serial", 1e300}}}});
  EXPECT_TRUE(has(m, "ins.serial")) << m;
  m = error_of({{"outcome", "pass"}, {"ins", {{"serial", -1}}}});
  EXPECT_TRUE(has(m, "ins.serial")) << m;
  m = error_of({{"outcome", "pass"}, {"uploads", {{"from", "m1"}}}});
  EXPECT_TRUE(has(m, "uploads")) << m;
  m = error_of({{"outcome", "pass"}, {"uploads", json::array({{{"crc", "0xZZ"}}})}});
  EXPECT_TRUE(has(m, "uploads[0].crc")) << m;
  m = error_of({{"outcome", "pass"}, {"methods", {{"m1", {{"misalignment_deg", "big"}}}}}});
  EXPECT_TRUE(has(m, "methods.m1.misalignment_deg")) << m;
  json deep = json::object();
  for (int i = 0; i < 200; ++i)
    deep = json{{"verify", deep}};
  m = error_of({{"outcome", "pass"}, {"verify", {{"checks", deep}}}});
  EXPECT_TRUE(has(m, "verify.checks")) << m;
}

}  // namespace
