// The step readers for the steps that switch, move, wait, capture and ask, and the table
// of all readers by step kind (the others are in loader_steps_results.cpp).
#include <algorithm>
#include <cmath>

#include "rig/base/procedure_path.hpp"
#include "rig/procedure/loader_parser.hpp"

namespace rig::procedure::loader_detail {

namespace {

std::optional<InsCondition> ins_condition(const std::string& text) {
  if (text == "booted") return InsCondition::booted;
  if (text == "operational") return InsCondition::operational;
  if (text == "aligned") return InsCondition::aligned;
  return std::nullopt;
}

}  // namespace

const std::array<Parser::ReaderEntry, kStepKinds.size()>& Parser::readers() {
  // In the order of kStepKinds (checked below), so a kind's reader is found by its name.
  static constexpr std::array<ReaderEntry, kStepKinds.size()> kReaders = {{
      {kStepKindOf<PowerStep>, &Parser::read_switch<PowerStep>},
      {kStepKindOf<DrivesStep>, &Parser::read_switch<DrivesStep>},
      {kStepKindOf<WaitInsStep>, &Parser::read_wait_ins},
      {kStepKindOf<MoveStep>, &Parser::read_move},
      {kStepKindOf<SettleStep>, &Parser::read_settle},
      {kStepKindOf<CaptureStep>, &Parser::read_capture},
      {kStepKindOf<ComputeStep>, &Parser::read_compute},
      {kStepKindOf<EstimateStep>, &Parser::read_estimate},
      {kStepKindOf<UploadStep>, &Parser::read_upload},
      {kStepKindOf<PowerCycleStep>, &Parser::read_power_cycle},
      {kStepKindOf<VerifyStep>, &Parser::read_verify},
      {kStepKindOf<ReportStep>, &Parser::read_report},
      {kStepKindOf<PromptStep>, &Parser::read_prompt},
  }};
  static_assert(
      [] {
        for (std::size_t i = 0; i < kStepKinds.size(); ++i)
          if (kReaders[i].kind != kStepKinds[i]) return false;
        return true;
      }(),
      "one reader per step kind, in the order of kStepKinds");
  return kReaders;
}

std::optional<StepAction> Parser::parse_action(const std::string& kind, const Body& body,
                                               std::string& label) {
  label = kind;
  for (const auto& r : readers())
    if (r.kind == kind) return (this->*r.read)(kind, body, label);
  return std::nullopt;  // not reached: add_step reads known kinds only
}

// power and drives: {on: bool}, labelled "power on", "drives off".
template <class S>
std::optional<StepAction> Parser::read_switch(const std::string& w, const Body& body,
                                              std::string& label) {
  check_keys(body, w, {"on"});
  S s;
  if (auto n = need(body, "on", w); n.IsDefined())
    if (auto v = as_bool(n, w + ": on")) s.on = *v;
  label = w + (s.on ? " on" : " off");
  return s;
}

std::optional<StepAction> Parser::read_wait_ins(const std::string& w, const Body& body,
                                                std::string& label) {
  check_keys(body, w, {"until", "timeout_s"});
  WaitInsStep s;
  if (auto u = need_string(body, "until", w)) {
    if (auto c = ins_condition(*u)) {
      s.until = *c;
      label = "wait_ins " + *u;
    } else {
      error(body["until"],
            w + ": until " + shown_text(*u, 64) + " is not one of booted, operational, aligned");
    }
  }
  if (auto t = opt_seconds(body, "timeout_s", w)) s.timeout = *t;
  return s;
}

std::optional<StepAction> Parser::read_move(const std::string& w, const Body& body,
                                            std::string& label) {
  check_keys(body, w, {"pose", "axes", "speed_dps", "accel_dps2", "timeout_s"});
  MoveStep s;
  const auto pose = optional(body, "pose");
  const auto axes = optional(body, "axes");
  if (pose.IsDefined() == axes.IsDefined()) {
    error(body, w + ": give exactly one of 'pose: {roll, pitch, heading}' and "
                    "'axes: {inner, middle, outer}'");
  } else {
    // The numbers as YAML gives them, then the table's one rule for targets.
    const bool is_pose = pose.IsDefined();
    const YAML::Node& target = is_pose ? pose : axes;
    const std::string what = w + (is_pose ? ": pose" : ": axes");
    if (is_pose) {
      if (auto e = read_pose(target, what)) s.pose = *e, label = "move pose " + pose_text(*e);
    } else if (auto values = target_values(target, what)) {
      if (auto a = table::axes_from(*values); !a) {
        error(target, what + ": " + a.error().message());
      } else {
        s.axes = *a;
        label = "move axes inner " + number_text::significant(a->inner_deg, 12) + " middle " +
                number_text::significant(a->middle_deg, 12) + " outer " +
                number_text::significant(a->outer_deg, 12);
      }
    }
  }
  s.options.speed_dps = opt_number(body, "speed_dps", w);
  s.options.accel_dps2 = opt_number(body, "accel_dps2", w);
  s.speed_parameter = whole_reference(optional(body, "speed_dps"));
  s.accel_parameter = whole_reference(optional(body, "accel_dps2"));
  if (auto t = opt_seconds(body, "timeout_s", w)) s.options.timeout = *t;
  return s;
}

std::optional<StepAction> Parser::read_settle(const std::string& w, const Body& body,
                                              std::string& /*label*/) {
  check_keys(body, w, {"spread_deg", "window_s", "timeout_s", "stale_after_s", "frozen_after_s"});
  SettleStep s;
  if (auto v = opt_number(body, "spread_deg", w)) s.options.spread_deg = *v;
  if (auto t = opt_seconds(body, "window_s", w)) s.options.window = *t;
  if (auto t = opt_seconds(body, "timeout_s", w)) s.options.timeout = *t;
  if (auto t = opt_seconds(body, "stale_after_s", w)) s.options.stale_after = *t;
  if (auto t = opt_seconds_or_off(body, "frozen_after_s", w)) s.options.frozen_after = *t;
  return s;
}

std::optional<StepAction> Parser::read_capture(const std::string& w, const Body& body,
                                               std::string& label) {
  check_keys(
      body, w,
      {"name", "duration_s", "until_sigma_deg", "max_s", "min_s", "max_lost_fraction",
       "max_spread_deg", "stale_after_s", "frozen_after_s", "require_aligned", "imu", "rotate"});
  CaptureStep s;
  if (auto n = need_string(body, "name", w)) {
    s.options.name = *n;
    if (auto named = check_capture_name(*n); !named)
      error(body["name"], w + ": " + named.error().message());
  }
  if (auto r = optional(body, "rotate"); r.IsDefined())
    parse_rotation(body, r, w, s.options);
  else
    parse_capture_length(body, w, s.options);
  if (auto v = opt_number(body, "max_lost_fraction", w)) s.options.max_lost_fraction = *v;
  if (auto v = opt_number(body, "max_spread_deg", w)) s.max_spread_deg = *v;
  if (auto t = opt_seconds(body, "stale_after_s", w)) s.options.stale_after = *t;
  if (auto t = opt_seconds_or_off(body, "frozen_after_s", w)) s.options.frozen_after = *t;
  if (auto b = optional(body, "require_aligned"); b.IsDefined())
    if (auto v = as_bool(b, w + ": require_aligned")) s.options.require_aligned = *v;
  if (auto b = optional(body, "imu"); b.IsDefined())
    if (auto v = as_bool(b, w + ": imu")) s.options.imu = *v;
  if (s.options.rotate && !s.options.imu)
    error(body["rotate"], w + ": rotate averages the raw IMU stream: give the capture imu: true");
  label = "capture " + s.options.name;
  return s;
}

std::optional<StepAction> Parser::read_power_cycle(const std::string& w, const Body& body,
                                                   std::string& label) {
  check_keys(body, w, {"off_s", "boot_timeout_s"});
  PowerCycleStep s;
  if (auto t = opt_seconds(body, "off_s", w)) s.off = *t;
  if (auto t = opt_seconds(body, "boot_timeout_s", w)) s.boot_timeout = *t;
  label = "power_cycle";
  return s;
}

std::optional<StepAction> Parser::read_prompt(const std::string& w, const Body& body,
                                              std::string& label) {
  check_keys(body, w,
             {"text", "picture", "timeout_s", "expected_s", "fixture", "pose", "tolerance_deg",
              "max_prompts"});
  PromptStep s;
  if (auto f = optional(body, "fixture"); f.IsDefined()) {
    FixtureCheck check;
    if (auto name = as_string(f, w + ": fixture")) check.fixture = *name;
    if (auto pose = need(body, "pose", w + " on fixture " + shown_text(check.fixture, 64));
        pose.IsDefined())
      if (auto e = read_pose(pose, w + ": pose")) check.pose = *e;
    if (auto t = opt_number(body, "tolerance_deg", w)) {
      if (!(*t > 0 && *t <= 90))
        error(body["tolerance_deg"], w + ": tolerance_deg " + number_text::significant(*t, 6) +
                                         " must be above 0 and at most 90 deg");
      else
        check.tolerance_deg = *t;
    }
    if (auto n = opt_number(body, "max_prompts", w)) {
      if (!(*n >= 1 && *n <= 100 && std::floor(*n) == *n))
        error(body["max_prompts"], w + ": max_prompts must be a whole number 1..100");
      else
        check.max_prompts = static_cast<int>(*n);
    }
    label = "prompt " + check.fixture + " " + pose_text(check.pose);
    s.fixture = std::move(check);
  } else {
    for (const char* key : {"pose", "tolerance_deg", "max_prompts"})
      if (body.has(key))
        error(body[key], w + ": " + key + " belongs to a prompt on a fixture (give fixture: NAME)");
  }
  if (auto t = need_string(body, "text", w)) {
    if (t->size() > kMaxPromptTextBytes)
      error(body["text"], w + ": text is " + std::to_string(t->size()) + " bytes, more than " +
                              std::to_string(kMaxPromptTextBytes) +
                              ": say what to do in a few sentences, a picture shows the rest");
    else
      s.text = *t;
  }
  if (auto p = optional(body, "picture"); p.IsDefined())
    if (auto name = as_string(p, w + ": picture")) {
      s.picture = *name;
      if (auto file = resolve_procedure_picture(file_, *name); !file)
        error(p, w + ": " + file.error().message());
      else
        s.picture_path = file->string();
    }
  if (auto t = opt_seconds(body, "timeout_s", w)) {
    if (*t > kMaxPromptTimeout)
      error(body["timeout_s"], w + ": timeout_s " + number_text::significant(t->count(), 12) +
                                   " s is more than " +
                                   number_text::significant(kMaxPromptTimeout.count(), 12) +
                                   " s (a day): a run does not wait longer for its operator");
    else
      s.timeout = *t;
  }
  if (auto e = opt_seconds(body, "expected_s", w)) {
    if (*e > s.timeout)
      error(body["expected_s"], w + ": expected_s " + number_text::significant(e->count(), 12) +
                                    " s is more than its timeout_s " +
                                    number_text::significant(s.timeout.count(), 12) +
                                    " s: the prompt would time out before the operator is done");
    else
      s.expected = *e;
  }
  return s;
}

}  // namespace rig::procedure::loader_detail
