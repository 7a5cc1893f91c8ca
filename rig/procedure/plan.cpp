#include "rig/procedure/plan.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>
#include <set>

#include "rig/math/attitude.hpp"
#include "rig/math/imu_calibration.hpp"
#include "rig/procedure/engine.hpp"

namespace rig::procedure {
namespace {

using nlohmann::json;
constexpr double kInf = std::numeric_limits<double>::infinity();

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

double axis_value(const math::AxisAngles& a, int k) {
  return k == 0 ? a.inner_deg : k == 1 ? a.middle_deg : a.outer_deg;
}

bool continuous(const RigLimits& limits, int k) {
  return !limits.travel[k].min_deg && !limits.travel[k].max_deg;
}

// Where a move sends the table: the commanded axes as the supervisor sends them.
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

struct MoveTime {
  double profile_s = 0;  // the slowest axis
  int slowest = -1;      // -1: nothing moves
  double distance_deg = 0;
};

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

const char* kAxisNames[3] = {"inner", "middle", "outer"};

// The timeline: the table's axes and the INS's boot and alignment.
struct Timeline {
  explicit Timeline(const PlanOptions& o) : options(o) {}
  const PlanOptions& options;
  double t = 0;
  math::AxisAngles axes;
  bool powered = true;
  bool failed = false;  // the last step would fail (a wait or settle past its timeout)
  double booted_at = -kInf, aligned_at = -kInf;
  std::uint64_t alignment = 1;  // as the daemon counts them: one per boot

  void boot_at(double when) {
    powered = true;
    booted_at = when;
    aligned_at = when + options.timing.ins_align_s;
    ++alignment;
  }
  // The alignment a capture starting now belongs to; 0 if the INS is not aligned then.
  std::uint64_t alignment_now() const { return powered && aligned_at <= t + 1e-9 ? alignment : 0; }
};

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

// --- sigmas ---------------------------------------------------------------------------------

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

// --- station order ---------------------------------------------------------------------------

struct Station {
  std::size_t first = 0, last = 0;  // main step indices, inclusive
  std::string name;                 // the capture's
  math::AxisAngles target;
  double speed = 0, accel = 0;
};

struct Run {
  std::vector<Station> stations;
  math::AxisAngles start;       // the axes before the run
  std::optional<Station> next;  // the move after the run, if it comes before a capture
  bool last_fixed = false;      // a capture without a move follows: keep the last
};

bool is_prep(const Step& s) {
  return std::holds_alternative<WaitInsStep>(s.action) ||
         std::holds_alternative<SettleStep>(s.action);
}

std::vector<Run> station_runs(const Procedure& p, const PlanOptions& o) {
  std::vector<Run> runs;
  const auto& steps = p.main;
  math::AxisAngles axes = reported(o.start_axes, o.limits);
  for (const auto& s : p.setup)
    if (const auto* m = std::get_if<MoveStep>(&s.action))
      if (auto t = move_target(*m, o.limits)) axes = reported(*t, o.limits);
  Run current;
  current.start = axes;
  auto close = [&](std::size_t at) {
    if (current.stations.size() >= 2) {
      // What follows: the next move (its travel depends on where the run ends) or a capture at
      // the run's last pose.
      for (std::size_t j = at; j < steps.size(); ++j) {
        if (std::holds_alternative<CaptureStep>(steps[j].action)) {
          current.last_fixed = true;
          break;
        }
        if (const auto* m = std::get_if<MoveStep>(&steps[j].action)) {
          if (auto t = move_target(*m, o.limits))
            current.next = Station{j, j, "", *t, speed_of(*m, o.limits), accel_of(*m, o.limits)};
          break;
        }
      }
      runs.push_back(current);
    }
    current = Run{};
    current.start = axes;
  };
  std::size_t i = 0;
  while (i < steps.size()) {
    const auto* m = std::get_if<MoveStep>(&steps[i].action);
    std::size_t j = i + 1;
    while (m && j < steps.size() && is_prep(steps[j]))
      ++j;
    const bool station =
        m && j < steps.size() && std::holds_alternative<CaptureStep>(steps[j].action);
    auto target = m ? move_target(*m, o.limits) : Result<math::AxisAngles>(math::AxisAngles{});
    if (station && target) {
      current.stations.push_back({i, j, std::get<CaptureStep>(steps[j].action).options.name,
                                  reported(*target, o.limits), speed_of(*m, o.limits),
                                  accel_of(*m, o.limits)});
      axes = reported(*target, o.limits);
      i = j + 1;
      continue;
    }
    close(i);
    if (m && target) axes = reported(*target, o.limits);
    ++i;
    current.start = axes;
  }
  close(steps.size());
  return runs;
}

double travel_s(const Run& run, const std::vector<std::size_t>& order, const PlanOptions& o) {
  math::AxisAngles at = run.start;
  double total = 0;
  for (auto k : order) {
    const auto& s = run.stations[k];
    total += move_time(at, s.target, s.speed, s.accel, o.limits).profile_s;
    at = s.target;
  }
  if (run.next)
    total += move_time(at, run.next->target, run.next->speed, run.next->accel, o.limits).profile_s;
  return total;
}

std::vector<std::size_t> best_order(const Run& run, const PlanOptions& o, std::string& search) {
  const std::size_t n = run.stations.size();
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  // The free stations: all, or all but the last one when the run must end where it ends.
  const std::size_t free = run.last_fixed ? n - 1 : n;
  auto cost = [&](const std::vector<std::size_t>& ord) { return travel_s(run, ord, o); };
  std::vector<std::size_t> best = order;
  double best_cost = cost(order);
  if (free <= 8) {
    std::size_t count = 0;
    do {
      ++count;
      const double c = cost(order);
      if (c < best_cost - 1e-9) best_cost = c, best = order;
    } while (std::next_permutation(order.begin(), order.begin() + static_cast<long>(free)));
    search = "all " + std::to_string(count) + " orders";
    return best;
  }
  // The nearest neighbour search costs O(n^2): beyond kOrderStations the order stays as written
  // (a plan's cost stays linear in the procedure's length).
  constexpr std::size_t kOrderStations = 2000;
  if (free > kOrderStations) {
    search = "as written: the search takes runs of up to " + std::to_string(kOrderStations) +
             " stations, this one has " + std::to_string(free);
    return order;
  }
  // Nearest neighbour from the run's start, then 2-opt (segment reversals) until no gain.
  std::vector<std::size_t> nn;
  std::vector<bool> taken(n, false);
  math::AxisAngles at = run.start;
  for (std::size_t step = 0; step < free; ++step) {
    std::size_t pick = 0;
    double pick_s = kInf;
    for (std::size_t k = 0; k < free; ++k) {
      if (taken[k]) continue;
      const auto& s = run.stations[k];
      const double t = move_time(at, s.target, s.speed, s.accel, o.limits).profile_s;
      if (t < pick_s) pick_s = t, pick = k;
    }
    taken[pick] = true;
    nn.push_back(pick);
    at = run.stations[pick].target;
  }
  if (run.last_fixed) nn.push_back(n - 1);
  double nn_cost = cost(nn);
  // 2-opt costs O(n^3) a pass: beyond kTwoOptStations the nearest neighbour order stands (the
  // daemon answers procedure.plan on its event loop).
  constexpr std::size_t kTwoOptStations = 100;
  search = free <= kTwoOptStations ? "nearest neighbour + 2-opt" : "nearest neighbour";
  for (bool improved = free <= kTwoOptStations; improved;) {
    improved = false;
    for (std::size_t a = 0; a + 1 < free; ++a)
      for (std::size_t b = a + 1; b < free; ++b) {
        auto trial = nn;
        std::reverse(trial.begin() + static_cast<long>(a),
                     trial.begin() + static_cast<long>(b) + 1);
        const double c = cost(trial);
        if (c < nn_cost - 1e-9) nn = std::move(trial), nn_cost = c, improved = true;
      }
  }
  return nn_cost < best_cost ? nn : best;
}

// The main phase with the stations of every run in the given orders.
Procedure reordered(const Procedure& p, const std::vector<Run>& runs,
                    const std::vector<std::vector<std::size_t>>& orders) {
  Procedure q = p;
  for (std::size_t r = 0; r < runs.size(); ++r) {
    const auto& st = runs[r].stations;
    std::vector<Step> block;
    for (auto k : orders[r])
      for (std::size_t i = st[k].first; i <= st[k].last; ++i)
        block.push_back(p.main[i]);
    std::copy(block.begin(), block.end(), q.main.begin() + static_cast<long>(st.front().first));
  }
  return q;
}

// --- the plan -------------------------------------------------------------------------------

struct Timing {
  std::vector<PlannedStep> steps;
  std::vector<std::string> notes;
  double total = 0, move = 0, ins = 0, settle = 0, capture = 0, other = 0, operator_time = 0;
  std::size_t prompts = 0;
};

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

}  // namespace

double move_time_s(double distance_deg, double speed_dps, double accel_dps2) {
  const double d = std::abs(distance_deg);
  if (!(d > 0)) return 0;
  if (!(speed_dps > 0) || !(accel_dps2 > 0) || !std::isfinite(d)) return kInf;
  if (d >= speed_dps * speed_dps / accel_dps2) return d / speed_dps + speed_dps / accel_dps2;
  return 2 * std::sqrt(d / accel_dps2);
}

double axis_travel_deg(double from_deg, double to_deg, bool continuous_axis) {
  if (continuous_axis) return std::abs(math::wrap_180(to_deg - from_deg));
  return std::abs(to_deg - from_deg);
}

Result<Plan> plan_procedure(const Procedure& procedure, const PlanOptions& options) {
  Plan plan;
  plan.procedure = procedure.name;
  plan.file = procedure.file;
  plan.against = options.against;
  plan.timing = options.timing;

  auto timing = time_of(procedure, options);
  plan.steps = std::move(timing.steps);
  plan.notes = std::move(timing.notes);
  plan.total_s = timing.total;
  plan.move_s = timing.move;
  plan.ins_s = timing.ins;
  plan.settle_s = timing.settle;
  plan.capture_s = timing.capture;
  plan.other_s = timing.other;
  plan.operator_s = timing.operator_time;
  plan.machine_s = plan.total_s - plan.operator_s;
  plan.prompts = timing.prompts;
  plan.ordered_total_s = plan.total_s;
  if (!options.sigmas) return plan;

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

  if (options.order) {
    const auto runs = station_runs(procedure, options);
    std::vector<std::vector<std::size_t>> orders;
    for (const auto& r : runs) {
      OrderSuggestion s;
      std::vector<std::size_t> identity(r.stations.size());
      std::iota(identity.begin(), identity.end(), 0);
      auto order = best_order(r, options, s.search);
      for (auto k : identity)
        s.before.push_back(r.stations[k].name);
      for (auto k : order)
        s.after.push_back(r.stations[k].name);
      s.travel_before_s = travel_s(r, identity, options);
      s.travel_after_s = travel_s(r, order, options);
      plan.order.push_back(std::move(s));
      orders.push_back(std::move(order));
    }
    plan.ordered_total_s = time_of(reordered(procedure, runs, orders), options).total;
  }
  return plan;
}

Planned plan_file(const std::string& path, const Overrides& overrides, const PlanOptions& options) {
  Planned out;
  auto v = validate_file(path, overrides, options.limits);
  if (!v.ok()) {
    out.diagnostics = std::move(v.diagnostics);
    if (out.diagnostics.empty()) out.diagnostics.push_back({path, 0, "the procedure did not load"});
    return out;
  }
  auto plan = plan_procedure(*v.procedure, options);
  if (!plan) {
    out.diagnostics.push_back({path, 0, plan.error().message()});
    return out;
  }
  out.plan = std::move(*plan);
  return out;
}

namespace {

json axes_json(const math::AxisValues& v) {
  auto one = [](const std::optional<double>& x) { return x ? json(*x) : json(nullptr); };
  return {{"roll", one(v.roll)}, {"pitch", one(v.pitch)}, {"yaw", one(v.yaw)}};
}

}  // namespace

json to_json(const Plan& plan) {
  json steps = json::array();
  for (const auto& s : plan.steps)
    steps.push_back({{"phase", std::string(to_string(s.phase))},
                     {"index", s.index},
                     {"name", s.name},
                     {"kind", s.kind},
                     {"line", s.where.line},
                     {"start_s", s.start_s},
                     {"duration_s", s.duration_s},
                     {"detail", s.detail}});
  json sigma = json::object();
  for (const auto& s : plan.sigmas) {
    json e = axes_json(s.sigma_deg);
    e["method"] = s.method;
    sigma[s.result] = std::move(e);
  }
  json imu = json::object();
  for (const auto& s : plan.imu_sigmas)
    imu[s.result][s.parameter] = {{"sigma", s.sigma},
                                  {"unit", s.unit},
                                  {"tolerance", s.tolerance ? json(*s.tolerance) : json(nullptr)}};
  json poses = json::array();
  for (const auto& p : plan.poses) {
    json changes = json::array();
    for (const auto& c : p.changes)
      changes.push_back({{"result", c.result},
                         {"axis", c.axis},
                         {"sigma_deg", c.sigma_deg},
                         {"without_deg", c.without_deg ? json(*c.without_deg) : json(nullptr)},
                         {"result_lost", c.result_lost}});
    poses.push_back({{"capture", p.capture}, {"changes", std::move(changes)}});
  }
  json order = json::array();
  for (const auto& o : plan.order)
    order.push_back({{"before", o.before},
                     {"after", o.after},
                     {"travel_before_s", o.travel_before_s},
                     {"travel_after_s", o.travel_after_s},
                     {"saving_s", o.saving_s()},
                     {"search", o.search}});
  return {{"procedure", plan.procedure},
          {"file", plan.file},
          {"against", plan.against},
          {"total_s", plan.total_s},
          {"by_kind",
           {{"move_s", plan.move_s},
            {"ins_s", plan.ins_s},
            {"settle_s", plan.settle_s},
            {"capture_s", plan.capture_s},
            {"other_s", plan.other_s},
            {"operator_s", plan.operator_s}}},
          {"machine_s", plan.machine_s},
          {"operator_s", plan.operator_s},
          {"prompts", plan.prompts},
          {"steps", std::move(steps)},
          {"sigma_deg", std::move(sigma)},
          {"imu_sigma", std::move(imu)},
          {"best", plan.best.empty() ? json(nullptr) : json(plan.best)},
          {"poses", std::move(poses)},
          {"order", std::move(order)},
          {"ordered_total_s", plan.ordered_total_s},
          {"timing",
           {{"ins_boot_s", plan.timing.ins_boot_s},
            {"ins_align_s", plan.timing.ins_align_s},
            {"in_position_s", plan.timing.in_position_s},
            {"source", plan.timing.source}}},
          {"notes", plan.notes}};
}

std::string to_text(const Plan& plan) {
  std::string out = "Plan of " + plan.procedure + " (" + plan.file + "), against " + plan.against +
                    "; nothing moves\n";
  auto source = [&](const char* key) {
    auto it = plan.timing.source.find(key);
    return it == plan.timing.source.end() ? std::string("default") : it->second;
  };
  out += fmt("  INS boot %.2f s", plan.timing.ins_boot_s) + " (" + source("ins_boot_s") + "), " +
         fmt("alignment %.1f s", plan.timing.ins_align_s) + " (" + source("ins_align_s") + "), " +
         fmt("in position %.2f s", plan.timing.in_position_s) + " (" + source("in_position_s") +
         ")\n\n";
  out += "Duration (predicted)          start      time  step\n";
  std::size_t skipped = 0;
  for (const auto& s : plan.steps) {
    if (s.detail.rfind("skipped: ", 0) == 0) {
      if (skipped++ == 0) out += "  ... " + s.detail + '\n';
      continue;
    }
    if (s.duration_s < 0.005 && s.detail.empty()) continue;
    char line[256];
    std::snprintf(line, sizeof line, "  %-26s %7.1f s %7.2f s  %s",
                  label_of(s.phase, s.index).c_str(), s.start_s, s.duration_s, s.name.c_str());
    out += line;
    if (!s.detail.empty()) out += " [" + s.detail + "]";
    out += '\n';
  }
  out += fmt("  total %.1f s", plan.total_s) +
         fmt(" (%.0f min %.0f s): ", std::floor(plan.total_s / 60),
             plan.total_s - 60 * std::floor(plan.total_s / 60)) +
         fmt("moves %.1f s, INS boot/alignment %.1f s, ", plan.move_s, plan.ins_s) +
         fmt("settle %.1f s, captures %.1f s", plan.settle_s, plan.capture_s) + "\n";
  if (plan.prompts > 0)
    out += fmt("  machine %.1f s, operator %.1f s", plan.machine_s, plan.operator_s) + " (" +
           std::to_string(plan.prompts) + (plan.prompts == 1 ? " prompt" : " prompts") +
           ", as the steps expect; a prompt waits at most its timeout_s)\n";
  for (const auto& n : plan.notes)
    out += "  note: " + n + '\n';

  auto cell = [](const std::optional<double>& v) {
    return v ? fmt("%8.4f", *v) : std::string("       -");
  };
  if (!plan.sigmas.empty()) {
    out += "\nPredicted 1-sigma (deg)                roll    pitch      yaw\n";
    for (const auto& s : plan.sigmas) {
      char name[64];
      std::snprintf(name, sizeof name, "  %-36s", (s.result + " (" + s.method + ")").c_str());
      out += name + cell(s.sigma_deg.roll) + " " + cell(s.sigma_deg.pitch) + " " +
             cell(s.sigma_deg.yaw) + '\n';
    }
    if (!plan.best.empty()) out += "  final / best: " + plan.best + '\n';
  }
  if (!plan.imu_sigmas.empty()) {
    out += "\nPredicted 1-sigma of the sensors' errors (U = 2 sigma against the tolerance)\n";
    std::string result;
    for (const auto& s : plan.imu_sigmas) {
      if (s.result != result) out += "  " + (result = s.result) + ":\n";
      char line[160];
      std::snprintf(line, sizeof line, "    %-28s %10.4f %-6s", s.parameter.c_str(), s.sigma,
                    s.unit.c_str());
      out += line;
      if (s.tolerance)
        out += fmt("  tolerance %g", *s.tolerance) +
               (2 * s.sigma > *s.tolerance ? " (U above it: a longer capture_s lowers it)" : "");
      out += '\n';
    }
  }
  if (!plan.poses.empty()) {
    out += "\nWhat each pose contributes (1-sigma without it)\n";
    for (const auto& p : plan.poses) {
      std::string line = "  " + p.capture + ":";
      if (p.changes.empty()) line += " nothing changes by more than 0.5 %";
      std::map<std::string, std::vector<std::string>> lost;
      std::vector<std::string> parts;
      for (const auto& c : p.changes) {
        if (c.result_lost) {
          lost[c.result].push_back(c.axis);
          continue;
        }
        if (!c.without_deg)
          parts.push_back(c.result + " " + c.axis + " unobservable");
        else
          parts.push_back(c.result + " " + c.axis +
                          fmt(" %.5f -> %.5f", c.sigma_deg, *c.without_deg) +
                          fmt(" (%+.0f %%)", 100 * (*c.without_deg / c.sigma_deg - 1)));
      }
      for (const auto& [result, axes] : lost) {
        std::string a;
        for (const auto& x : axes)
          a += (a.empty() ? "" : ", ") + x;
        parts.insert(parts.begin(), result + " not computable without it (" + a + " unobservable)");
      }
      for (std::size_t i = 0; i < parts.size(); ++i)
        line += (i ? "; " : " ") + parts[i];
      out += line + '\n';
    }
  }
  if (!plan.order.empty()) {
    out += "\nStation order (travel time of the moves)\n";
    for (const auto& o : plan.order) {
      std::string a, b;
      for (const auto& x : o.before)
        a += (a.empty() ? "" : ", ") + x;
      for (const auto& x : o.after)
        b += (b.empty() ? "" : ", ") + x;
      out += "  as written: " + a + fmt(" (%.1f s)\n", o.travel_before_s);
      out += "  best:       " + b + fmt(" (%.1f s", o.travel_after_s) + "; " + o.search + ")\n";
      out += fmt("  saving %.1f s", o.saving_s()) + '\n';
    }
    out += fmt("  total with the new order %.1f s (as written %.1f s); the file is not rewritten\n",
               plan.ordered_total_s, plan.total_s);
  }
  return out;
}

}  // namespace rig::procedure
