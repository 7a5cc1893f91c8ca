// The estimates of the sensors' own errors from the raw IMU means (docs/methods.md §8): of
// static positions (EstimateStep model imu-multiposition) and of runs at constant rates (model
// gyro-rate-transfer).
#include <cmath>
#include <map>
#include <tuple>

#include "rig/base/number_text.hpp"
#include "rig/math/imu_calibration.hpp"
#include "rig/math/table_kinematics.hpp"
#include "rig/procedure/calculator.hpp"

namespace rig::procedure {
namespace {

// The tolerance group of a parameter (kImuToleranceGroups), "" for one no tolerance applies to
// (the housing misalignment, the base tilt, the table's geometry terms).
std::string_view tolerance_group(std::string_view parameter) {
  if (parameter.starts_with("accel_bias_")) return "accel_bias_ug";
  if (parameter.starts_with("accel_sf_")) return "accel_sf_ppm";
  if (parameter.starts_with("accel_nonorth_")) return "accel_nonorth_urad";
  if (parameter.starts_with("gyro_bias_")) return "gyro_bias_dph";
  if (parameter.starts_with("gyro_sf_") || parameter.starts_with("gyro_sensor_sf_"))
    return "gyro_sf_ppm";
  if (parameter.starts_with("gyro_asym_")) return "gyro_asym_ppm";
  if (parameter.starts_with("gyro_box_")) return "gyro_misalignment_urad";
  return "";
}

}  // namespace

std::optional<std::vector<const CaptureResult*>> Calculator::imu_captures(const EstimateStep& s,
                                                                          StepRecord& rec) {
  std::vector<const CaptureResult*> out;
  out.reserve(s.captures.size());
  for (const auto& name : s.captures) {
    const auto* c = need(name, rec);
    if (!c) return std::nullopt;
    if (!c->imu) {
      rec.outcome = StepOutcome::error;
      rec.message = std::string(to_string(s.model)) + " estimate: capture '" + name +
                    "' has no raw IMU means (give the capture imu: true)";
      return std::nullopt;
    }
    out.push_back(c);
  }
  return out;
}

void Calculator::estimate_imu(const EstimateStep& s, StepRecord& rec) {
  if (s.model == EstimateModel::gyro_rate_transfer) return estimate_rate_transfer(s, rec);
  auto captures = imu_captures(s, rec);
  if (!captures) return;
  std::vector<math::StaticPosition> positions;
  positions.reserve(captures->size());
  for (const auto* c : *captures) {
    math::StaticPosition p;
    p.name = c->name;
    p.c_box_n = c->pose;
    p.axes = c->axes;
    p.specific_force = c->imu->specific_force;
    p.specific_force_sigma = c->imu->specific_force_sigma;
    p.angular_rate = c->imu->angular_rate;
    p.angular_rate_sigma = c->imu->angular_rate_sigma;
    positions.push_back(std::move(p));
  }
  math::MultiPositionOptions mp;
  mp.spec = math::imu_test_spec(options_.sensor);
  mp.table = options_.table;
  auto estimated = math::estimate_multiposition(positions, mp);
  if (!estimated) {
    rec.outcome = StepOutcome::error;
    rec.message = "imu-multiposition estimate: " + estimated.error().message();
    return;
  }
  ImuEstimateRecord r;
  r.iterations = estimated->iterations;
  r.accel = estimated->accel;
  r.gyro_bias = estimated->gyro_bias;
  record_imu_fit(s, estimated->fit, std::move(r), rec);
}

void Calculator::estimate_rate_transfer(const EstimateStep& s, StepRecord& rec) {
  auto captures = imu_captures(s, rec);
  if (!captures) return;
  std::vector<math::RateRun> runs;
  runs.reserve(captures->size());
  // Runs whose other axes stood at the same angles share an orientation (its axis and bias).
  std::map<std::tuple<long, long, long>, int> orientations;
  for (const auto* c : *captures) {
    if (!c->rotation) {
      rec.outcome = StepOutcome::error;
      rec.message = "gyro-rate-transfer estimate: capture '" + c->name +
                    "' was not taken at a rate (give it rotate: {axis, rate_dps, revolutions})";
      return;
    }
    if (!c->axes) {
      rec.outcome = StepOutcome::error;
      rec.message = "gyro-rate-transfer estimate: capture '" + c->name +
                    "' has no table angles (it was not taken on the table)";
      return;
    }
    const auto& rot = *c->rotation;
    const int axis = static_cast<int>(rot.axis);
    math::AxisAngles at = *c->axes;
    double* turning[3] = {&at.inner_deg, &at.middle_deg, &at.outer_deg};
    *turning[axis] = 0;  // its own angle changes all the time and says nothing
    const auto key =
        std::make_tuple(std::lround(at.inner_deg * 100), std::lround(at.middle_deg * 100),
                        std::lround(at.outer_deg * 100) + 100000L * axis);
    const auto o = orientations.emplace(key, int(orientations.size())).first->second;
    const auto direction = math::rotation_axis(options_.table, *c->axes, axis);
    math::RateRun run;
    run.name = c->name;
    run.axis_box = direction.box;
    run.axis_n = direction.n;
    run.rate_dps = rot.rate_dps;
    run.duration_s = c->imu->duration_s;
    run.angular_rate = c->imu->angular_rate;
    run.angular_rate_sigma = c->imu->angular_rate_sigma;
    run.orientation = o;
    runs.push_back(std::move(run));
  }
  math::RateTransferOptions rt;
  rt.spec = math::imu_test_spec(options_.sensor);
  // Runs in one orientation are a rate check of the axis they turn about (docs/procedures.md).
  rt.turned_axes_only = orientations.size() == 1;
  auto estimated = math::estimate_rate_transfer(runs, rt);
  if (!estimated) {
    rec.outcome = StepOutcome::error;
    rec.message = "gyro-rate-transfer estimate: " + estimated.error().message();
    return;
  }
  ImuEstimateRecord r;
  r.gyro_box = math::TriadErrors::from_matrix(estimated->gyro_matrix_box, Eigen::Vector3d::Zero(),
                                              estimated->scale_asymmetry);
  record_imu_fit(s, estimated->fit, std::move(r), rec);
}

void Calculator::record_imu_fit(const EstimateStep& s, const math::ImuFit& fit, ImuEstimateRecord r,
                                StepRecord& rec) {
  r.name = s.name;
  r.model = std::string(to_string(s.model));
  r.captures = s.captures;
  r.chi2 = fit.chi2;
  r.sigma0 = fit.sigma0;
  r.dof = fit.dof;
  r.max_residual_sigma = s.max_residual_sigma;
  r.residuals = fit.residuals;
  for (std::size_t i = 0; i < fit.parameters.size(); ++i) {
    const auto& p = fit.parameters[i];
    ImuParameterRecord pr;
    pr.name = p.name;
    pr.unit = p.unit;
    pr.value = p.value;
    pr.sigma = p.sigma;
    for (const auto& source : fit.sources)
      if (static_cast<Eigen::Index>(i) < source.covariance.rows())
        pr.budget.emplace_back(
            source.name,
            std::sqrt(std::max(0.0, source.covariance(Eigen::Index(i), Eigen::Index(i)))));
    const auto group = tolerance_group(p.name);
    if (auto t = s.tolerance.find(std::string(group)); !group.empty() && t != s.tolerance.end()) {
      pr.tolerance = t->second;
      pr.pass = std::abs(p.value) <= t->second;
      pr.near_limit = pr.pass && std::abs(p.value) + 2 * p.sigma > t->second;
      rec.measurements.push_back(
          Measurement::within(p.name, p.value, -t->second, t->second, p.unit));
    }
    r.pass = r.pass && pr.pass;
    r.parameters.push_back(std::move(pr));
  }
  static constexpr const char* kAxis = "xyz";
  for (const auto& res : r.residuals)
    for (int k = 0; k < 3; ++k)
      if (std::abs(res.normalised[k]) >= r.worst_residual_sigma) {
        r.worst_residual_sigma = std::abs(res.normalised[k]);
        r.worst_residual = res.observation + " " + res.quantity + " " + kAxis[k];
      }
  rec.measurements.push_back(Measurement::at_most("worst_residual_sigma", r.worst_residual_sigma,
                                                  r.max_residual_sigma, "sigma"));
  if (r.worst_residual_sigma > r.max_residual_sigma) {
    r.pass = false;
    rec.message = r.model + " estimate " + s.name + ": the residual of " + r.worst_residual +
                  " is " + number_text::fixed(r.worst_residual_sigma, 1) + " sigma (limit " +
                  number_text::fixed(r.max_residual_sigma, 1) +
                  "): a position disagrees with the model; check that the table did not move "
                  "and the INS was not disturbed during it, then repeat the position";
  }
  record_.imu_estimates.push_back(std::move(r));
}

}  // namespace rig::procedure
