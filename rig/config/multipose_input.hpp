#pragma once
// The input files of the multi-pose estimate (`rigctl compute multi-pose --input FILE`): poses
// and readings turned into rig::math::PoseObservation (rig/math/multipose.hpp). JSON if the name
// ends in .json or the text starts with '{', else CSV. JSON:
//   {
//     "level_sigma_deg": 0.001,            optional, else from the sensor spec / CLI
//     "heading_sigma_deg": 0.05,           optional: use every pose's heading with this sigma
//     "table": {"axes": 3, "base_azimuth_deg": 0, "base_tilt_roll_deg": 0,
//               "base_tilt_pitch_deg": 0},  optional; needed for "axes_deg" poses
//     "poses": [
//       {"pose_deg": [180, 0, 0], "measured_deg": [179.9, 0.05, 359.98]},
//       {"axes_deg": [0, 90, 0], "measured_quat": [0.7071, 0, 0.7071, 0],
//        "heading_sigma_deg": 0.05}
//     ]
//   }
//   pose: "pose_deg" [roll, pitch, heading] of C_box^N, or "axes_deg" [inner, middle, outer]
//   (table kinematics with "table"); measured: "measured_deg" [roll, pitch, heading] or
//   "measured_quat" [w, x, y, z] of C_b^N, or "down_b" [x, y, z] (measured down direction in
//   sensor axes, e.g. -f/|f|; no heading then). Unknown keys are errors.
// CSV: '#' comments and blank lines ignored, a header naming the columns, one pose per row:
//   pose_roll_deg,pose_pitch_deg,pose_heading_deg,measured_roll_deg,measured_pitch_deg,
//   measured_heading_deg[,heading_sigma_deg]
//   (measured_qw,measured_qx,measured_qy,measured_qz may replace the three measured_*_deg;
//   an empty heading_sigma_deg cell means "heading not used" for that row).
// Errors name the file and line (CSV) or the JSON path ("poses[2].pose_deg").
//
// Worked example:
//
//   auto input = rig::config::load_multipose_input("poses.csv");
//   if (!input) return fail(input.error().message());  // "poses.csv:4: measured_pitch_deg 'x'
//                                                      //  is not a finite number"
//   auto r = rig::math::estimate_multipose(input->poses, options);
#include <optional>
#include <string>
#include <vector>

#include "rig/base/result.hpp"
#include "rig/math/multipose.hpp"

namespace rig::config {

/// A parsed input file: poses plus the sigmas it sets (absent: the caller's defaults).
struct MultiPoseInput {
  std::vector<math::PoseObservation> poses;
  std::optional<double> level_sigma_deg;
};
rig::Result<MultiPoseInput> parse_multipose_json(const std::string& text,
                                                 const std::string& source = "<json>");
rig::Result<MultiPoseInput> parse_multipose_csv(const std::string& text,
                                                const std::string& source = "<csv>");
rig::Result<MultiPoseInput> load_multipose_input(const std::string& path);

}  // namespace rig::config
