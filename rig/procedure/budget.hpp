#pragma once
// The uncertainty budget of a run's results: how much of each method's 1-sigma comes from the
// accelerometer bias, the gyro bias, the noise (INS attitude output, accelerometer white noise,
// gyro angle random walk), the table's pose knowledge, and the second-order term of the
// level reversal (method 2: the yaw it cannot see times the axis it reads, with the yaw inside
// the misalignment limit; its share is "second_order").
//
// Every term of the uncertainty model (rig/math/methods.hpp) enters as a variance that is a sum
// of the sources' squares, so a source's share is the method's uncertainty recomputed with that
// source alone in the sensor spec (the others zero): the shares add in quadrature to the
// combined 1-sigma. The recomputation is `recompute_results` on the run's captures, the same
// computation the run and `rigctl replay` do. Expanded uncertainty: k = 2 times the combined.
//
// Worked example:
//
//   auto budget = rig::procedure::uncertainty_budget(procedure, captures, options);
//   // (*budget)["methods"]["m1"]["roll"] ==
//   //   {"accel_bias": 0.0057, "gyro_bias": 0.0, "noise": 0.0004, "table_pose": 0.003,
//   //    "second_order": 0.0, "combined": 0.0065, "expanded": 0.0130}
//   // (*budget)["k"] == 2, (*budget)["sources"]: the spec values each source was taken from
#include <map>
#include <nlohmann/json.hpp>
#include <string>

#include "rig/base/result.hpp"
#include "rig/procedure/engine.hpp"

namespace rig::procedure {

/// Coverage factor of the expanded uncertainty on certificates and in result.json.
inline constexpr double kCoverageFactor = 2;

/// The budget of every result of `procedure` computed from `captures` with `options.sensor`:
/// {"k": 2, "sources": {...}, "methods": {name: {axis: {accel_bias, gyro_bias, noise,
/// table_pose, second_order, combined, expanded}}}} (an axis the method does not observe is
/// absent). Errors as `recompute_results`.
Result<nlohmann::json> uncertainty_budget(const Procedure& procedure,
                                          const std::map<std::string, CaptureResult>& captures,
                                          const RunOptions& options);

}  // namespace rig::procedure
