#include "rig/math/comparison.hpp"

#include <cmath>

namespace rig::math {
namespace {

std::optional<AxisComparison> axis(const std::optional<double>& va, const std::optional<double>& ua,
                                   const std::optional<double>& vb, const std::optional<double>& ub,
                                   double k) {
  if (!va || !vb) return std::nullopt;
  AxisComparison c;
  c.difference_deg = *va - *vb;
  c.combined_uncertainty_deg = k * std::hypot(ua.value_or(0.0), ub.value_or(0.0));
  c.agree = std::abs(c.difference_deg) <= c.combined_uncertainty_deg;
  return c;
}

}  // namespace

MethodComparison compare(const MethodResult& a, const MethodResult& b, double k) {
  MethodComparison c;
  c.method_a = a.method;
  c.method_b = b.method;
  c.k = k;
  c.roll = axis(a.misalignment_deg.roll, a.uncertainty_deg.roll, b.misalignment_deg.roll,
                b.uncertainty_deg.roll, k);
  c.pitch = axis(a.misalignment_deg.pitch, a.uncertainty_deg.pitch, b.misalignment_deg.pitch,
                 b.uncertainty_deg.pitch, k);
  c.yaw = axis(a.misalignment_deg.yaw, a.uncertainty_deg.yaw, b.misalignment_deg.yaw,
               b.uncertainty_deg.yaw, k);
  return c;
}

std::vector<MethodComparison> compare_all(const std::vector<MethodResult>& results, double k) {
  std::vector<MethodComparison> out;
  for (std::size_t i = 0; i < results.size(); ++i)
    for (std::size_t j = i + 1; j < results.size(); ++j)
      out.push_back(compare(results[i], results[j], k));
  return out;
}

}  // namespace rig::math
