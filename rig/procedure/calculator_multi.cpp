#include <algorithm>
#include <cmath>

#include "rig/math/comparison.hpp"
#include "rig/math/multipose.hpp"
#include "rig/procedure/calculator.hpp"

namespace rig::procedure {

void Calculator::estimate(const EstimateStep& s, StepRecord& rec) {
  const auto reading = math::reading_uncertainty(options_.sensor);
  std::vector<math::PoseObservation> poses;
  for (const auto& name : s.captures) {
    const auto* c = need(name, rec);
    if (!c) return;
    rec.measurements.push_back(
        Measurement::equals("capture " + c->name + " uncompensated", !c->compensated, true));
    math::PoseObservation pose;
    pose.c_box_n = c->pose;
    pose.c_b_n_measured = c->mean.toRotationMatrix();
    pose.heading_sigma_deg =
        std::max(std::hypot(reading.heading_deg(), options_.sensor.table_pose_sigma_deg), 1e-4);
    poses.push_back(pose);
  }
  math::MultiPoseOptions mp;
  // The bias is estimated; what is left per pose is the noise and the table's pose knowledge.
  mp.level_sigma_deg =
      std::max(std::hypot(reading.level_noise_deg, options_.sensor.table_pose_sigma_deg), 1e-4);
  auto estimated = math::estimate_multipose(poses, mp);
  if (!estimated) {
    rec.outcome = StepOutcome::error;
    rec.message = "multi-pose estimate: " + estimated.error().message();
    return;
  }
  ResultRecord r;
  r.name = s.name;
  r.step_kind = "estimate";
  r.result = estimated->method;
  auto opt = [](const std::optional<double>& v) {
    return v ? nlohmann::json(*v) : nlohmann::json();
  };
  nlohmann::json bias = nlohmann::json::array(), bias_sigma = nlohmann::json::array();
  for (int i = 0; i < 3; ++i) {
    bias.push_back(opt(estimated->accel_bias_ug[i]));
    bias_sigma.push_back(opt(estimated->accel_bias_sigma_ug[i]));
  }
  r.details = {
      {"captures", s.captures},
      {"accel_bias_ug", bias},
      {"accel_bias_sigma_ug", bias_sigma},
      {"base_tilt_deg", {opt(estimated->base_tilt_deg[0]), opt(estimated->base_tilt_deg[1])}},
      {"base_tilt_sigma_deg",
       {opt(estimated->base_tilt_sigma_deg[0]), opt(estimated->base_tilt_sigma_deg[1])}},
      {"unobservable", estimated->unobservable},
      {"rms_residual_deg", estimated->rms_residual_deg},
      {"sigma0", estimated->sigma0},
      {"iterations", estimated->iterations}};
  add_result(std::move(r), rec);
}

void Calculator::compare(const std::vector<std::string>& names) {
  compared_ = true;
  record_.comparison.clear();
  // math::compare gives k * rss(u_a, u_b); the floor keeps a noise-free rig from reporting
  // disagreement over differences at the INS's output resolution.
  auto axis = [&](const std::optional<math::AxisComparison>& in, std::optional<double>& d,
                  std::optional<double>& bound) {
    if (!in) return true;
    d = in->difference_deg;
    bound = std::max(options_.comparison_floor_deg, in->combined_uncertainty_deg);
    return std::abs(*d) <= *bound;
  };
  for (std::size_t i = 0; i < names.size(); ++i)
    for (std::size_t j = i + 1; j < names.size(); ++j) {
      const auto* a = record_.result(names[i]);
      const auto* b = record_.result(names[j]);
      if (!a || !b) continue;
      const auto m = math::compare(a->result, b->result, options_.comparison_sigma);
      ComparisonRecord c;
      c.a = a->name;
      c.b = b->name;
      c.agree = axis(m.roll, c.difference_deg.roll, c.bound_deg.roll);
      c.agree = axis(m.pitch, c.difference_deg.pitch, c.bound_deg.pitch) && c.agree;
      c.agree = axis(m.yaw, c.difference_deg.yaw, c.bound_deg.yaw) && c.agree;
      record_.comparison.push_back(c);
    }
}

}  // namespace rig::procedure
