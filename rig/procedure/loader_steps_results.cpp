// The step readers for the steps that compute, estimate, write to the INS, verify and
// report (the table of all readers is in loader_steps.cpp).
#include <algorithm>
#include <cmath>

#include "rig/base/procedure_path.hpp"
#include "rig/procedure/loader_parser.hpp"

namespace rig::procedure::loader_detail {

namespace {

std::optional<Method> method_named(const std::string& text) {
  for (auto m : {Method::rate_table, Method::level_reversal, Method::standing_reversal,
                 Method::roll_reversal})
    if (to_string(m) == text) return m;
  return std::nullopt;
}

}  // namespace

std::optional<StepAction> Parser::read_compute(const std::string& w, const Body& body,
                                               std::string& label) {
  check_keys(body, w, {"method", "name", "capture", "before", "after", "x_up"});
  ComputeStep s;
  if (auto n = need_string(body, "name", w)) s.name = *n;
  if (auto m = need_string(body, "method", w)) {
    if (auto parsed = method_named(*m)) {
      s.method = *parsed;
      if (s.method == Method::rate_table) {
        if (auto c = need_string(body, "capture", w + " " + *m)) s.capture = *c;
        for (const char* k : {"before", "after", "x_up"})
          if (optional(body, k).IsDefined())
            error(body[k], w + ": '" + k + "' does not apply to rate-table (it takes 'capture')");
      } else {
        if (auto c = need_string(body, "before", w + " " + *m)) s.before = *c;
        if (auto c = need_string(body, "after", w + " " + *m)) s.after = *c;
        if (optional(body, "capture").IsDefined())
          error(body["capture"],
                w + ": 'capture' does not apply to " + *m + " (it takes 'before' and 'after')");
        if (auto x = optional(body, "x_up"); x.IsDefined()) {
          if (s.method != Method::standing_reversal)
            error(x, w + ": 'x_up' applies to standing-reversal only");
          else if (auto v = as_bool(x, w + ": x_up"))
            s.x_up = *v;
        }
      }
    } else {
      error(body["method"], w + ": unknown method " + shown_text(*m, 64) +
                                "; methods: rate-table, level-reversal, standing-reversal, "
                                "roll-reversal");
    }
  }
  label = "compute " + s.name;
  return s;
}

std::optional<StepAction> Parser::read_estimate(const std::string& w, const Body& body,
                                                std::string& label) {
  check_keys(body, w, {"name", "captures", "model", "tolerance", "max_residual_sigma"});
  EstimateStep s;
  if (auto n = need_string(body, "name", w)) s.name = *n;
  if (auto c = need(body, "captures", w); c.IsDefined())
    if (auto list = as_string_list(c, w + ": captures")) s.captures = *list;
  if (auto m = optional(body, "model"); m.IsDefined()) {
    if (auto text = as_string(m, w + ": model")) {
      if (*text == to_string(EstimateModel::imu_multiposition))
        s.model = EstimateModel::imu_multiposition;
      else if (*text == to_string(EstimateModel::gyro_rate_transfer))
        s.model = EstimateModel::gyro_rate_transfer;
      else if (*text != to_string(EstimateModel::misalignment))
        error(m, w + ": unknown model '" + *text +
                     "'; models: misalignment (the default), imu-multiposition, "
                     "gyro-rate-transfer");
    }
  }
  const bool imu = is_imu_model(s.model);
  const std::string groups = capped_list(kImuToleranceGroups, 20);
  if (auto t = optional(body, "tolerance"); t.IsDefined()) {
    if (!imu) {
      error(t, w + ": 'tolerance' applies to the models imu-multiposition and "
                   "gyro-rate-transfer only");
    } else if (!t.IsMap()) {
      error(t, w + ": tolerance must be a map of group: limit (" + groups + ")");
    } else {
      read_estimate_tolerance(w, t, s);
    }
  }
  if (auto r = optional(body, "max_residual_sigma"); r.IsDefined()) {
    if (!imu)
      error(r, w + ": 'max_residual_sigma' applies to the models imu-multiposition and "
                   "gyro-rate-transfer only");
    else if (auto v = as_number(r, w + ": max_residual_sigma"); v && !(*v > 0))
      error(r, w + ": max_residual_sigma must be above 0");
    else if (v)
      s.max_residual_sigma = *v;
  }
  label = "estimate " + s.name;
  return s;
}

// An IMU estimate's tolerance: {group: limit} over kImuToleranceGroups.
void Parser::read_estimate_tolerance(const std::string& w, const YAML::Node& t, EstimateStep& s) {
  const std::string groups = capped_list(kImuToleranceGroups, 20);
  for (auto it = t.begin(); it != t.end(); ++it) {
    const auto key = it->first.Scalar();
    if (std::find(kImuToleranceGroups.begin(), kImuToleranceGroups.end(), key) ==
        kImuToleranceGroups.end()) {
      error(it->first, w + ": tolerance: unknown group '" + key + "'; groups: " + groups);
      continue;
    }
    if (auto v = as_number(it->second, w + ": tolerance " + key)) {
      if (!(*v > 0))
        error(it->second, w + ": tolerance " + key + " must be above 0");
      else
        s.tolerance[key] = *v;
    }
  }
}

// An upload's blocks: {gyro: {values: [..], enabled: true}, ...}, each checked against its
// block's ranges.
void Parser::read_upload_blocks(const std::string& w, const YAML::Node& b, UploadStep& s) {
  for (auto it = b.begin(); it != b.end(); ++it) {
    const std::string key = it->first.Scalar();
    const auto* block = ins::parameter_block(key);
    if (!block || key == "misalignment") {
      error(it->first, w + ": blocks: unknown block '" + key + "'; blocks: gyro, accel");
      continue;
    }
    const std::string what = w + ": blocks: " + key;
    if (!check_map(it->second, what)) continue;
    check_keys(it->second, what, {"values", "enabled"});
    BlockWrite bw{key, ins::default_values(*block)};
    const auto values = optional(it->second, "values");
    if (!values.IsSequence() || values.size() != block->fields.size()) {
      error(values.IsDefined() ? values : it->second,
            what + ": values must be a list of the block's " +
                std::to_string(block->fields.size()) + " wire integers");
      continue;
    }
    for (std::size_t i = 0; i < values.size(); ++i)
      if (auto v = as_number(values[i], what + ": values")) {
        if (*v != std::floor(*v) || std::abs(*v) > 2147483647.0)
          error(values[i], what + ": values must be 32-bit integers");
        else
          bw.values.values[i] = static_cast<std::int32_t>(*v);
      }
    if (auto e = optional(it->second, "enabled"); e.IsDefined()) {
      if (auto v = as_bool(e, what + ": enabled")) bw.values.enabled = *v;
    } else {
      error(it->second, what + ": missing required key 'enabled'");
    }
    if (auto problem = ins::range_problem(*block, bw.values)) error(values, what + ": " + *problem);
    s.blocks.push_back(std::move(bw));
  }
}

std::optional<StepAction> Parser::read_upload(const std::string& w, const Body& body,
                                              std::string& label) {
  check_keys(
      body, w,
      {"from", "disable", "sensors", "set", "blocks", "off_s", "boot_timeout_s", "limit_deg"});
  UploadStep s;
  if (auto d = optional(body, "disable"); d.IsDefined())
    if (auto v = as_bool(d, w + ": disable")) s.disable = *v;
  if (auto d = optional(body, "sensors"); d.IsDefined()) {
    if (!s.disable)
      error(d, w + ": 'sensors' applies with disable: true (the sensor calibrations neutral too)");
    else if (auto v = as_bool(d, w + ": sensors"))
      s.disable_sensors = *v;
  }
  // Blocks written as given, {gyro: {values: [..], enabled: true}, ...}: what ins.restore
  // writes back (the wire integers a session recorded).
  if (auto b = optional(body, "blocks"); b.IsDefined() && check_map(b, w + ": blocks")) {
    if (s.disable) error(b, w + ": give 'blocks' or 'disable: true', not both");
    read_upload_blocks(w, b, s);
  }
  const auto set = optional(body, "set");
  if (set.IsDefined()) {
    if (s.disable)
      error(set, w + ": give one of 'from: <result>', 'set: {roll, pitch, yaw, enabled}' and "
                     "'disable: true'");
    if (check_map(set, w + ": set")) {
      check_keys(set, w + ": set", {"roll", "pitch", "yaw", "enabled"});
      ins::ParameterSet values;
      values.roll_deg = need_number(set, "roll", w + ": set").value_or(0);
      values.pitch_deg = need_number(set, "pitch", w + ": set").value_or(0);
      values.yaw_deg = need_number(set, "yaw", w + ": set").value_or(0);
      if (auto e = optional(set, "enabled"); e.IsDefined()) {
        if (auto v = as_bool(e, w + ": set: enabled")) values.enabled = *v;
      } else {
        values.enabled = true;
      }
      s.set = values;
    }
    if (auto f = optional(body, "from"); f.IsDefined())
      if (auto label = as_string(f, w + ": from")) s.from = *label;
  } else if (s.disable) {
    if (optional(body, "from").IsDefined())
      error(body["from"], w + ": give either 'from: <result>' or 'disable: true', not both");
  } else if (!s.blocks.empty()) {
    if (auto f = optional(body, "from"); f.IsDefined())
      if (auto label = as_string(f, w + ": from")) s.from = *label;
  } else if (auto f = need_string(body, "from", w)) {
    s.from = *f;
  }
  if (auto t = opt_seconds(body, "off_s", w)) s.off = *t;
  if (auto t = opt_seconds(body, "boot_timeout_s", w)) s.boot_timeout = *t;
  s.limit_deg = opt_number(body, "limit_deg", w);
  label = s.disable                    ? "upload disable"
          : s.set || !s.blocks.empty() ? "upload set"
                                       : "upload " + s.from;
  return s;
}

std::optional<StepAction> Parser::read_verify(const std::string& w, const Body& body,
                                              std::string& label) {
  check_keys(body, w, {"name", "capture", "tolerance_deg"});
  VerifyStep s;
  if (auto n = need_string(body, "name", w)) s.name = *n;
  if (auto c = need_string(body, "capture", w)) s.capture = *c;
  if (auto t = optional(body, "tolerance_deg"); t.IsDefined()) {
    auto resolved = resolve(t, w + ": tolerance_deg");
    if (resolved && resolved->IsScalar()) {
      if (auto v = as_number(t, w + ": tolerance_deg"))
        s.tolerance_deg = Eigen::Vector3d::Constant(*v);
    } else if (resolved && check_map(t, w + ": tolerance_deg")) {
      check_keys(t, w + ": tolerance_deg", {"roll", "pitch", "yaw"});
      auto r = need_number(t, "roll", w + ": tolerance_deg");
      auto p = need_number(t, "pitch", w + ": tolerance_deg");
      auto y = need_number(t, "yaw", w + ": tolerance_deg");
      if (r && p && y) s.tolerance_deg = Eigen::Vector3d(*r, *p, *y);
    }
  }
  label = "verify " + s.name;
  return s;
}

std::optional<StepAction> Parser::read_report(const std::string& w, const Body& body,
                                              std::string& /*label*/) {
  check_keys(body, w, {"compare", "final"});
  ReportStep s;
  if (auto c = optional(body, "compare"); c.IsDefined())
    if (auto list = as_string_list(c, w + ": compare")) s.compare = *list;
  if (auto f = optional(body, "final"); f.IsDefined())
    if (auto v = as_string(f, w + ": final")) s.final_name = *v;
  return s;
}

}  // namespace rig::procedure::loader_detail
