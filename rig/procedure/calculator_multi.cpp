#include <algorithm>
#include <cmath>

#include "rig/base/name_list.hpp"
#include "rig/base/number_text.hpp"
#include "rig/math/comparison.hpp"
#include "rig/math/multipose.hpp"
#include "rig/procedure/calculator.hpp"

namespace rig::procedure {
namespace {

std::string join_names(const std::vector<std::string>& names) {
  return capped_list(names);
}

}  // namespace

void Calculator::estimate(const EstimateStep& s, StepRecord& rec) {
  if (is_imu_model(s.model)) {
    estimate_imu(s, rec);
    return;
  }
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
        std::max(std::hypot(reading.heading_deg(), options_.sensor.table_per_pose_deg()), 1e-4);
    poses.push_back(pose);
  }
  math::MultiPoseOptions mp;
  // The bias is estimated; what is left per pose is the noise and the part of the table's pose
  // error that changes from pose to pose.
  mp.level_sigma_deg =
      std::max(std::hypot(reading.level_noise_deg, options_.sensor.table_per_pose_deg()), 1e-4);
  // The mount (fixture, inner encoder zero) is a rotation common to all poses: it enters the
  // misalignment 1:1 and no pose set averages it (methods.md).
  mp.common_rotation_sigma_deg = options_.sensor.table_mount_deg();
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

ComparisonRecord Calculator::compare_pair(const ResultRecord& a, const ResultRecord& b) const {
  // math::compare gives k * rss(u_a, u_b); the floor keeps a noise-free rig from reporting
  // disagreement over differences at the INS's output resolution.
  auto axis = [&](const std::optional<math::AxisComparison>& in, std::optional<double>& d,
                  std::optional<double>& bound) {
    if (!in) return true;
    d = in->difference_deg;
    bound = std::max(options_.comparison_floor_deg, in->combined_uncertainty_deg);
    return std::abs(*d) <= *bound;
  };
  const auto m = math::compare(a.result, b.result, options_.comparison_sigma);
  ComparisonRecord c;
  c.a = a.name;
  c.b = b.name;
  c.agree = axis(m.roll, c.difference_deg.roll, c.bound_deg.roll);
  c.agree = axis(m.pitch, c.difference_deg.pitch, c.bound_deg.pitch) && c.agree;
  c.agree = axis(m.yaw, c.difference_deg.yaw, c.bound_deg.yaw) && c.agree;
  return c;
}

void Calculator::compare(const std::vector<std::string>& names) {
  compared_ = true;
  record_.comparison.clear();
  // Every pair: the validator bounds how many results a comparison takes (kMaxCompared).
  std::vector<const ResultRecord*> results;
  for (const auto& name : names)
    results.push_back(result_named(name));
  for (std::size_t i = 0; i < results.size(); ++i)
    for (std::size_t j = i + 1; j < results.size(); ++j)
      if (results[i] && results[j])
        record_.comparison.push_back(compare_pair(*results[i], *results[j]));
}

namespace {

// A comparison value with its sign, "-" for an axis a result does not give.
std::string signed4(const std::optional<double>& v) {
  return v ? number_text::fixed_signed(*v, 4) : "-";
}

}  // namespace

const ResultRecord* Calculator::best(StepRecord& rec) {
  BestChoice choice;
  for (const auto& r : record_.results) {
    const auto& m = r.result.misalignment_deg;
    const auto& u = r.result.uncertainty_deg;
    if (!(m.roll && m.pitch && m.yaw && u.roll && u.pitch && u.yaw)) continue;
    choice.candidates.push_back(
        {r.name, std::sqrt(*u.roll * *u.roll + *u.pitch * *u.pitch + *u.yaw * *u.yaw)});
  }
  std::stable_sort(choice.candidates.begin(), choice.candidates.end(),
                   [](const auto& a, const auto& b) { return a.sigma_rss_deg < b.sigma_rss_deg; });
  auto fail = [&](std::string message) -> const ResultRecord* {
    rec.outcome = StepOutcome::fail;
    rec.message = std::move(message);
    choice.why = rec.message;
    record_.best = std::move(choice);
    return nullptr;
  };
  if (choice.candidates.empty())
    return fail(
        "best: no result of the run gives all three axes with an uncertainty; add a rate-table "
        "compute or an estimate before this step");
  const auto* first = result_named(choice.candidates.front().name);
  std::vector<std::string> others, disagree;
  for (const auto& r : record_.results) {
    if (r.name == first->name) continue;
    auto c = compare_pair(*first, r);
    others.push_back(r.name);
    if (!c.agree) disagree.push_back(r.name);
    choice.checks.push_back(std::move(c));
  }
  const double sigma = choice.candidates.front().sigma_rss_deg;
  if (!disagree.empty()) {
    std::string table =
        "best: '" + first->name + "' has the smallest uncertainty (" + signed4(sigma) +
        " deg rss 1-sigma) but disagrees with " + join_names(disagree) +
        "; nothing is uploaded. Check the setup (survey, fixture, INS) and the pose set, or "
        "upload a named result after review. Comparison (a - b, deg; bound):";
    for (const auto& c : choice.checks)
      table += "\n  " + c.a + " - " + c.b + ": roll " + signed4(c.difference_deg.roll) + " (" +
               signed4(c.bound_deg.roll) + "), pitch " + signed4(c.difference_deg.pitch) + " (" +
               signed4(c.bound_deg.pitch) + "), yaw " + signed4(c.difference_deg.yaw) + " (" +
               signed4(c.bound_deg.yaw) + ") " + (c.agree ? "agree" : "DISAGREE");
    return fail(table);
  }
  choice.chosen = first->name;
  choice.why = "'" + first->name + "' (" + first->result.method +
               "): the smallest uncertainty among the results with all three axes (" +
               number_text::fixed(sigma, 4) + " deg rss 1-sigma";
  NameList next;
  for (std::size_t i = 1; i < choice.candidates.size(); ++i)
    next.add(choice.candidates[i].name + " " +
             number_text::fixed(choice.candidates[i].sigma_rss_deg, 4));
  if (next.count()) choice.why += "; next: " + next.text();
  choice.why += ")" + std::string(others.empty() ? ", the only result of the run"
                                                 : ", agreeing with " + join_names(others) +
                                                       " within the comparison bound");
  record_.best = std::move(choice);
  return first;
}

}  // namespace rig::procedure
