// The multi-pose input files (rig/config/multipose_input.hpp): JSON and CSV, errors with line or
// path.
#include <gtest/gtest.h>

#include <string>

#include "rig/config/multipose_input.hpp"

namespace rc = rig::config;

TEST(MultiPoseInput, JsonAndCsvGiveTheSameResult) {
  const std::string json = R"({
    "level_sigma_deg": 0.002,
    "table": {"axes": 3, "base_azimuth_deg": 0},
    "poses": [
      {"pose_deg": [0, 0, 0], "measured_deg": [0.1, -0.05, 0.2]},
      {"axes_deg": [180, 0, 0], "measured_deg": [-179.88, 0.07, 359.7]},
      {"pose_deg": [0, 90, 0], "measured_quat": [0.70710678, 0, 0.70710678, 0],
       "heading_sigma_deg": 0.05},
      {"pose_deg": [0, -90, 0], "down_b": [1, 0.001, 0]}
    ]})";
  auto j = rc::parse_multipose_json(json, "in.json");
  ASSERT_TRUE(j) << j.error().message();
  EXPECT_EQ(j->poses.size(), 4u);
  EXPECT_EQ(*j->level_sigma_deg, 0.002);
  EXPECT_TRUE(j->poses[2].heading_sigma_deg);
  EXPECT_TRUE(j->poses[3].down_b);
  const std::string csv =
      "# two poses\n"
      "pose_roll_deg,pose_pitch_deg,pose_heading_deg,measured_roll_deg,measured_pitch_deg,"
      "measured_heading_deg,heading_sigma_deg\n"
      "0,0,0,0.1,-0.05,0.2,\n"
      "\n"
      "180,0,0,-179.88,0.07,359.7,0.05\n";
  auto c = rc::parse_multipose_csv(csv, "in.csv");
  ASSERT_TRUE(c) << c.error().message();
  ASSERT_EQ(c->poses.size(), 2u);
  EXPECT_FALSE(c->poses[0].heading_sigma_deg);
  EXPECT_EQ(*c->poses[1].heading_sigma_deg, 0.05);
  EXPECT_TRUE(c->poses[1].c_b_n_measured.isApprox(j->poses[1].c_b_n_measured, 1e-12));
  EXPECT_TRUE(c->poses[1].c_box_n.isApprox(j->poses[1].c_box_n, 1e-12));
}

TEST(MultiPoseInput, ErrorsNameTheLineOrPath) {
  auto msg = [](const rig::Result<rc::MultiPoseInput>& r) {
    return r ? std::string("(ok)") : r.error().message();
  };
  const std::string header =
      "pose_roll_deg,pose_pitch_deg,pose_heading_deg,measured_roll_deg,measured_pitch_deg,"
      "measured_heading_deg\n";
  EXPECT_NE(msg(rc::parse_multipose_csv(header + "0,0,0,1,2\n", "f.csv")).find("f.csv:2:"),
            std::string::npos);
  EXPECT_NE(msg(rc::parse_multipose_csv(header + "\n0,0,x,1,2,3\n", "f.csv")).find("f.csv:3:"),
            std::string::npos);
  EXPECT_NE(msg(rc::parse_multipose_csv(header + "0,95,0,1,2,3\n", "f.csv")).find("pitch"),
            std::string::npos);
  EXPECT_NE(msg(rc::parse_multipose_csv("pose_roll_deg,bogus\n", "f.csv")).find("'bogus'"),
            std::string::npos);
  EXPECT_NE(msg(rc::parse_multipose_csv("pose_roll_deg,pose_pitch_deg,pose_heading_deg\n", "f.csv"))
                .find("lacks column 'measured_roll_deg'"),
            std::string::npos);
  EXPECT_NE(msg(rc::parse_multipose_json(R"({"poses": [{"pose_deg": [0, 0]}]})", "f.json"))
                .find("poses[0].pose_deg"),
            std::string::npos);
  EXPECT_NE(msg(rc::parse_multipose_json(R"({"poses": [{"pose_deg": [0, 0, 0]}]})", "f.json"))
                .find("needs \"measured_deg\""),
            std::string::npos);
  EXPECT_NE(msg(rc::parse_multipose_json(R"({"poses": [], "extra": 1})", "f.json")).find("extra"),
            std::string::npos);
  EXPECT_NE(msg(rc::parse_multipose_json(R"({"poses": [{"axes_deg": [0, 0, 0]}]})", "f.json"))
                .find("table"),
            std::string::npos);
  EXPECT_NE(msg(rc::parse_multipose_json("{", "f.json")).find("not JSON"), std::string::npos);
  EXPECT_FALSE(rc::load_multipose_input("/nonexistent/poses.json"));
}
