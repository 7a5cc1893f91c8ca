#pragma once
// The first IMU estimate of a procedure recomputed from captures, as a replay does, a
// parameter's value in it, and the plan's predicted sigmas: the IMU estimate tests'
// (test_imu_estimate.cpp, test_rate_transfer.cpp) one way of reading an estimate and its plan.
#include <gtest/gtest.h>

#include <map>
#include <nlohmann/json.hpp>
#include <string>

#include "rig/math/table_kinematics.hpp"
#include "rig/procedure/engine.hpp"
#include "rig/procedure/plan.hpp"

namespace rig::procedure::testing {

/// result.json's imu_estimates[0] for `captures`; {} (after a test failure) when the
/// recomputation fails or gives no IMU estimate.
inline nlohmann::json estimate_of(const Procedure& p,
                                  const std::map<std::string, CaptureResult>& captures) {
  auto again = recompute_results(p, captures);
  EXPECT_TRUE(again) << (again ? "" : again.error().message());
  if (!again) return {};
  EXPECT_TRUE(again->contains("imu_estimates")) << again->dump(1);
  if (!again->contains("imu_estimates")) return {};
  return (*again)["imu_estimates"][0];
}

/// The value of the estimate's parameter `name` (e.g. "gyro_sf_x").
inline double value(const nlohmann::json& e, const std::string& name) {
  return e["parameters"][name]["value"].get<double>();
}

/// A capture `name` with the table at `axes`: the housing's pose there and its mean, 100
/// samples; the test adds the IMU means.
inline CaptureResult capture_at(const std::string& name, const math::TableGeometry& table,
                                const math::AxisAngles& axes) {
  CaptureResult r;
  r.name = name;
  r.axes = axes;
  r.pose = math::housing_attitude(table, axes);
  r.mean = Eigen::Quaterniond(r.pose);
  r.samples = 100;
  return r;
}

/// The plan of `file` on `limits` with its sigmas, the INS aligned at once: the table's time.
inline Planned plan_aligned_at_once(const std::string& file, const RigLimits& limits) {
  PlanOptions o;
  o.limits = limits;
  o.timing.ins_align_s = 0;
  return plan_file(file, {}, o);
}

/// The plan's predicted sigma of `parameter` of the IMU estimate `result`, or nullptr.
inline const PredictedImuSigma* imu_sigma(const Plan& plan, const std::string& result,
                                          const std::string& parameter) {
  for (const auto& s : plan.imu_sigmas)
    if (s.result == result && s.parameter == parameter) return &s;
  return nullptr;
}

}  // namespace rig::procedure::testing
