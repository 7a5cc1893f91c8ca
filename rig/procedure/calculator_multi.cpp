#include <cmath>

#include "rig/procedure/calculator.hpp"

namespace rig::procedure {

void Calculator::estimate(const EstimateStep& s, StepRecord& rec) {
  for (const auto& name : s.captures)
    if (!need(name, rec)) return;
  rec.outcome = StepOutcome::error;
  rec.message = "the multi-pose estimator is not in this build yet";
}

void Calculator::compare(const std::vector<std::string>& names) {
  compared_ = true;
  record_.comparison.clear();
  auto diff = [&](const std::optional<double>& a, const std::optional<double>& b,
                  const std::optional<double>& ua, const std::optional<double>& ub,
                  std::optional<double>& d, std::optional<double>& bound) {
    if (!a || !b) return true;
    d = *a - *b;
    bound = std::max(options_.comparison_floor_deg,
                     options_.comparison_sigma * std::hypot(ua.value_or(0), ub.value_or(0)));
    return std::abs(*d) <= *bound;
  };
  for (std::size_t i = 0; i < names.size(); ++i)
    for (std::size_t j = i + 1; j < names.size(); ++j) {
      const auto* a = record_.result(names[i]);
      const auto* b = record_.result(names[j]);
      if (!a || !b) continue;
      ComparisonRecord c;
      c.a = a->name;
      c.b = b->name;
      const auto &ma = a->result.misalignment_deg, &mb = b->result.misalignment_deg;
      const auto &ua = a->result.uncertainty_deg, &ub = b->result.uncertainty_deg;
      c.agree = diff(ma.roll, mb.roll, ua.roll, ub.roll, c.difference_deg.roll, c.bound_deg.roll);
      c.agree =
          diff(ma.pitch, mb.pitch, ua.pitch, ub.pitch, c.difference_deg.pitch, c.bound_deg.pitch) &&
          c.agree;
      c.agree =
          diff(ma.yaw, mb.yaw, ua.yaw, ub.yaw, c.difference_deg.yaw, c.bound_deg.yaw) && c.agree;
      record_.comparison.push_back(c);
    }
}

}  // namespace rig::procedure
