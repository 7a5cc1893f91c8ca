#include <algorithm>
#include <cmath>
#include <set>

#include "drivers/table/axes.hpp"
#include "rig/base/name_list.hpp"
#include "rig/base/number_text.hpp"
#include "rig/procedure/procedure.hpp"

namespace rig::procedure {
namespace {

// Values in messages: up to 10 significant digits.
std::string num(double v) {
  return number_text::significant(v, 10);
}

std::string range_text(const AxisTravel& t) {
  // Appended piece by piece: "[" + std::string, inlined, made GCC 12 warn -Wrestrict (a false
  // positive) in Release builds.
  std::string out = "[";
  out += t.min_deg ? num(*t.min_deg) : "-inf";
  out += ", ";
  out += t.max_deg ? num(*t.max_deg) : "inf";
  out += "]";
  return out;
}

bool within(const AxisTravel& t, double angle) {
  return (!t.min_deg || angle >= *t.min_deg - 1e-9) && (!t.max_deg || angle <= *t.max_deg + 1e-9);
}

/// An axis angle is reachable if it, or the same angle one turn either way, is within travel.
bool reachable(const AxisTravel& t, double angle) {
  return within(t, angle) || within(t, angle - 360) || within(t, angle + 360);
}

class Checker {
 public:
  Checker(const RigLimits& limits, std::vector<Diagnostic>& out) : limits_(limits), out_(out) {}

  void check(const Step& step) {
    step_ = &step;
    std::visit([this](const auto& action) { this->on(action); }, step.action);
  }
  /// After the last step: a run without a report step compares every result at its end.
  void finish() {
    if (!reported_ && step_)
      check_compared(results_order_.size(),
                     "the run compares every result at its end (it has no report step)");
  }

 private:
  void error(const std::string& message) {
    out_.push_back({step_->where.file, step_->where.line, message});
  }
  std::string who(const std::string& name) const {
    return std::string(step_->kind()) + (name.empty() ? "" : " " + name);
  }
  void check_compared(std::size_t results, const std::string& what) {
    if (results <= kMaxCompared) return;
    error(what + ": " + std::to_string(results) + " results, more than the " +
          std::to_string(kMaxCompared) +
          " a comparison table takes (it holds every pair): give a report step with "
          "compare: [...] listing at most " +
          std::to_string(kMaxCompared) + " of them");
  }
  // The captures and results so far, in the order defined; the first few and the count.
  std::string known_captures() const { return capped_list(captures_order_); }
  std::string known_results() const {
    return results_order_.empty() ? "none so far"
                                  : "defined so far: " + capped_list(results_order_);
  }
  bool need_capture(const std::string& what, const std::string& name) {
    if (name.empty()) return false;  // already reported by the loader
    if (captures_.count(name)) return true;
    error(what + ": capture '" + name +
          "' is not defined before this step (captures so far: " + known_captures() + ")");
    return false;
  }
  void check_travel(const std::string& what, const math::AxisAngles& axes) {
    const std::array<double, 3> a = {axes.inner_deg, axes.middle_deg, axes.outer_deg};
    for (int i = 0; i < 3; ++i) {
      if (i == 1 && limits_.geometry.axes == 2) continue;
      if (!reachable(limits_.travel[i], a[i]))
        error(what + " needs the " + std::string(table::to_string(static_cast<table::Axis>(i))) +
              " axis at " + num(a[i]) + " deg, outside its travel " +
              range_text(limits_.travel[i]));
    }
  }
  void check_rates(const MoveStep& s) {
    const auto& o = s.options;
    auto check = [&](const std::optional<double>& v, double limit, const std::string& key,
                     const std::string& parameter, const char* what, const char* unit) {
      if (!v || (*v > 0 && *v <= limit)) return;
      const std::string fix =
          !parameter.empty() ? "run with --set " + parameter + "=" + num(limit) + " (or less)"
                             : "give at most " + num(limit) + " here, or leave " + key +
                                   " out to move at the rig's configured " + what + " (table.move)";
      error("move: " + key + " " + num(*v) + " is outside (0, " + num(limit) + "], the rig's " +
            what + " limit (" + unit + ", the lowest of its axes' limits): " + fix);
    };
    check(o.speed_dps, limits_.max_speed_dps, "speed_dps", s.speed_parameter, "speed", "deg/s");
    check(o.accel_dps2, limits_.max_accel_dps2, "accel_dps2", s.accel_parameter, "acceleration",
          "deg/s^2");
  }

  void on(const PowerStep&) {}
  void on(const DrivesStep& s) {
    drives_on_ = s.on;
    if (!limits_.has_table) no_table("drives");
  }
  void on(const WaitInsStep&) {}
  void on(const PromptStep& s) {
    if (s.fixture && drives_on_ && !drives_refused_) {
      drives_refused_ = true;  // once: the first station off the table says it
      error("station on fixture '" + s.fixture->fixture +
            "': the table's drives are on while the operator's hands are at the INS: add "
            "'- drives: {on: false}' before the first station on a fixture, and '- drives: {on: "
            "true}' after the prompt that puts the INS back on the table");
    }
    if (s.fixture) on_fixture_ = true;
    if (!s.fixture || !limits_.fixtures) return;
    const auto& name = s.fixture->fixture;
    if (limits_.fixtures->count(name)) return;
    std::vector<std::string> known;
    for (const auto& [n, spec] : *limits_.fixtures)
      known.push_back(n);
    error(
        "station on fixture '" + name + "': the rig has no such fixture (" +
        (known.empty() ? std::string("it declares none") : "its fixtures: " + capped_list(known)) +
        "): declare it under fixtures: in the rig's configuration, or correct the name");
  }
  void no_table(const char* what) {
    if (table_refused_) return;  // once: the first step that needs the table says it
    table_refused_ = true;
    error(std::string(what) +
          ": this procedure needs the table, and the rig has none (table: none in its "
          "configuration): run it on a rig with a table, or put its stations on manual "
          "fixtures (station: {fixture: ..., pose: ..., prompt: ...})");
  }
  void on(const MoveStep& s) {
    on_fixture_ = false;
    if (!limits_.has_table) return no_table("move");
    if (!drives_on_)
      error(
          "move: the drives are not switched on before this move: add '- drives: {on: true}' "
          "before it (setup is the place); moves never switch the drives on by themselves");
    check_rates(s);
    if (s.pose) {
      const auto& p = *s.pose;
      const std::string text = "pose (roll " + num(p.roll_deg) + ", pitch " + num(p.pitch_deg) +
                               ", heading " + num(p.heading_deg) + ")";
      auto axes = math::axes_for_housing_attitude(limits_.geometry, math::dcm_from_euler(p));
      if (!axes) {
        error("move: " + text + " is not reachable on this table: " + axes.error().message());
        return;
      }
      check_travel("move: " + text, *axes);
    } else if (s.axes) {
      if (auto r = table::check_table_axes(*s.axes, limits_.geometry.axes); !r)
        error("move: axes: " + r.error().message());
      check_travel("move: axes", *s.axes);
    }
  }
  void on(const SettleStep& s) {
    if (s.options.spread_deg <= 0)
      error("settle: spread_deg must be above 0, got " + num(s.options.spread_deg));
    if (s.options.window >= s.options.timeout)
      error("settle: window_s " + num(s.options.window.count()) +
            " must be shorter than timeout_s " + num(s.options.timeout.count()));
  }
  void on(const CaptureStep& s) {
    const auto& name = s.options.name;
    if (s.options.max_lost_fraction < 0 || s.options.max_lost_fraction > 1)
      error(who(name) + ": max_lost_fraction " + num(s.options.max_lost_fraction) +
            " is outside [0, 1]");
    if (s.max_spread_deg <= 0)
      error(who(name) + ": max_spread_deg must be above 0, got " + num(s.max_spread_deg));
    if (name.empty()) return;
    if (captures_.count(name)) {
      error(who(name) + ": capture name '" + name +
            "' is used twice; capture names must be unique (in a repeat, put the variable in "
            "the name, e.g. name: h${heading})");
      return;
    }
    captures_.insert(name);
    captures_order_.push_back(name);
    if (on_fixture_) fixture_captures_.insert(name);
    if (s.options.imu) imu_captures_.insert(name);
    if (s.options.rotate) check_rotation(name, *s.options.rotate);
  }
  /// A capture at a constant rate: a continuous axis the table has, within its limits.
  void check_rotation(const std::string& name, const CaptureRotation& r) {
    rotating_captures_.insert(name);
    const std::string what = who(name) + ": rotate";
    if (!limits_.has_table) return no_table("capture with rotate");
    if (on_fixture_)
      error(what + ": the housing stands on a manual fixture here; move it onto the table first");
    if (!drives_on_)
      error(what + ": the drives are not switched on before this capture: add '- drives: " +
            "{on: true}' before it");
    const auto i = static_cast<std::size_t>(r.axis);
    const std::string axis = std::string(table::to_string(r.axis));
    if (r.axis == table::Axis::middle && limits_.geometry.axes == 2)
      return error(what + ": this is a 2-axis table: it has no middle axis");
    const auto& t = limits_.travel[i];
    if (t.min_deg || t.max_deg)
      error(what + ": the " + axis + " axis has limited travel " + range_text(t) +
            ": only a continuous axis (no min_deg/max_deg in limits.axes) may turn " +
            "continuously; turn the outer axis (or another continuous one)");
    const double rate_limit = t.max_rate_dps.value_or(limits_.max_speed_dps);
    if (!(std::abs(r.rate_dps) <= rate_limit))
      error(what + ": rate_dps " + num(r.rate_dps) + " is over the " + axis +
            " axis' rate limit of " + num(rate_limit) + " deg/s: give at most that");
    const double accel_limit = t.max_accel_dps2.value_or(limits_.max_accel_dps2);
    if (r.accel_dps2 && !(*r.accel_dps2 > 0 && *r.accel_dps2 <= accel_limit))
      error(what + ": accel_dps2 " + num(*r.accel_dps2) + " is outside (0, " + num(accel_limit) +
            "], the " + axis + " axis' acceleration limit");
  }
  /// Method 1, a multi-pose estimate and a verify trust the table's pose of a capture: one on a
  /// manual fixture has none.
  void need_table_pose(const std::string& what, const std::string& capture) {
    if (!fixture_captures_.count(capture)) return;
    error(what + ": capture '" + capture +
          "' was taken on a manual fixture, where the table knows no pose: use it in a "
          "reversal (level-reversal, standing-reversal, roll-reversal), or capture on the table");
  }
  void define_result(const std::string& name, std::array<bool, 3> axes, const std::string& what) {
    if (name.empty()) return;
    if (name == kBestResult) {
      error(who(name) +
            ": 'best' is reserved (upload: {from: best} chooses the best result of "
            "the run); give the result another name");
      return;
    }
    if (results_.count(name)) {
      error(who(name) + ": result name '" + name +
            "' is already used by an earlier compute or estimate; give each its own name");
      return;
    }
    results_[name] = {axes, what};
    results_order_.push_back(name);
    if (axes[0] && axes[1] && axes[2]) any_full_result_ = true;
  }
  void on(const ComputeStep& s) {
    if (s.method == Method::rate_table) {
      if (need_capture(who(s.name), s.capture)) need_table_pose(who(s.name), s.capture);
    } else {
      need_capture(who(s.name), s.before);
      need_capture(who(s.name), s.after);
      if (!s.before.empty() && s.before == s.after)
        error(who(s.name) + ": before and after are the same capture '" + s.before +
              "'; a reversal needs two captures 180 deg apart");
    }
    define_result(s.name, observed_axes(s.method), std::string(to_string(s.method)));
  }
  void on(const EstimateStep& s) {
    if (s.model == EstimateModel::gyro_rate_transfer) {
      // Each housing axis turned about both ways at two rates: 12 runs at the least (the
      // estimator says what else a set cannot tell apart).
      std::set<std::string> seen;
      for (const auto& c : s.captures) {
        if (!seen.insert(c).second) error(who(s.name) + ": capture '" + c + "' is listed twice");
        if (need_capture(who(s.name), c) && !rotating_captures_.count(c))
          error(who(s.name) + ": capture '" + c +
                "' is not taken at a rate; gyro-rate-transfer takes captures with rotate: " +
                "{axis: ..., rate_dps: ..., revolutions: ...}");
      }
      if (s.captures.size() < 4)
        error(who(s.name) + ": gyro-rate-transfer needs at least 4 captures (two rates both " +
              "ways about an axis), got " + std::to_string(s.captures.size()));
      define_result(s.name, {false, false, false}, "gyro-rate-transfer estimate");
      rate_results_.insert(s.name);
      return;
    }
    if (s.model == EstimateModel::imu_multiposition) {
      // Six positions (gravity along each axis both ways) are the least that observe the
      // twelve accelerometer terms; the estimator says what else a set cannot tell apart.
      if (s.captures.size() < 6)
        error(who(s.name) + ": imu-multiposition needs at least 6 captures (gravity along each " +
              "housing axis both ways), got " + std::to_string(s.captures.size()));
      std::set<std::string> seen;
      for (const auto& c : s.captures) {
        if (!seen.insert(c).second) error(who(s.name) + ": capture '" + c + "' is listed twice");
        if (need_capture(who(s.name), c) && !imu_captures_.count(c))
          error(who(s.name) + ": capture '" + c +
                "' does not average the raw IMU stream; give it imu: true");
      }
      define_result(s.name, {false, false, false}, "imu-multiposition estimate");
      imu_results_.insert(s.name);
      return;
    }
    if (s.captures.size() < 2)
      error(who(s.name) + ": needs at least 2 captures at different poses, got " +
            std::to_string(s.captures.size()));
    std::set<std::string> seen;
    for (const auto& c : s.captures) {
      if (!seen.insert(c).second) error(who(s.name) + ": capture '" + c + "' is listed twice");
      if (need_capture(who(s.name), c)) need_table_pose(who(s.name), c);
    }
    define_result(s.name, {true, true, true}, "multi-pose estimate");
  }
  bool need_full_result(const std::string& what, const std::string& name) {
    if (name.empty()) return false;
    if (name == kBestResult) {
      if (any_full_result_) return true;
      error(what +
            ": 'best' chooses among the results with all three axes, and none is defined "
            "before this step: add a rate-table compute or an estimate before it");
      return false;
    }
    const auto r = results_.find(name);
    if (r == results_.end()) {
      error(what + ": '" + name + "' is not a compute or estimate defined before this step (" +
            known_results() + ")");
      return false;
    }
    const auto& axes = r->second.axes;
    if (!(axes[0] && axes[1] && axes[2])) {
      std::vector<std::string> have;
      for (int i = 0; i < 3; ++i)
        if (axes[i]) have.push_back(i == 0 ? "roll" : i == 1 ? "pitch" : "yaw");
      std::string list;
      for (const auto& h : have)
        list += (list.empty() ? "" : " and ") + h;
      error(what + ": '" + name + "' (" + r->second.what + ") gives " + list +
            " only; it needs all three axes: use a rate-table compute or an estimate");
      return false;
    }
    return true;
  }
  void on(const UploadStep& s) {
    if (!s.disable && !s.set && s.blocks.empty() && rate_results_.count(s.from))
      error("upload: '" + s.from + "' is a gyro-rate-transfer estimate: its misalignment terms " +
            "are the gyros' against the housing, not against the sensor axes the INS " +
            "compensates in, so it is recorded and reported, not uploaded (docs/procedures.md)");
    else if (!s.disable && !s.set && s.blocks.empty() && !imu_results_.count(s.from))
      need_full_result("upload", s.from);
    if (s.set) {
      const double limit = s.limit_deg.value_or(limits_.misalignment_limit_deg);
      for (auto [name, value] :
           {std::pair{"roll", s.set->roll_deg}, std::pair{"pitch", s.set->pitch_deg},
            std::pair{"yaw", s.set->yaw_deg}})
        if (!(std::abs(value) <= limit))
          error("upload: set " + std::string(name) + " " + num(value) +
                " deg is beyond the misalignment limit of " + num(limit) +
                " deg: a mounting fault, not a misalignment to compensate");
    }
    if (s.limit_deg && (*s.limit_deg <= 0 || *s.limit_deg > limits_.misalignment_limit_deg))
      error("upload: limit_deg " + num(*s.limit_deg) + " is outside (0, " +
            num(limits_.misalignment_limit_deg) + "], the rig's misalignment limit");
  }
  void on(const PowerCycleStep&) {}
  void on(const VerifyStep& s) {
    if (need_capture(who(s.name), s.capture)) need_table_pose(who(s.name), s.capture);
    if (s.tolerance_deg && (s.tolerance_deg->array() <= 0).any())
      error(who(s.name) + ": every tolerance_deg must be above 0");
    if (!s.name.empty() && !verifies_.insert(s.name).second)
      error(who(s.name) + ": verify name '" + s.name + "' is used twice");
  }
  void on(const ReportStep& s) {
    reported_ = true;
    check_compared(s.compare.empty() ? results_order_.size() : s.compare.size(),
                   s.compare.empty() ? "report: compares every result so far (no compare list)"
                                     : "report: compare");
    for (const auto& name : s.compare) {
      if (!results_.count(name))
        error("report: compare: '" + name + "' is not a compute or estimate defined before " +
              "this step (" + known_results() + ")");
    }
    if (!s.final_name.empty()) need_full_result("report: final", s.final_name);
  }

  struct ResultInfo {
    std::array<bool, 3> axes;
    std::string what;
  };
  const RigLimits& limits_;
  std::vector<Diagnostic>& out_;
  const Step* step_ = nullptr;
  std::set<std::string> captures_;
  std::set<std::string> imu_captures_;       ///< captures with imu: true
  std::set<std::string> rotating_captures_;  ///< captures with rotate:
  std::set<std::string> rate_results_;       ///< gyro-rate-transfer estimates (not uploaded)
  std::set<std::string> imu_results_;        ///< imu-multiposition estimates (an upload's source)
  std::vector<std::string> captures_order_;
  std::map<std::string, ResultInfo> results_;
  std::vector<std::string> results_order_;  ///< as defined, for messages
  bool any_full_result_ = false;            ///< a result with all three axes so far
  bool reported_ = false;                   ///< a report step was seen
  std::set<std::string> verifies_;
  bool table_refused_ = false;
  bool on_fixture_ = false;                 ///< since the last fixture station's prompt
  std::set<std::string> fixture_captures_;  ///< captures taken on a manual fixture
  bool drives_on_ = false;                  ///< after the last drives step so far
  bool drives_refused_ = false;             ///< a fixture station with the drives on, said
};

}  // namespace

std::vector<Diagnostic> validate(const Procedure& procedure, const RigLimits& limits) {
  std::vector<Diagnostic> out;
  Checker checker(limits, out);
  std::size_t steps = 0;
  for (auto phase : {Phase::setup, Phase::main, Phase::teardown})
    steps += procedure.steps(phase).size();
  // (The loader refuses a longer procedure before expanding it; this holds for one built in
  // code.)
  if (auto fits = check_step_count(steps, limits.max_steps); !fits)
    return {{procedure.file, 0, fits.error().message()}};
  for (auto phase : {Phase::setup, Phase::main, Phase::teardown})
    for (const auto& step : procedure.steps(phase))
      checker.check(step);
  checker.finish();
  keep_first_of_each(out);
  return out;
}

}  // namespace rig::procedure
