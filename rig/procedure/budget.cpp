#include "rig/procedure/budget.hpp"

#include <cmath>
#include <utility>
#include <vector>

namespace rig::procedure {

namespace {

using json = nlohmann::json;

// The spec with only the named source kept; the capture and alignment geometry stay.
math::SensorSpec only(const math::SensorSpec& full, const std::string& source) {
  math::SensorSpec s = full;
  s.accel_bias_ug = source == "accel_bias" ? full.accel_bias_ug : 0;
  s.gyro_bias_dph = source == "gyro_bias" ? full.gyro_bias_dph : 0;
  const bool noise = source == "noise";
  s.accel_noise_ug_rthz = noise ? full.accel_noise_ug_rthz : 0;
  s.gyro_arw_deg_rthr = noise ? full.gyro_arw_deg_rthr : 0;
  s.attitude_noise_deg = noise ? full.attitude_noise_deg : 0;
  s.table_pose_sigma_deg = source == "table_pose" ? full.table_pose_sigma_deg : 0;
  s.table_mount_sigma_deg = source == "table_pose" ? full.table_mount_sigma_deg : 0.0;
  return s;
}

}  // namespace

Result<json> uncertainty_budget(const Procedure& procedure,
                                const std::map<std::string, CaptureResult>& captures,
                                const RunOptions& options) {
  const std::vector<std::string> sources = {"accel_bias", "gyro_bias", "noise", "table_pose",
                                            "second_order"};
  auto full = recompute_results(procedure, captures, options);
  if (!full) return full.error();
  std::vector<json> shares;
  for (const auto& source : sources) {
    RunOptions o = options;
    o.sensor = only(options.sensor, source);
    // The reversals' second-order term scales with the bound of the axis they cannot see.
    o.reversal_unobserved_limit_deg =
        source == "second_order"
            ? options.reversal_unobserved_limit_deg.value_or(options.misalignment_limit_deg)
            : 0;
    // The verify tolerance does not enter the budget; fixing it keeps the run's value.
    if (!o.verify_tolerance_deg) o.verify_tolerance_deg = default_verify_tolerance(options.sensor);
    auto part = recompute_results(procedure, captures, o);
    if (!part) return part.error();
    shares.push_back(std::move((*part)["methods"]));
  }
  json methods = json::object();
  const json& all = (*full)["methods"];
  for (auto m = all.begin(); m != all.end(); ++m) {
    json axes = json::object();
    const json& u = m.value()["uncertainty_deg"];
    for (const char* axis : {"roll", "pitch", "yaw"}) {
      if (!u.is_object() || !u.contains(axis) || !u[axis].is_number()) continue;
      json entry;
      for (std::size_t i = 0; i < sources.size(); ++i) {
        const json& v = shares[i][m.key()]["uncertainty_deg"][axis];
        entry[sources[i]] = v.is_number() ? v.get<double>() : 0.0;
      }
      double rss = 0;
      for (const auto& source : sources)
        rss += entry[source].get<double>() * entry[source].get<double>();
      const double combined = u[axis].get<double>();
      entry["combined"] = combined;
      // Equal to combined for the methods; an estimate weighs its poses by the same spec, so
      // its shares need not add up exactly.
      entry["shares_rss"] = std::sqrt(rss);
      entry["expanded"] = kCoverageFactor * combined;
      axes[axis] = std::move(entry);
    }
    methods[m.key()] = std::move(axes);
  }
  const auto& s = options.sensor;
  return json{{"k", kCoverageFactor},
              {"unit", "deg"},
              {"sources",
               {{"accel_bias", {{"accel_bias_ug", s.accel_bias_ug}}},
                {"gyro_bias", {{"gyro_bias_dph", s.gyro_bias_dph}}},
                {"noise",
                 {{"attitude_noise_deg", s.attitude_noise_deg},
                  {"accel_noise_ug_rthz", s.accel_noise_ug_rthz},
                  {"gyro_arw_deg_rthr", s.gyro_arw_deg_rthr},
                  {"sample_rate_hz", s.sample_rate_hz},
                  {"alignment_s", s.alignment_s}}},
                {"table_pose",
                 {{"table_pose_sigma_deg", s.table_pose_sigma_deg},
                  {"table_mount_sigma_deg", s.table_mount_deg()}}},
                {"second_order",
                 {{"unobserved_limit_deg", options.reversal_unobserved_limit_deg.value_or(
                                               options.misalignment_limit_deg)}}}}},
              {"methods", std::move(methods)}};
}

}  // namespace rig::procedure
