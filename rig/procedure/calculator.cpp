#include "rig/procedure/calculator.hpp"

#include <cmath>

#include "rig/math/attitude.hpp"
#include "rig/procedure/budget.hpp"

namespace rig::procedure {
namespace {

// A result is outside the misalignment limit only when it is so beyond its own expanded
// uncertainty (k = 2): a reference method with a 0.06 deg yaw sigma may read 1.001 deg of a unit
// whose misalignment is 0.95. What is uploaded must be inside the limit itself (upload step).
void axis_measurements(const math::MethodResult& r, double limit, StepRecord& rec) {
  auto check = [&](const char* name, const std::optional<double>& value,
                   const std::optional<double>& sigma) {
    if (!value) return;
    const double bound = limit + kCoverageFactor * sigma.value_or(0);
    rec.measurements.push_back(Measurement::within(name, *value, -bound, bound, "deg"));
  };
  check("roll_deg", r.misalignment_deg.roll, r.uncertainty_deg.roll);
  check("pitch_deg", r.misalignment_deg.pitch, r.uncertainty_deg.pitch);
  check("yaw_deg", r.misalignment_deg.yaw, r.uncertainty_deg.yaw);
}

// The mid time of a capture in microseconds, as its record keeps it: a run and its replay see
// the same value.
double mid_us(const CaptureResult& c) {
  auto us = [](std::chrono::system_clock::time_point t) {
    return static_cast<double>(
        std::chrono::duration_cast<std::chrono::microseconds>(t.time_since_epoch()).count());
  };
  return (us(c.started) + us(c.finished)) / 2;
}

math::Method4Readings method4_readings(const CaptureResult& a, const CaptureResult& b) {
  math::Method4Readings r;
  r.same_alignment = a.alignment != 0 && a.alignment == b.alignment;
  r.seconds_apart = std::abs(mid_us(b) - mid_us(a)) / 1e6;
  return r;
}

bool full(const math::AxisValues& m) {
  return m.roll && m.pitch && m.yaw;
}

}  // namespace

namespace {

// The first element named `name` of `items` (as a scan from the front finds it), by an index
// that takes in the elements added since it last looked; the index is rebuilt should an indexed
// element have been renamed or the list shrunk.
template <class T>
const T* named(const std::vector<T>& items, const std::string& name,
               std::unordered_map<std::string, std::size_t>& at, std::size_t& indexed) {
  if (indexed > items.size()) at.clear(), indexed = 0;
  for (; indexed < items.size(); ++indexed)
    at.emplace(items[indexed].name, indexed);
  const auto it = at.find(name);
  if (it == at.end()) return nullptr;
  if (items[it->second].name == name) return &items[it->second];
  at.clear(), indexed = 0;  // renamed since: index again
  return named(items, name, at, indexed);
}

}  // namespace

const CaptureResult* Calculator::capture_named(const std::string& name) {
  return named(record_.captures, name, capture_at_, captures_indexed_);
}

const ResultRecord* Calculator::result_named(const std::string& name) {
  return named(record_.results, name, result_at_, results_indexed_);
}

const CaptureResult* Calculator::need(const std::string& name, StepRecord& rec) {
  if (const auto* c = capture_named(name)) return c;
  rec.outcome = StepOutcome::error;
  rec.message = "capture '" + name + "' is not available: its step did not produce it";
  return nullptr;
}

void Calculator::add_result(ResultRecord result, StepRecord& rec) {
  axis_measurements(result.result, options_.misalignment_limit_deg, rec);
  record_.results.push_back(std::move(result));
}

std::optional<math::SensorSpec> Calculator::fixture_spec(const CaptureResult& a,
                                                         const CaptureResult& b,
                                                         nlohmann::json& details) const {
  if (a.fixture.empty() && b.fixture.empty()) return std::nullopt;
  // Two readings, each with its own seat and its own place on the fixture: half of each
  // variance enters the mean (docs/methods.md, "Methods 2-4 by hand"), in place of the table's
  // pose terms. A fixture the options do not know (a replay without the rig's fixtures):
  // counted as perfect, and said.
  const std::string& name = a.fixture.empty() ? b.fixture : a.fixture;
  const auto found = options_.fixtures.find(name);
  const FixtureSpec f = found == options_.fixtures.end() ? FixtureSpec{} : found->second;
  const double sigma = std::sqrt(
      (f.flatness_sigma_deg * f.flatness_sigma_deg + f.reseat_sigma_deg * f.reseat_sigma_deg) / 2);
  details["fixture"] = {{"name", name},
                        {"known", found != options_.fixtures.end()},
                        {"flatness_sigma_deg", f.flatness_sigma_deg},
                        {"reseat_sigma_deg", f.reseat_sigma_deg},
                        {"sigma_deg", sigma}};
  math::SensorSpec spec = options_.sensor;
  spec.table_pose_sigma_deg = sigma;
  spec.table_mount_sigma_deg = sigma;
  return spec;
}

void Calculator::add_turn_leak(const CaptureResult& a, const CaptureResult& b,
                               ResultRecord& r) const {
  // A turn of 180 + e about the fixture's normal, tilted by t, leaves up to |t| sin(e/2) of the
  // tilt in the reversal's mean (docs/methods.md, "A turn of 184 deg"): in roll and pitch
  // (method 2), in yaw through the elevation of the sensor's y axis (method 3). Added in
  // quadrature to the observed axes.
  const auto turn = math::vertical_turn(a.mean.toRotationMatrix(), b.mean.toRotationMatrix());
  const double leak = turn.leak_deg();
  r.details["turn_leak_deg"] = leak;
  r.details["turn_error_deg"] = turn.turn_error_deg;
  r.details["turn_axis_tilt_deg"] = turn.axis_tilt_deg;
  auto& u = r.result.uncertainty_deg;
  for (auto* axis : {&u.roll, &u.pitch, &u.yaw})
    if (*axis) **axis = std::hypot(**axis, leak);
}

void Calculator::compute(const ComputeStep& s, StepRecord& rec) {
  ResultRecord r;
  r.name = s.name;
  r.step_kind = "compute";
  r.details = nlohmann::json::object();
  math::SensorSpec spec = options_.sensor;
  const double unobserved =
      options_.reversal_unobserved_limit_deg.value_or(options_.misalignment_limit_deg);
  auto uncompensated = [&](const CaptureResult& c) {
    rec.measurements.push_back(
        Measurement::equals("capture " + c.name + " uncompensated", !c.compensated, true));
  };
  if (s.method == Method::rate_table) {
    const auto* c = need(s.capture, rec);
    if (!c) return;
    uncompensated(*c);
    r.result = math::method1_rate_table(c->pose, c->mean.toRotationMatrix(), spec);
  } else {
    const auto* a = need(s.before, rec);
    const auto* b = need(s.after, rec);
    if (!a || !b) return;
    uncompensated(*a);
    uncompensated(*b);
    if (auto f = fixture_spec(*a, *b, r.details)) spec = *f;
    const Eigen::Matrix3d ca = a->mean.toRotationMatrix();
    const Eigen::Matrix3d cb = b->mean.toRotationMatrix();
    const auto axis = s.method == Method::roll_reversal ? math::ReversalAxis::housing_x
                                                        : math::ReversalAxis::vertical;
    const auto check = math::check_reversal(axis, ca, cb);
    r.details["reversal_deviation_deg"] = check.deviation_deg;
    r.details["reversal_check"] = check.description;
    rec.measurements.push_back(Measurement::at_most("reversal_deviation_deg", check.deviation_deg,
                                                    options_.reversal_refuse_deg, "deg"));
    switch (s.method) {
      case Method::level_reversal:
        r.result = math::method2_level_reversal(math::euler_from_dcm(ca), math::euler_from_dcm(cb),
                                                spec, unobserved);
        if (!a->fixture.empty()) add_turn_leak(*a, *b, r);
        break;
      case Method::standing_reversal:
        rec.measurements.push_back(
            Measurement::at_most("x_off_vertical_deg", math::x_off_vertical_deg(ca), 5, "deg"));
        r.result = math::method3_standing_reversal(a->mean, b->mean, s.x_up, spec);
        if (!a->fixture.empty()) add_turn_leak(*a, *b, r);
        break;
      case Method::roll_reversal: {
        const auto readings = method4_readings(*a, *b);
        r.result = math::method4_roll_reversal(math::euler_from_dcm(ca), math::euler_from_dcm(cb),
                                               spec, readings);
        // Only then: the results of sessions recorded before alignments were counted replay as
        // they were.
        if (readings.same_alignment)
          r.details["alignment"] = {{"same", true}, {"seconds_apart", readings.seconds_apart}};
        break;
      }
      case Method::rate_table:
        break;
    }
  }
  for (const auto& e : r.result.extra)
    r.details[e.name] = {{"value", e.value_deg}, {"uncertainty", e.uncertainty_deg}};
  add_result(std::move(r), rec);
}

void Calculator::verify(const VerifyStep& s, StepRecord& rec) {
  const auto* c = need(s.capture, rec);
  if (!c) return;
  VerifyRecord v;
  v.name = s.name;
  v.capture = s.capture;
  v.compensated = c->compensated;
  const Eigen::Matrix3d c_out_box = c->pose.transpose() * c->mean.toRotationMatrix();
  const auto e = math::euler_from_dcm(c_out_box);
  v.residual_deg = {math::wrap_180(e.roll_deg), e.pitch_deg, math::wrap_180(e.heading_deg)};
  v.tolerance_deg = s.tolerance_deg.value_or(
      options_.verify_tolerance_deg.value_or(default_verify_tolerance(options_.sensor)));
  rec.measurements.push_back(Measurement::equals("compensated", v.compensated, true));
  static constexpr std::array<const char*, 3> names = {"residual_roll_deg", "residual_pitch_deg",
                                                       "residual_yaw_deg"};
  for (int i = 0; i < 3; ++i)
    rec.measurements.push_back(Measurement::within(names[i], v.residual_deg[i], -v.tolerance_deg[i],
                                                   v.tolerance_deg[i], "deg"));
  v.pass = true;
  for (const auto& m : rec.measurements)
    v.pass = v.pass && m.pass;
  if (!v.compensated && rec.message.empty())
    rec.message = "capture '" + s.capture +
                  "' was not compensated: the INS has no active misalignment set (upload and "
                  "re-power first)";
  record_.verifies.push_back(v);
}

void Calculator::report(const ReportStep& s, StepRecord& rec) {
  if (!s.final_name.empty()) final_name_ = s.final_name;
  if (final_name_ == kBestResult) best(rec);
  std::vector<std::string> names = s.compare;
  if (names.empty())
    for (const auto& r : record_.results)
      names.push_back(r.name);
  compare(names);
}

void Calculator::finish() {
  if (!compared_ && record_.results.size() >= 2) {
    std::vector<std::string> names;
    for (const auto& r : record_.results)
      names.push_back(r.name);
    compare(names);
  }
  std::string name = !final_name_.empty() ? final_name_ : last_upload_;
  if (name == kBestResult) {
    if (!record_.best) {
      StepRecord scratch;
      best(scratch);
    }
    name = record_.best->chosen;
  }
  if (name.empty())
    for (const auto& r : record_.results)
      if (full(r.result.misalignment_deg)) {
        name = r.name;
        break;
      }
  const auto* r = name.empty() ? nullptr : result_named(name);
  if (r && full(r->result.misalignment_deg)) {
    const auto& m = r->result.misalignment_deg;
    record_.misalignment_deg = Eigen::Vector3d(*m.roll, *m.pitch, *m.yaw);
    record_.final_source = name;
    return;
  }
  // No result observes all three axes (a level reversal alone): the named or the last result
  // that observes any is still the run's answer for the axes it observes.
  if (!r)
    for (auto it = record_.results.rbegin(); it != record_.results.rend(); ++it) {
      const auto& m = it->result.misalignment_deg;
      if (m.roll || m.pitch || m.yaw) {
        r = &*it;
        break;
      }
    }
  if (r) {
    const auto& m = r->result.misalignment_deg;
    if (!(m.roll || m.pitch || m.yaw)) return;
    record_.partial_misalignment_deg = m;
    record_.final_source = r->name;
  }
}

}  // namespace rig::procedure
