#include <algorithm>
#include <set>

#include "rig/math/attitude.hpp"
#include "rig/math/imu_calibration.hpp"
#include "rig/procedure/engine.hpp"
#include "rig/procedure/plan_parts.hpp"

namespace rig::procedure::plan_detail {

namespace {

// The captures a perfect INS would give at the planned poses, and the procedure's results.
struct Synthesis {
  std::map<std::string, CaptureResult> captures;
};

// Every capture of the procedure (also after a step the timeline says fails), on the timeline
// of time_of: its time and the alignment it belongs to, as the run's would be.
Synthesis synthesise(const Procedure& p, const PlanOptions& o) {
  Synthesis out;
  Timeline tl(o);
  tl.axes = reported(o.start_axes, o.limits);
  if (switches_ins_on_first(p)) tl.powered = false, tl.booted_at = tl.aligned_at = kInf;
  bool compensated = false;
  // A station on a manual fixture: its captures are at the station's pose on the fixture, and
  // say so (as the engine records them), until a move puts the housing back on the table.
  std::optional<std::pair<std::string, math::Euler>> on_fixture;
  std::vector<std::string> notes;
  auto at = [](double t) {
    return std::chrono::system_clock::time_point(
        std::chrono::duration_cast<std::chrono::system_clock::duration>(Seconds(t)));
  };
  for (auto phase : {Phase::setup, Phase::main, Phase::teardown}) {
    const auto& steps = p.steps(phase);
    for (std::size_t i = 0; i < steps.size(); ++i) {
      const auto& step = steps[i];
      if (const auto* u = std::get_if<UploadStep>(&step.action))
        compensated = !u->disable && !(u->set && !u->set->enabled);
      if (const auto* pr = std::get_if<PromptStep>(&step.action); pr && pr->fixture)
        on_fixture = {pr->fixture->fixture, pr->fixture->pose};
      if (std::holds_alternative<MoveStep>(step.action)) on_fixture.reset();
      if (const auto* c = std::get_if<CaptureStep>(&step.action)) {
        CaptureResult r;
        r.name = c->options.name;
        r.axes = tl.axes;
        r.pose = on_fixture ? math::dcm_from_euler(on_fixture->second)
                            : math::housing_attitude(o.limits.geometry, tl.axes);
        if (on_fixture) r.fixture = on_fixture->first;
        r.mean = math::quaternion_from_dcm(r.pose);
        r.samples = static_cast<std::size_t>(
            std::max(1.0, c->options.duration.count() * o.sensor.sample_rate_hz));
        r.std_deg = Eigen::Vector3d::Constant(o.sensor.attitude_noise_deg);
        r.compensated = compensated;
        r.alignment = tl.alignment_now();
        r.started = at(tl.t);
        r.finished = at(tl.t + c->options.duration.count());
        if (c->options.imu) {
          // An ideal sensor's means at the pose, with the spec's standard errors.
          const auto ideal = math::ideal_positions(
              {{r.name, math::euler_from_dcm(r.pose), c->options.duration.count()}},
              math::imu_test_spec(o.sensor), o.limits.geometry);
          ImuCaptureResult m;
          m.specific_force = ideal[0].specific_force;
          m.specific_force_sigma = ideal[0].specific_force_sigma;
          m.angular_rate = ideal[0].angular_rate;
          m.angular_rate_sigma = ideal[0].angular_rate_sigma;
          m.samples = static_cast<std::size_t>(
              std::max(1.0, c->options.duration.count() * 1000.0 / ins::raw_imu_period_ms));
          m.duration_s = c->options.duration.count();
          if (c->options.rotate) {
            // At a rate: an ideal gyro's mean over whole revolutions about the turning axis.
            const auto& rot = *c->options.rotate;
            const auto axis = math::rotation_axis(o.limits.geometry, tl.axes, int(rot.axis));
            math::RatePlan plan;
            plan.name = r.name;
            plan.axis_box = axis.box;
            plan.axis_n = axis.n;
            plan.rate_dps = rot.rate_dps;
            plan.revolutions = rot.revolutions;
            const auto run = math::ideal_runs({plan}, math::imu_test_spec(o.sensor));
            m.angular_rate = run[0].angular_rate;
            m.angular_rate_sigma = run[0].angular_rate_sigma;
            m.duration_s = run[0].duration_s;
            r.rotation = rot;
          }
          r.imu = m;
        }
        out.captures[r.name] = r;
      }
      std::string detail;
      tl.t += advance(tl, step, detail, notes, label_of(phase, i));
    }
  }
  return out;
}

RunOptions run_options(const PlanOptions& o) {
  RunOptions r;
  r.sensor = o.sensor;
  r.table = o.limits.geometry;
  r.misalignment_limit_deg = o.limits.misalignment_limit_deg;
  if (o.limits.fixtures) r.fixtures = *o.limits.fixtures;
  return r;
}

std::optional<double> axis_of(const json& u, const char* axis) {
  if (!u.is_object()) return std::nullopt;
  auto it = u.find(axis);
  if (it == u.end() || !it->is_number()) return std::nullopt;
  return it->get<double>();
}

std::vector<PredictedSigma> sigmas_of(const json& methods) {
  std::vector<PredictedSigma> out;
  if (!methods.is_object()) return out;
  for (auto it = methods.begin(); it != methods.end(); ++it) {
    PredictedSigma s;
    s.result = it.key();
    if (auto m = it->find("method"); m != it->end() && m->is_string()) s.method = *m;
    const json u = it->value("uncertainty_deg", json());
    s.sigma_deg = {axis_of(u, "roll"), axis_of(u, "pitch"), axis_of(u, "yaw")};
    out.push_back(std::move(s));
  }
  return out;
}

// result.json's imu_estimates: each parameter's 1-sigma and tolerance.
std::vector<PredictedImuSigma> imu_sigmas_of(const json& estimates) {
  std::vector<PredictedImuSigma> out;
  if (!estimates.is_array()) return out;
  for (const auto& e : estimates) {
    const auto parameters = e.value("parameters", json::object());
    for (auto it = parameters.begin(); it != parameters.end(); ++it) {
      PredictedImuSigma s;
      s.result = e.value("name", "");
      s.parameter = it.key();
      s.unit = it->value("unit", "");
      s.sigma = it->value("sigma", 0.0);
      if (auto t = it->find("tolerance"); t != it->end() && t->is_number())
        s.tolerance = t->get<double>();
      out.push_back(std::move(s));
    }
  }
  return out;
}

// The procedure without one capture: the estimates use the rest, computes needing it are lost.
Procedure without(const Procedure& p, const std::string& capture) {
  Procedure q = p;
  for (auto* steps : {&q.setup, &q.main, &q.teardown}) {
    std::erase_if(*steps, [&](const Step& s) {
      const auto* c = std::get_if<CaptureStep>(&s.action);
      return c && c->options.name == capture;
    });
    for (auto& s : *steps)
      if (auto* e = std::get_if<EstimateStep>(&s.action)) std::erase(e->captures, capture);
  }
  return q;
}

std::set<std::string> used_captures(const Procedure& p) {
  std::set<std::string> used;
  for (auto phase : {Phase::setup, Phase::main, Phase::teardown})
    for (const auto& s : p.steps(phase)) {
      if (const auto* c = std::get_if<ComputeStep>(&s.action)) {
        for (const auto* n : {&c->capture, &c->before, &c->after})
          if (!n->empty()) used.insert(*n);
      }
      if (const auto* e = std::get_if<EstimateStep>(&s.action))
        used.insert(e->captures.begin(), e->captures.end());
    }
  return used;
}

}  // namespace

Result<void> predict_sigmas(const Procedure& procedure, const PlanOptions& options, Plan& plan) {
  const auto run = run_options(options);
  const auto synth = synthesise(procedure, options);
  auto full = recompute_results(procedure, synth.captures, run);
  if (!full) return full.error().context("predicting the sigmas");
  plan.sigmas = sigmas_of((*full)["methods"]);
  if (full->contains("imu_estimates")) plan.imu_sigmas = imu_sigmas_of((*full)["imu_estimates"]);
  if (const auto& f = (*full)["final"];
      f.is_object() && f.contains("source") && f["source"].is_string())
    plan.best = f["source"].get<std::string>();
  else if (f.is_string())
    plan.best = f.get<std::string>();

  constexpr std::size_t kMostPoses = 64;  // each one recomputes every result
  std::size_t poses = 0;
  for (const auto& capture : used_captures(procedure)) {
    if (!synth.captures.count(capture)) continue;
    if (++poses > kMostPoses) {
      plan.notes.push_back("what each pose contributes: the first " + std::to_string(kMostPoses) +
                           " captures (by name) only");
      break;
    }
    auto captures = synth.captures;
    captures.erase(capture);
    auto again = recompute_results(without(procedure, capture), captures, run);
    if (!again) return again.error().context("predicting the sigmas without " + capture);
    const auto reduced = sigmas_of((*again)["methods"]);
    PoseContribution pc;
    pc.capture = capture;
    for (const auto& s : plan.sigmas) {
      const PredictedSigma* r = nullptr;
      for (const auto& x : reduced)
        if (x.result == s.result) r = &x;
      const std::pair<const char*, std::optional<double> math::AxisValues::*> axes[] = {
          {"roll", &math::AxisValues::roll},
          {"pitch", &math::AxisValues::pitch},
          {"yaw", &math::AxisValues::yaw}};
      for (const auto& [name, member] : axes) {
        const auto& with = s.sigma_deg.*member;
        if (!with) continue;
        std::optional<double> wo = r ? r->sigma_deg.*member : std::nullopt;
        if (wo && std::abs(*wo - *with) <= 0.005 * *with) continue;
        pc.changes.push_back({s.result, name, *with, wo, r == nullptr});
      }
    }
    plan.poses.push_back(std::move(pc));
  }
  return ok();
}

}  // namespace rig::procedure::plan_detail
