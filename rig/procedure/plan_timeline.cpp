#include <algorithm>
#include <cmath>
#include <cstdio>

#include "rig/math/attitude.hpp"
#include "rig/procedure/plan_parts.hpp"

namespace rig::procedure {

namespace plan_detail {

std::string fmt(const char* format, double a) {
  char text[64];
  std::snprintf(text, sizeof text, format, a);
  return text;
}

std::string fmt(const char* format, double a, double b) {
  char text[96];
  std::snprintf(text, sizeof text, format, a, b);
  return text;
}

namespace {

double axis_value(const math::AxisAngles& a, int k) {
  return k == 0 ? a.inner_deg : k == 1 ? a.middle_deg : a.outer_deg;
}

bool continuous(const RigLimits& limits, int k) {
  return !limits.travel[k].min_deg && !limits.travel[k].max_deg;
}
const char* kAxisNames[3] = {"inner", "middle", "outer"};

}  // namespace

Result<math::AxisAngles> move_target(const MoveStep& m, const RigLimits& limits) {
  math::AxisAngles target;
  if (m.axes) {
    target = *m.axes;
  } else if (m.pose) {
    auto axes = math::axes_for_housing_attitude(limits.geometry, math::dcm_from_euler(*m.pose));
    if (!axes) return axes.error();
    target = *axes;
  }
  if (limits.geometry.axes == 2) target.middle_deg = 0;
  return target;
}

MoveTime move_time(const math::AxisAngles& from, const math::AxisAngles& to, double speed,
                   double accel, const RigLimits& limits) {
  MoveTime t;
  for (int k = 0; k < 3; ++k) {
    if (k == 1 && limits.geometry.axes == 2) continue;
    const double d = axis_travel_deg(axis_value(from, k), axis_value(to, k), continuous(limits, k));
    const double s = move_time_s(d, speed, accel);
    if (d > 1e-9 && s > t.profile_s) t = {s, k, d};
  }
  return t;
}

math::AxisAngles reported(const math::AxisAngles& a, const RigLimits& limits) {
  math::AxisAngles r = a;
  if (continuous(limits, 0)) r.inner_deg = math::wrap_180(r.inner_deg);
  if (continuous(limits, 1)) r.middle_deg = math::wrap_180(r.middle_deg);
  if (continuous(limits, 2)) r.outer_deg = math::wrap_180(r.outer_deg);
  return r;
}

bool switches_ins_on_first(const Procedure& p) {
  for (auto phase : {Phase::setup, Phase::main, Phase::teardown})
    for (const auto& s : p.steps(phase)) {
      if (const auto* power = std::get_if<PowerStep>(&s.action)) return power->on;
      if (std::holds_alternative<UploadStep>(s.action) ||
          std::holds_alternative<PowerCycleStep>(s.action) ||
          std::holds_alternative<WaitInsStep>(s.action) ||
          std::holds_alternative<CaptureStep>(s.action))
        return false;
    }
  return false;
}

double speed_of(const MoveStep& m, const RigLimits& l) {
  return m.options.speed_dps.value_or(l.move_speed_dps);
}
double accel_of(const MoveStep& m, const RigLimits& l) {
  return m.options.accel_dps2.value_or(l.move_accel_dps2);
}

// One step on the timeline: how long it takes, what it does to the table and the INS.
double advance(Timeline& tl, const Step& step, std::string& detail, std::vector<std::string>& notes,
               const std::string& label) {
  const auto& o = tl.options;
  return std::visit(
      [&](const auto& s) -> double {
        using T = std::decay_t<decltype(s)>;
        if constexpr (std::is_same_v<T, PowerStep>) {
          if (s.on && !tl.powered) tl.boot_at(tl.t + o.timing.ins_boot_s), detail = "INS boots";
          if (!s.on) tl.powered = false, tl.booted_at = tl.aligned_at = kInf;
          return 0.0;
        } else if constexpr (std::is_same_v<T, WaitInsStep>) {
          if (!tl.powered) {
            notes.push_back(label + ": the INS is off: this wait times out and the step fails");
            tl.failed = true;
            return s.timeout.count();
          }
          const double until = s.until == InsCondition::aligned ? tl.aligned_at : tl.booted_at;
          const double wait = std::max(0.0, until - tl.t);
          if (wait > s.timeout.count()) {
            notes.push_back(label + fmt(": the INS needs %.1f s, more than the timeout %.0f s: "
                                        "the step fails",
                                        wait, s.timeout.count()));
            tl.failed = true;
            return s.timeout.count();
          }
          detail =
              wait > 0 ? (s.until == InsCondition::aligned ? "INS aligning" : "INS booting") : "";
          return wait;
        } else if constexpr (std::is_same_v<T, MoveStep>) {
          auto target = move_target(s, o.limits);
          if (!target) {
            notes.push_back(label + ": " + target.error().message());
            return 0.0;
          }
          const auto m =
              move_time(tl.axes, *target, speed_of(s, o.limits), accel_of(s, o.limits), o.limits);
          tl.axes = reported(*target, o.limits);
          if (m.slowest < 0) {
            detail = "already there";
          } else {
            detail = std::string(kAxisNames[m.slowest]) +
                     fmt(" %.1f deg: %.2f s", m.distance_deg, m.profile_s) +
                     fmt(" + %.2f s in position", o.timing.in_position_s);
            // Motion before the INS aligned restarts its alignment.
            if (tl.powered && tl.aligned_at > tl.t)
              tl.aligned_at = std::max(tl.booted_at, tl.t + m.profile_s) + o.timing.ins_align_s;
          }
          return m.profile_s + o.timing.in_position_s;
        } else if constexpr (std::is_same_v<T, SettleStep>) {
          const double wait = std::max(s.options.window.count(), tl.aligned_at - tl.t);
          if (wait > s.options.timeout.count()) {
            notes.push_back(label + fmt(": the INS aligns in %.1f s, after the settle's timeout "
                                        "%.0f s: the step fails",
                                        wait, s.options.timeout.count()));
            tl.failed = true;
            return s.options.timeout.count();
          }
          return wait;
        } else if constexpr (std::is_same_v<T, CaptureStep>) {
          if (!s.options.rotate) return s.options.duration.count();
          // Spin up, settle at the rate, whole revolutions, brake; the axis stops where the
          // turning left it.
          const auto& r = *s.options.rotate;
          const double accel = r.accel_dps2.value_or(o.limits.move_accel_dps2);
          const double ramp = std::abs(r.rate_dps) / accel;
          const double at_rate = r.settle.count() + r.window().count();
          double* angle[3] = {&tl.axes.inner_deg, &tl.axes.middle_deg, &tl.axes.outer_deg};
          double& turning = *angle[static_cast<int>(r.axis)];
          turning = math::wrap_180(turning + r.rate_dps * (ramp + at_rate));
          detail = std::string(kAxisNames[static_cast<int>(r.axis)]) +
                   fmt(" axis at %.1f deg/s", r.rate_dps) +
                   fmt(": %.1f s at the rate, %.1f s spin-up and stop", at_rate, 2 * ramp);
          return 2 * ramp + at_rate;
        } else if constexpr (std::is_same_v<T, PromptStep>) {
          // Operator time: the table stands, so an aligning INS keeps aligning meanwhile.
          detail = s.expected ? fmt("operator, expected %.0f s", s.expected->count())
                              : fmt("operator, assumed %.0f s (the step gives no expected_s)",
                                    kDefaultPromptExpected.count());
          return s.expected.value_or(kDefaultPromptExpected).count();
        } else if constexpr (std::is_same_v<T, UploadStep> || std::is_same_v<T, PowerCycleStep>) {
          const double took = s.off.count() + o.timing.ins_boot_s;
          tl.boot_at(tl.t + took);
          detail = fmt("re-power: %.1f s off + %.1f s boot", s.off.count(), o.timing.ins_boot_s);
          return took;
        } else {
          return 0.0;
        }
      },
      step.action);
}

std::string label_of(Phase phase, std::size_t index) {
  return std::string(to_string(phase)) + "/" + std::to_string(index);
}

Timing time_of(const Procedure& p, const PlanOptions& o) {
  Timing out;
  Timeline tl(o);
  tl.axes = reported(o.start_axes, o.limits);
  if (switches_ins_on_first(p)) tl.powered = false, tl.booted_at = tl.aligned_at = kInf;
  std::string stopped_at;  // like the engine: a failing step stops setup/main, teardown runs
  for (auto phase : {Phase::setup, Phase::main, Phase::teardown}) {
    const auto& steps = p.steps(phase);
    for (std::size_t i = 0; i < steps.size(); ++i) {
      PlannedStep ps;
      ps.phase = phase;
      ps.index = i;
      ps.name = steps[i].name;
      ps.kind = std::string(steps[i].kind());
      ps.where = steps[i].where;
      ps.start_s = tl.t;
      if (!stopped_at.empty() && phase != Phase::teardown) {
        ps.detail = "skipped: the run stops at " + stopped_at;
        out.steps.push_back(std::move(ps));
        continue;
      }
      tl.failed = false;
      ps.duration_s = advance(tl, steps[i], ps.detail, out.notes, label_of(phase, i));
      if (tl.failed && phase != Phase::teardown &&
          steps[i].stop_on_failure.value_or(p.stop_on_failure))
        stopped_at = label_of(phase, i);
      tl.t += ps.duration_s;
      const auto& a = steps[i].action;
      (std::holds_alternative<MoveStep>(a) ? out.move
       : std::holds_alternative<WaitInsStep>(a) || std::holds_alternative<UploadStep>(a) ||
               std::holds_alternative<PowerCycleStep>(a)
           ? out.ins
       : std::holds_alternative<SettleStep>(a)  ? out.settle
       : std::holds_alternative<CaptureStep>(a) ? out.capture
       : std::holds_alternative<PromptStep>(a)  ? out.operator_time
                                                : out.other) += ps.duration_s;
      if (std::holds_alternative<PromptStep>(a)) ++out.prompts;
      out.steps.push_back(std::move(ps));
    }
  }
  out.total = tl.t;
  return out;
}

}  // namespace plan_detail

double move_time_s(double distance_deg, double speed_dps, double accel_dps2) {
  const double d = std::abs(distance_deg);
  if (!(d > 0)) return 0;
  if (!(speed_dps > 0) || !(accel_dps2 > 0) || !std::isfinite(d)) return plan_detail::kInf;
  if (d >= speed_dps * speed_dps / accel_dps2) return d / speed_dps + speed_dps / accel_dps2;
  return 2 * std::sqrt(d / accel_dps2);
}

double axis_travel_deg(double from_deg, double to_deg, bool continuous_axis) {
  if (continuous_axis) return std::abs(math::wrap_180(to_deg - from_deg));
  return std::abs(to_deg - from_deg);
}

}  // namespace rig::procedure
