#pragma once
// Cross-check between methods (docs/methods.md §5): pairwise, per axis, like a lab's
// method-comparison table.
//
// For two MethodResults a and b and each axis both observe:
//   difference = a - b (canonical sign, degrees)
//   combined_uncertainty = k * sqrt(u_a^2 + u_b^2)   (root-sum-square of the 1-sigma values,
//                                                     expanded by the coverage factor k;
//                                                     default k = 2, about 95 % for Gaussian
//                                                     errors)
//   agree = |difference| <= combined_uncertainty
// An axis absent in either result (unobservable) is absent in the comparison. The two results'
// errors are taken as independent (different captures); a shared error such as the same
// accelerometer bias in both would make this bound conservative or optimistic, state which in
// the report.
//
// Worked example:
//
//   auto c = rig::math::compare(rate_table_result, level_reversal_result);
//   // c.roll->difference_deg == 0.004, c.roll->combined_uncertainty_deg == 0.016,
//   // c.roll->agree == true; c.yaw absent (the level reversal does not see yaw)
#include <optional>
#include <string>
#include <vector>

#include "rig/math/methods.hpp"

namespace rig::math {

struct AxisComparison {
  double difference_deg = 0;            ///< a - b
  double combined_uncertainty_deg = 0;  ///< k * rss(u_a, u_b)
  bool agree = false;
};

struct MethodComparison {
  std::string method_a, method_b;
  double k = 2.0;
  std::optional<AxisComparison> roll, pitch, yaw;
};

MethodComparison compare(const MethodResult& a, const MethodResult& b, double k = 2.0);

/// Every pair (i < j) of results, in input order.
std::vector<MethodComparison> compare_all(const std::vector<MethodResult>& results, double k = 2.0);

}  // namespace rig::math
