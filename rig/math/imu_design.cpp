// The design and prediction half of imu_calibration.hpp: the standard designs, their order on the
// table, and the sigmas a design gives before any data (the estimators run on ideal data).

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "rig/math/imu_calibration.hpp"

namespace rig::math {
namespace {

// rad/s of an angle random walk in deg/sqrt(h), for a mean over `seconds`.
double arw_sigma(double arw_deg_rthr, double seconds) {
  return deg_to_rad(arw_deg_rthr) / 60.0 / std::sqrt(seconds);
}
// m/s^2 of a white noise in micro-g/sqrt(Hz), for a mean over `seconds`.
double vrw_sigma(double noise_ug_rthz, double seconds) {
  return noise_ug_rthz * 1e-6 * kStandardGravity / std::sqrt(seconds);
}

}  // namespace

std::vector<StaticPosition> ideal_positions(const std::vector<PositionPlan>& design,
                                            const ImuTestSpec& spec, const TableGeometry& table) {
  std::vector<StaticPosition> out;
  const Eigen::Vector3d f_n(0, 0, -spec.gravity());
  const Eigen::Vector3d w_n = earth_rate_ned(spec.latitude_deg);
  for (const auto& plan : design) {
    StaticPosition p;
    p.name = plan.name;
    p.c_box_n = dcm_from_euler(plan.pose);
    if (auto axes = axes_for_housing_attitude(table, p.c_box_n)) {
      p.axes = *axes;
      p.c_box_n = housing_attitude(table, *axes);
    }
    p.specific_force = p.c_box_n.transpose() * f_n;
    p.angular_rate = p.c_box_n.transpose() * w_n;
    const double t = plan.dwell_s > 0 ? plan.dwell_s : 1e-9;
    p.specific_force_sigma.setConstant(vrw_sigma(spec.accel_noise_ug_rthz, t));
    p.angular_rate_sigma.setConstant(arw_sigma(spec.gyro_arw_deg_rthr, t));
    out.push_back(p);
  }
  return out;
}

RateRun rate_run(const RatePlan& plan) {
  RateRun r;
  r.name = plan.name;
  r.axis_box = plan.axis_box;
  r.axis_n = plan.axis_n;
  r.rate_dps = plan.rate_dps;
  r.orientation = plan.orientation;
  r.axes = plan.axes;
  r.duration_s = plan.rate_dps != 0 ? plan.revolutions * 360.0 / std::abs(plan.rate_dps) : 0;
  return r;
}

std::vector<RateRun> ideal_runs(const std::vector<RatePlan>& design, const ImuTestSpec& spec) {
  std::vector<RateRun> out;
  const Eigen::Vector3d w_n = earth_rate_ned(spec.latitude_deg);
  for (const auto& plan : design) {
    RateRun r = rate_run(plan);
    r.angular_rate = (deg_to_rad(plan.rate_dps) + w_n.dot(plan.axis_n)) * plan.axis_box;
    r.angular_rate_sigma.setConstant(
        arw_sigma(spec.gyro_arw_deg_rthr, r.duration_s > 0 ? r.duration_s : 1e-9));
    out.push_back(r);
  }
  return out;
}

Result<ImuFit> predict_multiposition(const std::vector<PositionPlan>& design,
                                     const MultiPositionOptions& options) {
  for (const auto& p : design)
    if (!(p.dwell_s > 0))
      return Error(Errc::invalid_argument, p.name + ": the dwell must be > 0 s");
  RIG_ASSIGN(auto r,
             estimate_multiposition(ideal_positions(design, options.spec, options.table), options));
  return r.fit;
}

Result<ImuFit> predict_rate_transfer(const std::vector<RatePlan>& design,
                                     const RateTransferOptions& options) {
  for (const auto& p : design)
    if (p.revolutions < 1)
      return Error(Errc::invalid_argument, p.name + ": a run is one revolution or more");
  RIG_ASSIGN(auto r, estimate_rate_transfer(ideal_runs(design, options.spec), options));
  return r.fit;
}

Result<ImuFit> predict_calibration(const std::vector<PositionPlan>& positions,
                                   const MultiPositionOptions& multiposition,
                                   const std::vector<RatePlan>& runs,
                                   const RateTransferOptions& rate_transfer) {
  RIG_ASSIGN(auto rt, estimate_rate_transfer(ideal_runs(runs, rate_transfer.spec), rate_transfer));
  RIG_ASSIGN(auto mp, estimate_multiposition(
                          ideal_positions(positions, multiposition.spec, multiposition.table),
                          multiposition));
  return combine_calibration(mp, rt).fit;
}

double move_time_s(const AxisAngles& from, const AxisAngles& to,
                   const std::array<AxisMotion, 3>& axes) {
  const double a[3] = {from.inner_deg, from.middle_deg, from.outer_deg};
  const double b[3] = {to.inner_deg, to.middle_deg, to.outer_deg};
  double longest = 0;
  for (int k = 0; k < 3; ++k) {
    const auto& m = axes[std::size_t(k)];
    const double d = m.unlimited ? std::abs(angle_difference(b[k], a[k])) : std::abs(b[k] - a[k]);
    const double v = m.max_rate_dps, acc = m.max_accel_dps2;
    const double t = d <= v * v / acc ? 2 * std::sqrt(d / acc) : d / v + v / acc;
    longest = std::max(longest, t);
  }
  return longest;
}

std::vector<std::size_t> order_positions(const std::vector<AxisAngles>& poses,
                                         const AxisAngles& start,
                                         const std::array<AxisMotion, 3>& axes) {
  const std::size_t n = poses.size();
  std::vector<std::size_t> order;
  std::vector<bool> used(n, false);
  AxisAngles at = start;
  for (std::size_t step = 0; step < n; ++step) {
    std::size_t best = n;
    double best_t = INFINITY;
    for (std::size_t i = 0; i < n; ++i) {
      if (used[i]) continue;
      const double t = move_time_s(at, poses[i], axes);
      if (t < best_t - 1e-12) best = i, best_t = t;
    }
    used[best] = true;
    order.push_back(best);
    at = poses[best];
  }
  auto pose_at = [&](std::size_t k) { return k == 0 ? start : poses[order[k - 1]]; };
  bool improved = true;
  while (improved) {
    improved = false;
    // Reverse order[i..j]: the path start, o1, .., on with node k = order[k-1] for k >= 1.
    for (std::size_t i = 1; i + 1 <= n; ++i) {
      for (std::size_t j = i + 1; j <= n; ++j) {
        const double before = move_time_s(pose_at(i - 1), pose_at(i), axes) +
                              (j < n ? move_time_s(pose_at(j), pose_at(j + 1), axes) : 0.0);
        const double after = move_time_s(pose_at(i - 1), pose_at(j), axes) +
                             (j < n ? move_time_s(pose_at(i), pose_at(j + 1), axes) : 0.0);
        if (after < before - 1e-9) {
          std::reverse(order.begin() + std::ptrdiff_t(i - 1), order.begin() + std::ptrdiff_t(j));
          improved = true;
        }
      }
    }
  }
  return order;
}

std::vector<PositionPlan> standard_multiposition_design(double dwell_s) {
  struct Face {
    const char* name;
    double roll, pitch;
  };
  const Face faces[] = {{"z_down", 0, 0}, {"z_up", 180, 0},  {"x_down", 0, -90},
                        {"x_up", 0, 90},  {"y_down", 90, 0}, {"y_up", -90, 0}};
  std::vector<PositionPlan> all;
  std::vector<AxisAngles> axes;
  const TableGeometry nominal;
  for (const auto& f : faces)
    for (double h : {0.0, 120.0, 240.0}) {
      PositionPlan p{fmt::format("{}_h{:03.0f}", f.name, h), {f.roll, f.pitch, h}, dwell_s};
      all.push_back(p);
      auto a = axes_for_housing_attitude(nominal, dcm_from_euler(p.pose));
      axes.push_back(a ? *a : AxisAngles{});
    }
  const std::array<AxisMotion, 3> motion{AxisMotion{60, 60, true}, AxisMotion{60, 60, false},
                                         AxisMotion{60, 60, true}};
  std::vector<PositionPlan> ordered;
  for (std::size_t i : order_positions(axes, {}, motion))
    ordered.push_back(all[i]);
  return ordered;
}

std::vector<RatePlan> standard_rate_design(const std::vector<double>& rates_dps,
                                           const std::vector<int>& revolutions) {
  struct Orientation {
    const char* name;
    Euler pose;
    Eigen::Vector3d axis_box;
  };
  const Orientation orientations[] = {{"z_down", {0, 0, 0}, Eigen::Vector3d::UnitZ()},
                                      {"y_down", {90, 0, 0}, Eigen::Vector3d::UnitY()},
                                      {"x_down", {0, -90, 0}, Eigen::Vector3d::UnitX()}};
  std::vector<RatePlan> out;
  int o = 0;
  for (const auto& orient : orientations) {
    for (std::size_t i = 0; i < rates_dps.size(); ++i)
      for (double sign : {1.0, -1.0}) {
        RatePlan r;
        r.rate_dps = sign * rates_dps[i];
        r.name = fmt::format("{}_{:+.0f}dps", orient.name, r.rate_dps);
        r.pose = orient.pose;
        r.axis_box = orient.axis_box;
        r.axis_n = Eigen::Vector3d::UnitZ();
        r.revolutions = i < revolutions.size() ? revolutions[i] : 1;
        r.orientation = o;
        if (auto axes = axes_for_housing_attitude({}, dcm_from_euler(orient.pose))) r.axes = *axes;
        out.push_back(r);
      }
    ++o;
  }
  return out;
}

}  // namespace rig::math
