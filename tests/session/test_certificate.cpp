// The certificate's parts that need no rig: the uncertainty budget, the page built from a
// session's files (hostile ones included), the drift page of a unit's records, the DBC for
// another node id.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "rig/math/attitude.hpp"
#include "rig/procedure/budget.hpp"
#include "rig/procedure/engine.hpp"
#include "rig/session/certificate.hpp"
#include "rig/session/embedded_files.hpp"

namespace {

namespace fs = std::filesystem;
namespace rp = rig::procedure;
using json = nlohmann::json;

rp::CaptureResult capture(const std::string& name, const rig::math::Euler& pose,
                          const rig::math::Euler& measured) {
  rp::CaptureResult c;
  c.name = name;
  c.pose = rig::math::dcm_from_euler(pose);
  c.mean = rig::math::quaternion_from_euler(measured);
  c.samples = 300;
  return c;
}

TEST(UncertaintyBudget, SharesAddInQuadratureToTheMethodsUncertainty) {
  auto loaded = rp::parse_procedure(R"(name: b
main:
  - capture: {name: h0, duration_s: 1}
  - capture: {name: h180, duration_s: 1}
  - capture: {name: roll180, duration_s: 1}
  - compute: {method: rate-table, name: m1, capture: roll180}
  - compute: {method: level-reversal, name: m2, before: h0, after: h180}
)",
                                    "b.yaml", {});
  ASSERT_TRUE(loaded.ok()) << rp::to_string(loaded.diagnostics);
  std::map<std::string, rp::CaptureResult> captures = {
      {"h0", capture("h0", {0, 0, 0}, {-0.12, 0.05, 359.8})},
      {"h180", capture("h180", {0, 0, 180}, {-0.11, 0.04, 179.8})},
      {"roll180", capture("roll180", {180, 0, 0}, {179.88, 0.05, 359.8})}};
  rp::RunOptions options;
  options.sensor.table_pose_sigma_deg = 0.003;
  auto budget = rp::uncertainty_budget(loaded.procedure, captures, options);
  ASSERT_TRUE(budget.ok()) << budget.error().message();
  EXPECT_EQ((*budget)["k"], 2);
  const json& m = (*budget)["methods"];
  for (const char* name : {"m1", "m2"})
    for (auto axis = m[name].begin(); axis != m[name].end(); ++axis) {
      const json& e = axis.value();
      const double rss = std::sqrt(
          std::pow(e["accel_bias"].get<double>(), 2) + std::pow(e["gyro_bias"].get<double>(), 2) +
          std::pow(e["noise"].get<double>(), 2) + std::pow(e["table_pose"].get<double>(), 2) +
          std::pow(e["second_order"].get<double>(), 2));
      EXPECT_NEAR(rss, e["combined"].get<double>(), 1e-12) << name << " " << axis.key();
      EXPECT_DOUBLE_EQ(e["expanded"].get<double>(), 2 * e["combined"].get<double>());
    }
  // Method 1 trusts the table's pose 1:1; the level reversal cancels the survey but not the
  // fixture, which turns with the housing.
  EXPECT_NEAR(m["m1"]["roll"]["table_pose"].get<double>(), 0.003, 1e-12);
  EXPECT_NEAR(m["m2"]["roll"]["table_pose"].get<double>(), 0.003, 1e-12);
  // The level reversal cannot see yaw: its roll carries pitch * yaw, with yaw inside the 1 deg
  // limit (uniform: 1/sqrt(3)); the pitch of 0.045 deg gives 0.045 * pi/180 / sqrt(3) deg.
  EXPECT_NEAR(m["m2"]["roll"]["second_order"].get<double>(),
              0.045 * 3.14159265358979 / 180 / std::sqrt(3.0), 2e-6);
  EXPECT_EQ(m["m1"]["roll"]["second_order"].get<double>(), 0.0);
  EXPECT_GT(m["m1"]["yaw"]["gyro_bias"].get<double>(), 0.04);  // 0.01 deg/h at 35 deg latitude
  EXPECT_FALSE(m["m2"].contains("yaw"));                       // not observed by method 2
}

// The page's data block, as the script reads it.
json CertificatePageData(const std::string& html) {
  const std::string open = "<script type=\"application/json\" id=\"rig-data\">";
  const auto from = html.find(open) + open.size();
  return json::parse(html.substr(from, html.find("</script>", from) - from));
}

class CertificatePage : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("rig-cert-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_ / "captures");
  }
  void TearDown() override { fs::remove_all(dir_); }
  void write(const fs::path& rel, const std::string& text) { std::ofstream(dir_ / rel) << text; }
  static json data(const std::string& html) { return CertificatePageData(html); }
  fs::path dir_;
};

TEST_F(CertificatePage, ShowsWhatTheSessionHoldsAndNotRecordedForTheRest) {
  write("result.json", json{{"session", "S1"},
                            {"procedure", "p"},
                            {"ins", {{"serial", 12345}, {"vendor_id", 1322}}},
                            {"captures",
                             {{{"name", "c1"},
                               {"mean_deg", {{"roll", 0.1}, {"pitch", 0.2}, {"heading", 359.9}}},
                               {"std_deg", {{"roll", 0.001}, {"pitch", 0.001}, {"yaw", 0.002}}},
                               {"samples", 3}}}}}
                           .dump());
  write("captures/c1.csv",
        "time,counter,status,qw,qx,qy,qz,roll_deg,pitch_deg,heading_deg\n"
        "100.00,1,1,1,0,0,0,0.1,0.2,359.95\n"
        "100.01,2,1,1,0,0,0,0.1,0.2,0.05\n"
        "garbage line\n"
        "100.02,3,1,1,0,0,0,0.1,0.2,359.9\n");
  auto html = rig::daemon::certificate_html(dir_);
  ASSERT_TRUE(html.ok()) << html.error().message();
  EXPECT_NE(html->find("CAL-S1"), std::string::npos);
  EXPECT_NE(html->find("12345"), std::string::npos);
  EXPECT_NE(html->find("0x0000052A (1322)"), std::string::npos);
  EXPECT_NE(html->find("<th>Rig id</th><td><span class=\"nr\">not recorded"), std::string::npos);
  EXPECT_NE(html->find("<th>Operator</th><td><span class=\"nr\">not recorded"), std::string::npos);
  EXPECT_NE(html->find("1 unreadable line(s)"), std::string::npos);
  EXPECT_NE(html->find("Decision rule: simple acceptance"), std::string::npos);
  for (const char* fetch : {"<script src", "<link rel=\"stylesheet", "href=\"http", "url(http",
                            "@import"})  // nothing to fetch: everything is inline
    EXPECT_EQ(html->find(fetch), std::string::npos) << fetch;
  const json d = data(*html);
  ASSERT_EQ(d["captures"].size(), 1u);
  EXPECT_EQ(d["captures"][0]["t"].size(), 3u);
  // Heading unwrapped about the mean: 0.05 is plotted as 360.05, next to 359.95.
  EXPECT_NEAR(d["captures"][0]["heading"][1].get<double>(), 360.05, 1e-9);
}

TEST_F(CertificatePage, HostileTextIsEscapedAndHostileNamesReadNothing) {
  write("result.json", json{{"procedure", "<img src=x onerror=alert(1)>"},
                            {"operator", {{"user", "</script><script>alert(2)</script>"}}},
                            {"captures", {{{"name", "../../etc/passwd"}}, {{"name", "</script>"}}}},
                            {"methods", {{"<b>m</b>", {{"misalignment_deg", {{"roll", "x"}}}}}}},
                            {"verify", {{"checks", "not a list"}}},
                            {"uploads", {42}}}
                           .dump());
  auto html = rig::daemon::certificate_html(dir_);
  ASSERT_TRUE(html.ok()) << html.error().message();
  EXPECT_EQ(html->find("<img src=x"), std::string::npos);
  EXPECT_EQ(html->find("<script>alert"), std::string::npos);
  EXPECT_NE(html->find("&lt;img src=x"), std::string::npos);
  const json d = data(*html);  // "</script>" inside the data is written \u003c/script>
  EXPECT_EQ(d["captures"][1]["name"], "</script>");
  EXPECT_TRUE(d["captures"][0]["t"].empty());
}

TEST_F(CertificatePage, ADamagedOrMissingRunRecordIsAnErrorThatSaysSo) {
  auto missing = rig::daemon::certificate_html(dir_);
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.error().message().find("result.json"), std::string::npos);
  write("result.json", "[1, 2]");
  auto array = rig::daemon::certificate_html(dir_);
  ASSERT_FALSE(array.ok());
  EXPECT_NE(array.error().message().find("not a JSON object"), std::string::npos);
  write("result.json", "{\"a\": 1e999}");
  EXPECT_FALSE(rig::daemon::certificate_html(dir_).ok());
}

// One answered prompt as the engine records it in result.json (rig/procedure/record.cpp).
json answered_prompt(const std::string& step, const std::string& answer, const std::string& note) {
  return {{"step", step},
          {"name", "turn-180"},
          {"text", "Turn the INS 180 deg on the plate & confirm"},
          {"picture", nullptr},
          {"prompt_id", "p-" + step},
          {"answer", answer},
          {"note", note},
          {"by", "uid 1000 pid 4242"},
          {"via", "unix"},
          {"opened", "2026-03-01T10:00:00.000Z"},
          {"answered", "2026-03-01T10:01:30.000Z"}};
}

TEST_F(CertificatePage, ShowsEveryOperatorAnswerWithItsNoteEscaped) {
  write("result.json",
        json{{"session", "S2"},
             {"prompts",
              {answered_prompt("main/3", "confirm", "<script>alert(1)</script> & turned"),
               answered_prompt("main/7", "abort", "stop cracked")}}}
            .dump());
  auto html = rig::daemon::certificate_html(dir_);
  ASSERT_TRUE(html.ok()) << html.error().message();
  EXPECT_NE(html->find("<section class=\"sheet\" id=\"operator-answers\">"), std::string::npos);
  EXPECT_NE(html->find("<tr><td>main/3 turn-180</td><td>Turn the INS 180 deg on the plate &amp; "
                       "confirm</td><td><span class=\"pass\">confirmed</span></td><td>&lt;script"
                       "&gt;alert(1)&lt;/script&gt; &amp; turned</td><td>uid 1000 pid 4242 (unix)"
                       "</td><td>2026-03-01T10:01:30.000Z</td></tr>"),
            std::string::npos);
  EXPECT_NE(html->find("<tr><td>main/7 turn-180</td>"), std::string::npos);
  EXPECT_NE(html->find("<span class=\"fail\">aborted</span></td><td>stop cracked</td>"),
            std::string::npos);
  EXPECT_EQ(html->find("<script>alert"), std::string::npos);
}

TEST_F(CertificatePage, ASessionWithoutPromptsHasNoOperatorAnswers) {
  const json plain = {{"session", "S3"}, {"procedure", "p"}};
  json with_null = plain, with_none = plain;
  with_null["prompts"] = nullptr;
  with_none["prompts"] = json::array();
  for (const json& result : {plain, with_null, with_none}) {
    write("result.json", result.dump());
    auto html = rig::daemon::certificate_html(dir_);
    ASSERT_TRUE(html.ok()) << html.error().message();
    EXPECT_EQ(html->find("operator-answers"), std::string::npos) << result.dump();
    EXPECT_EQ(html->find("Operator answers"), std::string::npos) << result.dump();
  }
}

TEST_F(CertificatePage, ShowsTheSensorsErrorsWithTheirDecisions) {
  // The record as the engine writes it (to_result_json): one judged parameter within U of its
  // limit, one failing, one reported only, and a residual.
  rp::RunRecord record;
  rp::ImuEstimateRecord e;
  e.name = "imu";
  e.model = "imu-multiposition";
  e.parameters = {{.name = "accel_bias_x",
                   .unit = "ug",
                   .value = 40.5,
                   .sigma = 2.5,
                   .tolerance = 42.0,
                   .pass = true,
                   .near_limit = true,
                   .budget = {}},
                  {.name = "gyro_bias_y",
                   .unit = "deg/h",
                   .value = 0.0031,
                   .sigma = 0.0045,
                   .tolerance = 0.0025,
                   .pass = false,
                   .near_limit = false,
                   .budget = {}},
                  {.name = "misalignment_roll",
                   .unit = "deg",
                   .value = 0.12,
                   .sigma = 0.001,
                   .tolerance = std::nullopt,
                   .pass = true,
                   .near_limit = false,
                   .budget = {}}};
  rig::math::ImuResidual r;
  r.observation = "z_up_h120";
  r.quantity = "specific_force";
  r.unit = "ug";
  r.value = {1.5, -2.25, 0.5};
  r.normalised = {0.2, -0.3, 0.07};
  e.residuals = {r};
  e.chi2 = 30.5;
  e.dof = 40;
  e.sigma0 = 0.87;
  e.worst_residual = "z_up_h120 specific_force y";
  e.worst_residual_sigma = 0.3;
  e.pass = false;
  record.imu_estimates = {e};
  write("result.json", rp::to_result_json(record).dump());
  auto html = rig::daemon::certificate_html(dir_);
  ASSERT_TRUE(html.ok()) << html.error().message();
  EXPECT_NE(html->find("<section class=\"sheet\" id=\"imu-estimates\">"), std::string::npos);
  EXPECT_NE(html->find("<h3>imu (imu-multiposition): <span class=\"fail\">fail</span></h3>"),
            std::string::npos);
  EXPECT_NE(
      html->find("<tr><td>accel_bias_x</td><td>ug</td><td class=\"n\">40.5</td><td "
                 "class=\"n\">2.5</td><td class=\"n\">5</td><td class=\"n\">42</td><td><span "
                 "class=\"pass\">pass</span> (within U of the limit)</td><td>&mdash;</td></tr>"),
      std::string::npos)
      << *html;
  EXPECT_NE(html->find("<td>gyro_bias_y</td>"), std::string::npos);
  EXPECT_NE(html->find("<span class=\"fail\">fail</span></td><td>&mdash;</td></tr>"),
            std::string::npos);
  EXPECT_NE(html->find("<td>misalignment_roll</td><td>deg</td><td class=\"n\">0.12</td><td "
                       "class=\"n\">0.001</td><td class=\"n\">0.002</td><td class=\"n\">&mdash;"),
            std::string::npos);
  EXPECT_NE(html->find("reported, not judged"), std::string::npos);
  EXPECT_NE(html->find("<tr><td>z_up_h120</td><td>specific_force (ug)</td><td class=\"n\">1.5 "
                       "(0.2)</td>"),
            std::string::npos);
  EXPECT_NE(html->find("chi-square 30.5 on 40 degrees of freedom"), std::string::npos);

  // A run without them has no such sheet.
  write("result.json", rp::to_result_json(rp::RunRecord{}).dump());
  html = rig::daemon::certificate_html(dir_);
  ASSERT_TRUE(html.ok());
  EXPECT_EQ(html->find("imu-estimates"), std::string::npos);
}

TEST_F(CertificatePage, DamagedPromptsDoNotCrashAndSaySo) {
  write("result.json", json{{"prompts", "not a list"}}.dump());
  auto not_a_list = rig::daemon::certificate_html(dir_);
  ASSERT_TRUE(not_a_list.ok()) << not_a_list.error().message();
  EXPECT_NE(not_a_list->find("result.json: prompts: expected an array, got string &quot;not a "
                             "list&quot; (this answer is not shown)"),
            std::string::npos);

  json no_answer = answered_prompt("main/5", "confirm", "");
  no_answer.erase("answer");
  json wrong_note = answered_prompt("main/6", "confirm", "");
  wrong_note["note"] = 5;
  write("result.json", json{{"prompts",
                             {42, no_answer, wrong_note, answered_prompt("main/8", "maybe", ""),
                              answered_prompt("main/9", "confirm", "")}}}
                           .dump());
  auto html = rig::daemon::certificate_html(dir_);
  ASSERT_TRUE(html.ok()) << html.error().message();
  for (const char* said :
       {"result.json: prompts[0]: expected an object, got number 42",
        "result.json: prompts[1].answer: missing: give a string",
        "result.json: prompts[2].note: expected a string, got number 5",
        "result.json: prompts[3].answer: must be one of confirm, abort, got &quot;maybe&quot;"})
    EXPECT_NE(html->find(std::string(said) + " (this answer is not shown)"), std::string::npos)
        << said;
  // The readable entry is still shown, an empty note as a dash.
  EXPECT_NE(html->find("<tr><td>main/9 turn-180</td>"), std::string::npos);
  EXPECT_NE(html->find("confirmed</span></td><td>&mdash;</td>"), std::string::npos);
}

// A unit's record as the results database gives it back: its result (1 sigma u) and the set it
// left in the INS.
rig::records::SessionRecord calibration(const std::string& id, const std::string& started,
                                        double roll, double pitch, double u, bool left = true) {
  rig::records::SessionRecord r;
  r.session_id = id;
  r.started = started;
  r.outcome = "pass";
  r.ins_serial = 777;
  r.rig.id = "rig-7";
  r.misalignment_deg = {roll, pitch, std::nullopt};  // yaw not observed
  r.uncertainty_deg = {u, u, std::nullopt};
  if (left) {
    rig::records::UploadResult up;
    up.after = rig::records::ParameterSet{{roll, pitch, 0.0}, true};
    r.uploads.push_back(up);
  }
  return r;
}

TEST(DriftPage, HoldsEachCalibrationPerAxisWithItsUncertaintyBoundAndFlag) {
  // Newest first, as history() returns them; the third moved 0.05 deg in roll.
  std::vector<rig::records::SessionRecord> rows = {
      calibration("S3", "2026-03-01T10:00:00.000Z", 0.251, 0.099, 0.002),
      calibration("S2", "2026-02-01T10:00:00.000Z", 0.201, 0.099, 0.002),
      calibration("S1", "2026-01-01T10:00:00.000Z", 0.2, 0.1, 0.002)};
  rig::records::SessionRecord interrupted;
  interrupted.session_id = "S4";
  interrupted.started = "2026-03-05T10:00:00.000Z";
  interrupted.outcome = "interrupted";
  rows.push_back(interrupted);
  const auto page = rig::daemon::drift_html(777, rows, "sqlite /tmp/r.sqlite");
  ASSERT_TRUE(page.ok()) << page.error().message();
  const std::string& html = *page;
  EXPECT_NE(html.find("Drift of INS serial 777"), std::string::npos);
  EXPECT_NE(html.find("1 of 2 calibrations"), std::string::npos);
  EXPECT_NE(html.find("sqlite /tmp/r.sqlite"), std::string::npos);
  for (const char* host :
       {"id=\"drift-plot-roll\"", "id=\"drift-plot-pitch\"", "id=\"drift-plot-yaw\""})
    EXPECT_NE(html.find(host), std::string::npos) << host;
  for (const char* fetch :
       {"<script src", "<link rel=\"stylesheet", "href=\"http", "url(http", "@import"})
    EXPECT_EQ(html.find(fetch), std::string::npos) << fetch;
  // The same page and script as the certificate: the libraries are inline.
  EXPECT_NE(html.find("@observablehq/plot 0.6.19"), std::string::npos);

  const json d = CertificatePageData(html);
  ASSERT_TRUE(d["drift"].is_array());
  auto of = [&](const char* axis) {
    std::vector<json> out;
    for (const auto& r : d["drift"])
      if (r["axis"] == axis) out.push_back(r);
    return out;
  };
  // One point per record per axis with a value, oldest first; the interrupted one has none.
  const auto roll = of("roll"), pitch = of("pitch"), yaw = of("yaw");
  ASSERT_EQ(roll.size(), 3u);
  ASSERT_EQ(pitch.size(), 3u);
  ASSERT_EQ(yaw.size(), 3u);  // the as-left yaw only
  EXPECT_EQ(roll[0]["session"], "S1");
  EXPECT_EQ(roll[2]["session"], "S3");
  EXPECT_TRUE(yaw[0]["found"].is_null());
  EXPECT_EQ(yaw[0]["left"], 0.0);
  EXPECT_DOUBLE_EQ(roll[2]["found"].get<double>(), 0.251);
  EXPECT_NEAR(roll[2]["lo"].get<double>(), 0.251 - 0.004, 1e-12);  // U = 2 u
  EXPECT_NEAR(roll[2]["hi"].get<double>(), 0.251 + 0.004, 1e-12);
  EXPECT_DOUBLE_EQ(roll[2]["left"].get<double>(), 0.251);
  // The bound about the previous as-left: 2 sqrt(u^2 + u^2).
  const double bound = 2 * std::sqrt(2.0) * 0.002;
  EXPECT_TRUE(roll[0]["blo"].is_null());  // nothing before the first
  EXPECT_NEAR(roll[2]["blo"].get<double>(), 0.201 - bound, 1e-12);
  EXPECT_NEAR(roll[2]["bhi"].get<double>(), 0.201 + bound, 1e-12);
  EXPECT_EQ(roll[2]["flagged"], true);
  EXPECT_EQ(roll[1]["flagged"], false);
  EXPECT_EQ(pitch[2]["flagged"], false);
  EXPECT_NEAR(pitch[1]["blo"].get<double>(), 0.1 - bound, 1e-12);
  // Records without estimates of the sensors' errors: no such sheet, no such plot data.
  EXPECT_EQ(html.find("id=\"imu-history\""), std::string::npos);
  EXPECT_EQ(html.find("id=\"imu-plots\""), std::string::npos);
  EXPECT_FALSE(d.contains("imu")) << d.dump();
}

// An estimate of the sensors' own errors as the results database gives it back.
rig::records::ImuParameter imu_parameter(const std::string& name, double value, double sigma,
                                         const std::string& unit, std::optional<double> tolerance) {
  rig::records::ImuParameter p;
  p.parameter = name;
  auto split = rig::records::split_imu_parameter(name);
  p.sensor = split.sensor;
  p.kind = split.kind;
  p.term = split.term;
  p.value = value;
  p.sigma = sigma;
  p.expanded = 2 * sigma;
  p.unit = unit;
  p.tolerance = tolerance;
  if (tolerance) p.pass = std::abs(value) <= *tolerance;
  return p;
}

TEST(DriftPage, ShowsTheSensorsOwnErrorsPerParameterOverTime) {
  auto with_imu = [](rig::records::SessionRecord r, double bias_ug, double sf_ppm) {
    rig::records::ImuEstimate e;
    e.name = "imu";
    e.model = "imu-multiposition";
    e.parameters = {imu_parameter("accel_bias_x", bias_ug, 4.5, "ug", 300.0),
                    imu_parameter("accel_sf_y", sf_ppm, 6.0, "ppm", 100.0),
                    imu_parameter("misalignment_roll", 0.25, 0.001, "deg", std::nullopt)};
    r.imu_estimates.push_back(e);
    return r;
  };
  std::vector<rig::records::SessionRecord> rows = {
      with_imu(calibration("S2", "2026-02-01T10:00:00.000Z", 0.2, 0.1, 0.002), 160.5, -130.25),
      calibration("S0", "2025-12-01T10:00:00.000Z", 0.2, 0.1, 0.002),  // before the IMU runs
      with_imu(calibration("S1", "2026-01-01T10:00:00.000Z", 0.2, 0.1, 0.002), 152.125, -20)};
  const auto page = rig::daemon::drift_html(777, rows, "sqlite /tmp/r.sqlite");
  ASSERT_TRUE(page.ok()) << page.error().message();
  const std::string& html = *page;
  EXPECT_NE(html.find("id=\"imu-history\""), std::string::npos);
  EXPECT_NE(html.find("<div id=\"imu-plots\""), std::string::npos);
  EXPECT_NE(html.find("3 parameters estimated"), std::string::npos);
  // By parameter, each oldest first; the name once per parameter; the decision of each.
  const auto bias_at = html.find("<td class=\"mono\">accel_bias_x</td>");
  const auto sf_at = html.find("<td class=\"mono\">accel_sf_y</td>");
  ASSERT_NE(bias_at, std::string::npos);
  ASSERT_NE(sf_at, std::string::npos);
  EXPECT_LT(bias_at, sf_at);
  EXPECT_LT(html.find("152.125", bias_at), html.find("160.5", bias_at));
  EXPECT_LT(html.find("160.5", bias_at), sf_at);
  EXPECT_NE(html.find("<span class=\"fail\">fail</span>", sf_at), std::string::npos);  // -130 ppm
  EXPECT_NE(html.find("reported, not judged"), std::string::npos);  // no tolerance
  EXPECT_EQ(html.find("<td class=\"mono\">accel_bias_x</td>", bias_at + 1), std::string::npos);

  const json d = CertificatePageData(html);
  ASSERT_TRUE(d["imu"].is_array()) << d.dump();
  ASSERT_EQ(d["imu"].size(), 6u);  // 3 parameters x 2 sessions; S0 has none
  const json& first = d["imu"][0];
  EXPECT_EQ(first["parameter"], "accel_bias_x");
  EXPECT_EQ(first["session"], "S1");
  EXPECT_EQ(first["estimate"], "imu");
  EXPECT_EQ(first["unit"], "ug");
  EXPECT_DOUBLE_EQ(first["value"].get<double>(), 152.125);
  EXPECT_DOUBLE_EQ(first["lo"].get<double>(), 152.125 - 9);  // U = 2 sigma
  EXPECT_DOUBLE_EQ(first["hi"].get<double>(), 152.125 + 9);
  EXPECT_EQ(first["pass"], true);
  EXPECT_EQ(d["imu"][3]["parameter"], "accel_sf_y");
  EXPECT_EQ(d["imu"][3]["pass"], false);
  EXPECT_TRUE(d["imu"][5]["pass"].is_null());  // not judged
  EXPECT_TRUE(d["imu"][5]["tolerance"].is_null());
  // The misalignment sheet is the same as without the estimates.
  EXPECT_EQ(d["drift"].size(), 9u);
}

TEST(DriftPage, HostileTextIsEscapedAndAUnitWithoutHistorySaysSo) {
  auto r = calibration("</script><script>alert(1)</script>", "2026-01-01T10:00:00.000Z", 0.1, 0.1,
                       0.001);
  r.rig.id = "<img src=x onerror=alert(2)>";
  const auto page = rig::daemon::drift_html(5, {r}, "");
  ASSERT_TRUE(page.ok()) << page.error().message();
  const std::string& html = *page;
  EXPECT_EQ(html.find("<script>alert"), std::string::npos);
  EXPECT_EQ(html.find("<img src=x"), std::string::npos);
  EXPECT_NE(html.find("&lt;img src=x"), std::string::npos);
  EXPECT_EQ(CertificatePageData(html)["drift"][0]["session"], "</script><script>alert(1)</script>");
  EXPECT_NE(html.find("no drift to show"), std::string::npos);
  const auto empty_page = rig::daemon::drift_html(6, {}, "");
  ASSERT_TRUE(empty_page.ok()) << empty_page.error().message();
  const std::string& empty = *empty_page;
  EXPECT_NE(empty.find("Calibrations recorded</th><td>0"), std::string::npos);
  EXPECT_TRUE(CertificatePageData(empty)["drift"].empty());
}

TEST(InsDbc, AnotherNodeIdMovesEveryIdentifier) {
  EXPECT_EQ(rig::daemon::ins_dbc(0x10), std::string(rig::daemon::embedded::ins_dbc_node16()));
  const std::string dbc = rig::daemon::ins_dbc(0x11);
  for (const char* moved :
       {"BO_ 401 ", "BO_ 657 ", "BO_ 913 ", "BO_ 1169 ", "BO_ 145 ", "BO_ 1809 ", "VAL_ 1809 ",
        "SG_ 657 ", "node id 0x11", "BO_ 465 ", "BO_ 721 ", "BO_ 977 ", "BO_ 1233 "})
    EXPECT_NE(dbc.find(moved), std::string::npos) << moved;
  for (const char* old : {"BO_ 400 ", "BO_ 1808 ", "BO_ 464 ", "node id 0x10"})
    EXPECT_EQ(dbc.find(old), std::string::npos) << old;
}

}  // namespace
