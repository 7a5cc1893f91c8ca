// The certificate's parts that need no rig: the uncertainty budget, the page built from a
// session's files (hostile ones included), the DBC for another node id.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "rig/daemon/certificate.hpp"
#include "rig/daemon/embedded_files.hpp"
#include "rig/math/attitude.hpp"
#include "rig/procedure/budget.hpp"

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
  // The page's data block, as the script reads it.
  static json data(const std::string& html) {
    const std::string open = "<script type=\"application/json\" id=\"rig-data\">";
    const auto from = html.find(open) + open.size();
    return json::parse(html.substr(from, html.find("</script>", from) - from));
  }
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

TEST(InsDbc, AnotherNodeIdMovesEveryIdentifier) {
  EXPECT_EQ(rig::daemon::ins_dbc(0x10), std::string(rig::daemon::embedded::ins_dbc_node16()));
  const std::string dbc = rig::daemon::ins_dbc(0x11);
  for (const char* moved : {"BO_ 401 ", "BO_ 657 ", "BO_ 913 ", "BO_ 1169 ", "BO_ 145 ",
                            "BO_ 1809 ", "VAL_ 1809 ", "SG_ 657 ", "node id 0x11"})
    EXPECT_NE(dbc.find(moved), std::string::npos) << moved;
  for (const char* old : {"BO_ 400 ", "BO_ 1808 ", "node id 0x10"})
    EXPECT_EQ(dbc.find(old), std::string::npos) << old;
}

}  // namespace
