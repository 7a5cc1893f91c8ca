#include <fmt/format.h>

#include <cmath>
#include <ctime>
#include <iomanip>
#include <limits>
#include <numbers>
#include <sstream>

#include "rig/base/crc_text.hpp"
#include "rig/base/json_input.hpp"
#include "rig/math/attitude.hpp"
#include "rig/procedure/engine.hpp"

namespace rig::procedure {

std::string iso_time(Clock::time_point t) {
  if (t == Clock::time_point{}) return "";
  const auto ms =
      std::chrono::duration_cast<std::chrono::milliseconds>(t.time_since_epoch()).count();
  const std::time_t secs = static_cast<std::time_t>(ms / 1000);
  std::tm tm{};
  gmtime_r(&secs, &tm);
  std::ostringstream out;
  out << std::put_time(&tm, "%Y-%m-%dT%H:%M:%S") << '.' << std::setw(3) << std::setfill('0')
      << (ms % 1000) << 'Z';
  return out.str();
}

namespace {

using nlohmann::json;

std::optional<Clock::time_point> parse_time(const std::string& text) {
  if (text.empty()) return Clock::time_point{};
  std::tm tm{};
  std::istringstream in(text);
  in >> std::get_time(&tm, "%Y-%m-%dT%H:%M:%S");
  if (in.fail()) return std::nullopt;
  int ms = 0;
  if (in.peek() == '.') {
    in.get();
    in >> ms;
  }
  return Clock::from_time_t(timegm(&tm)) + std::chrono::milliseconds(ms);
}

json opt(const std::optional<double>& v) {
  return v ? json(*v) : json(nullptr);
}
json axes_json(const math::AxisValues& v) {
  return {{"roll", opt(v.roll)}, {"pitch", opt(v.pitch)}, {"yaw", opt(v.yaw)}};
}
json vec_json(const Eigen::Vector3d& v) {
  return {{"roll", v[0]}, {"pitch", v[1]}, {"yaw", v[2]}};
}
json xyz_json(const Eigen::Vector3d& v, double scale = 1) {
  return {{"x", v[0] * scale}, {"y", v[1] * scale}, {"z", v[2] * scale}};
}
constexpr double kDphPerRadS = 180.0 / std::numbers::pi * 3600.0;

// A count of samples read back from a capture summary (at most a billion).
Result<std::size_t> sample_count(const json_input::Fields& f, std::string_view key) {
  auto n = f.integer(key, 0, 1'000'000'000);
  if (!n) return n.error();
  return static_cast<std::size_t>(*n);
}

// The raw IMU means of a capture: gyros in deg/h, accelerometers in m/s^2, sensor axes.
json imu_json(const ImuCaptureResult& m) {
  return {{"angular_rate_dph", xyz_json(m.angular_rate, kDphPerRadS)},
          {"angular_rate_std_dph", xyz_json(m.angular_rate_std, kDphPerRadS)},
          {"angular_rate_sigma_dph", xyz_json(m.angular_rate_sigma, kDphPerRadS)},
          {"specific_force_mps2", xyz_json(m.specific_force)},
          {"specific_force_std_mps2", xyz_json(m.specific_force_std)},
          {"specific_force_sigma_mps2", xyz_json(m.specific_force_sigma)},
          {"samples", m.samples},
          {"lost", m.lost},
          {"duration_s", m.duration_s},
          {"temperature_c", m.temperature_c},
          {"gyro_calibrated", m.gyro_calibrated},
          {"accel_calibrated", m.accel_calibrated}};
}

Result<ImuCaptureResult> imu_from_json(const json_input::Fields& f) {
  ImuCaptureResult m;
  struct Vec {
    const char* key;
    Eigen::Vector3d* into;
    double scale, min, max;
  };
  // 1e7 deg/h is 2800 deg/s, 1000 m/s^2 100 g: beyond any rate table's reach.
  const Vec vecs[] = {{"angular_rate_dph", &m.angular_rate, kDphPerRadS, -1e7, 1e7},
                      {"angular_rate_std_dph", &m.angular_rate_std, kDphPerRadS, 0, 1e7},
                      {"angular_rate_sigma_dph", &m.angular_rate_sigma, kDphPerRadS, 0, 1e7},
                      {"specific_force_mps2", &m.specific_force, 1, -1000, 1000},
                      {"specific_force_std_mps2", &m.specific_force_std, 1, 0, 1000},
                      {"specific_force_sigma_mps2", &m.specific_force_sigma, 1, 0, 1000}};
  for (const Vec& v : vecs) {
    auto o = f.object(v.key);
    if (!o) return o.error();
    for (int k = 0; k < 3; ++k) {
      auto x = o->number(k == 0 ? "x" : k == 1 ? "y" : "z", {.min = v.min, .max = v.max});
      if (!x) return x.error();
      (*v.into)[k] = *x / v.scale;
    }
  }
  auto samples = sample_count(f, "samples");
  if (!samples) return samples.error();
  m.samples = *samples;
  auto lost = sample_count(f, "lost");
  if (!lost) return lost.error();
  m.lost = *lost;
  auto duration = f.number("duration_s", {.min = 0, .max = 1e7});
  if (!duration) return duration.error();
  m.duration_s = *duration;
  auto temperature = f.number("temperature_c", {.min = -300, .max = 1000});
  if (!temperature) return temperature.error();
  m.temperature_c = *temperature;
  auto gyro = f.boolean("gyro_calibrated");
  if (!gyro) return gyro.error();
  m.gyro_calibrated = *gyro;
  auto accel = f.boolean("accel_calibrated");
  if (!accel) return accel.error();
  m.accel_calibrated = *accel;
  return m;
}

// The sensors' errors as estimated: per parameter its value, 1-sigma, U (k = 2) and the
// decision; per capture its residuals with their normalised values.
json imu_estimates_json(const std::vector<ImuEstimateRecord>& estimates) {
  json out = json::array();
  for (const auto& e : estimates) {
    json parameters = json::object();
    for (const auto& p : e.parameters) {
      json budget = json::object();
      for (const auto& [source, sigma] : p.budget)
        budget[source] = sigma;
      parameters[p.name] = {{"value", p.value},
                            {"sigma", p.sigma},
                            {"expanded", 2 * p.sigma},
                            {"unit", p.unit},
                            {"tolerance", p.tolerance ? json(*p.tolerance) : json(nullptr)},
                            {"pass", p.pass},
                            {"near_limit", p.near_limit},
                            {"budget", budget}};
    }
    json residuals = json::array();
    for (const auto& res : e.residuals)
      residuals.push_back({{"capture", res.observation},
                           {"quantity", res.quantity},
                           {"unit", res.unit},
                           {"value", xyz_json(res.value)},
                           {"normalised", xyz_json(res.normalised)}});
    out.push_back({{"name", e.name},
                   {"model", e.model},
                   {"captures", e.captures},
                   {"k", 2},
                   {"parameters", parameters},
                   {"residuals", residuals},
                   {"chi2", e.chi2},
                   {"dof", e.dof},
                   {"sigma0", e.sigma0},
                   {"iterations", e.iterations},
                   {"worst_residual_sigma", e.worst_residual_sigma},
                   {"worst_residual", e.worst_residual},
                   {"max_residual_sigma", e.max_residual_sigma},
                   {"pass", e.pass}});
  }
  return out;
}

json euler_json(const math::Euler& e) {
  return {{"roll", e.roll_deg}, {"pitch", e.pitch_deg}, {"heading", e.heading_deg}};
}
json quat_json(const Eigen::Quaterniond& q) {
  return json::array({q.w(), q.x(), q.y(), q.z()});
}
json set_json(const ins::ParameterSet& s) {
  return {{"roll", s.roll_deg}, {"pitch", s.pitch_deg}, {"yaw", s.yaw_deg}, {"enabled", s.enabled}};
}
json set_json(const std::optional<ins::ParameterSet>& s) {
  return s ? set_json(*s) : json(nullptr);
}

json measurement_json(const Measurement& m) {
  json j = {{"name", m.name}, {"value", m.value}, {"unit", m.unit}, {"pass", m.pass}};
  j["low"] = m.low ? json(*m.low) : json(nullptr);
  j["high"] = m.high && std::isfinite(*m.high) ? json(*m.high) : json(nullptr);
  if (!m.expected.is_null()) j["expected"] = m.expected;
  return j;
}

// A block's set: its wire integers in sub-index order (exact, what ins.restore writes back),
// the enable, and the values in their units for a person.
json block_values_json(const ins::ParameterBlock* block, const std::optional<ins::BlockValues>& v) {
  if (!v) return nullptr;
  json j = {{"values", v->values}, {"enabled", v->enabled}};
  if (block) j["text"] = ins::block_text(*block, *v);
  return j;
}

json upload_json(const UploadRecord& u) {
  json blocks = json::array();
  for (const auto& b : u.blocks) {
    const auto* block = ins::parameter_block(b.key);
    blocks.push_back({{"key", b.key},
                      {"written", block_values_json(block, b.written)},
                      {"read_back", block_values_json(block, b.read_back)},
                      {"active", block_values_json(block, b.active)},
                      {"crc", b.stored_crc ? json(format_crc(*b.stored_crc)) : json(nullptr)},
                      {"expected_crc", format_crc(b.expected_crc)},
                      {"previous",
                       {{"pending", block_values_json(block, b.previous_pending)},
                        {"active", block_values_json(block, b.previous_active)}}}});
  }
  // An upload of sensor blocks only leaves the misalignment set as it was: its fields are null.
  const bool m = u.misalignment;
  return {{"from", u.from},
          {"written", m ? set_json(u.written) : json(nullptr)},
          {"read_back", set_json(u.read_back)},
          {"active", set_json(u.active)},
          // CRCs in their one text form (rig/base/crc_text.hpp), as the INS documents them.
          {"crc", u.stored_crc ? json(format_crc(*u.stored_crc)) : json(nullptr)},
          {"expected_crc", m ? json(format_crc(u.expected_crc)) : json(nullptr)},
          {"previous",
           {{"pending", set_json(u.previous_pending)}, {"active", set_json(u.previous_active)}}},
          {"blocks", blocks},
          {"stored", u.stored},
          {"pass", u.pass},
          {"message", u.message}};
}

json verify_json(const std::vector<VerifyRecord>& verifies) {
  if (verifies.empty()) return nullptr;
  json checks = json::array();
  bool pass = true;
  Eigen::Vector3d worst = Eigen::Vector3d::Zero();
  for (const auto& v : verifies) {
    pass = pass && v.pass;
    for (int i = 0; i < 3; ++i)
      if (std::abs(v.residual_deg[i]) > std::abs(worst[i])) worst[i] = v.residual_deg[i];
    checks.push_back({{"name", v.name},
                      {"capture", v.capture},
                      {"residual_deg", vec_json(v.residual_deg)},
                      {"tolerance_deg", vec_json(v.tolerance_deg)},
                      {"compensated", v.compensated},
                      {"pass", v.pass}});
  }
  return {{"pass", pass},
          {"residual_deg", vec_json(worst)},
          {"tolerance_deg", vec_json(verifies.front().tolerance_deg)},
          {"checks", checks}};
}

}  // namespace

json to_json(const CaptureResult& c) {
  auto us = [](Clock::time_point t) -> json {
    if (t == Clock::time_point{}) return nullptr;
    return std::chrono::duration_cast<std::chrono::microseconds>(t.time_since_epoch()).count();
  };
  json j = {{"name", c.name},
            {"mean_deg", euler_json(math::euler_from_quaternion(c.mean))},
            {"quaternion", quat_json(c.mean)},
            {"spread_deg", c.spread_deg},
            {"std_deg", vec_json(c.std_deg)},
            {"mean_sigma_deg", c.mean_sigma_deg ? vec_json(*c.mean_sigma_deg) : json(nullptr)},
            {"duration_s", std::chrono::duration<double>(c.finished - c.started).count()},
            {"samples", c.samples},
            {"lost", c.lost},
            {"compensated", c.compensated},
            {"alignment", c.alignment != 0 ? json(c.alignment) : json(nullptr)},
            {"axes_deg", c.axes ? json{{"inner", c.axes->inner_deg},
                                       {"middle", c.axes->middle_deg},
                                       {"outer", c.axes->outer_deg}}
                                : json(nullptr)},
            {"pose_deg", euler_json(math::euler_from_dcm(c.pose))},
            {"pose_quaternion", quat_json(math::quaternion_from_dcm(c.pose))},
            {"started", iso_time(c.started)},
            {"finished", iso_time(c.finished)},
            {"window",
             {{"started", iso_time(c.started)},
              {"finished", iso_time(c.finished)},
              {"first_sample_us", us(c.first_sample)},
              {"last_sample_us", us(c.last_sample)},
              {"started_us", us(c.started)},
              {"finished_us", us(c.finished)}}},
            {"imu", c.imu ? imu_json(*c.imu) : json(nullptr)}};
  if (!c.fixture.empty()) j["fixture"] = c.fixture;  // a capture on a manual fixture
  if (c.rotation)                                    // a capture at a constant rate
    j["rotation"] = {{"axis", std::string(table::to_string(c.rotation->axis))},
                     {"rate_dps", c.rotation->rate_dps},
                     {"revolutions", c.rotation->revolutions},
                     {"window_s", c.rotation->window().count()}};
  return j;
}

Result<CaptureResult> capture_from_json(const json& j) {
  // A capture file read back from a session: outside input, read without exceptions.
  json_input::Fields f(j, "capture summary");
  auto name = f.string("name");
  if (!name) return name.error();
  // The name also names the capture's files: nothing read back may lead outside the session.
  if (auto named = check_capture_name(*name); !named) return named.error();
  json_input::Fields c_fields(j, "capture '" + *name + "'");
  auto quaternion = [&](std::string_view key) -> Result<Eigen::Quaterniond> {
    const json* q = c_fields.find(key);
    if (!q || !q->is_array() || q->size() != 4) return c_fields.error(key, "expected [w, x, y, z]");
    double v[4];
    for (std::size_t i = 0; i < 4; ++i) {
      if (!(*q)[i].is_number()) return c_fields.error(key, "expected [w, x, y, z] of numbers");
      v[i] = (*q)[i].get<double>();
    }
    Eigen::Quaterniond out(v[0], v[1], v[2], v[3]);
    if (!std::isfinite(out.norm()) || std::abs(out.norm() - 1) > 1e-3)
      return c_fields.error(key, "is not a unit quaternion");
    return out.normalized();
  };
  CaptureResult c;
  c.name = *name;
  auto mean = quaternion("quaternion");
  if (!mean) return mean.error();
  c.mean = *mean;
  auto spread = c_fields.number("spread_deg", {.min = 0, .max = 360});
  if (!spread) return spread.error();
  c.spread_deg = *spread;
  auto s = c_fields.object("std_deg");
  if (!s) return s.error();
  for (int k = 0; k < 3; ++k) {
    auto v = s->number(k == 0 ? "roll" : k == 1 ? "pitch" : "yaw", {.min = 0, .max = 360});
    if (!v) return v.error();
    c.std_deg[k] = *v;
  }
  // Sessions recorded before the standard error of the mean was kept have none (null, absent).
  auto sigma = c_fields.optional_object("mean_sigma_deg");
  if (!sigma) return sigma.error();
  if (*sigma) {
    Eigen::Vector3d v;
    for (int k = 0; k < 3; ++k) {
      auto axis = (*sigma)->number(k == 0   ? "roll"
                                   : k == 1 ? "pitch"
                                            : "yaw",
                                   {.min = 0, .max = 360});
      if (!axis) return axis.error();
      v[k] = *axis;
    }
    c.mean_sigma_deg = v;
  }
  auto samples = sample_count(c_fields, "samples");
  if (!samples) return samples.error();
  c.samples = *samples;
  auto lost = sample_count(c_fields, "lost");
  if (!lost) return lost.error();
  c.lost = *lost;
  auto compensated = c_fields.boolean("compensated");
  if (!compensated) return compensated.error();
  c.compensated = *compensated;
  // Sessions recorded before the daemon counted alignments have none (null, absent: unknown).
  auto alignment =
      c_fields.optional_integer("alignment", 0, std::numeric_limits<std::int64_t>::max());
  if (!alignment) return alignment.error();
  c.alignment = static_cast<std::uint64_t>(alignment->value_or(0));
  // Captures on the table, and sessions recorded before fixtures, have none.
  auto fixture = c_fields.optional_string("fixture");
  if (!fixture) return fixture.error();
  c.fixture = fixture->value_or("");
  if (c.fixture.size() > 64)
    return Error(Errc::invalid_argument, "capture " + c.name + ": fixture: a name of " +
                                             std::to_string(c.fixture.size()) +
                                             " bytes, more than 64: the file was altered");
  // A capture on a rig without a table (table: none) has no axes (null).
  auto a = c_fields.optional_object("axes_deg");
  if (!a) return a.error();
  if (*a) {
    auto inner = (*a)->number("inner", {.min = -360, .max = 360});
    auto middle = (*a)->number("middle", {.min = -360, .max = 360});
    auto outer = (*a)->number("outer", {.min = -360, .max = 360});
    if (!inner) return inner.error();
    if (!middle) return middle.error();
    if (!outer) return outer.error();
    c.axes = math::AxisAngles{*inner, *middle, *outer};
  }
  auto pose = quaternion("pose_quaternion");
  if (!pose) return pose.error();
  c.pose = pose->toRotationMatrix();
  auto started = parse_time(c_fields.string_or("started", "").value_or(""));
  auto finished = parse_time(c_fields.string_or("finished", "").value_or(""));
  if (!started || !finished)
    return Error(Errc::invalid_argument, "capture '" + c.name +
                                             "': started/finished are not "
                                             "ISO 8601 times (2026-01-31T12:00:00.000Z)");
  c.started = *started;
  c.finished = *finished;
  auto window = c_fields.optional_object("window");
  if (!window) return window.error();
  if (*window) {
    constexpr std::int64_t kMaxUs = std::int64_t{1} << 62;
    // The microsecond times where recorded (started/finished above are to the millisecond).
    struct Time {
      const char* key;
      Clock::time_point* into;
    };
    for (const Time t :
         {Time{"first_sample_us", &c.first_sample}, Time{"last_sample_us", &c.last_sample},
          Time{"started_us", &c.started}, Time{"finished_us", &c.finished}}) {
      auto us = (*window)->optional_integer(t.key, 0, kMaxUs);
      if (!us) return us.error();
      if (*us) *t.into = Clock::time_point(std::chrono::microseconds(**us));
    }
  }
  // Captures without the raw IMU stream, and sessions recorded before it was kept, have none.
  auto imu = c_fields.optional_object("imu");
  if (!imu) return imu.error();
  if (*imu) {
    auto m = imu_from_json(**imu);
    if (!m) return m.error();
    c.imu = *m;
  }
  return c;
}

json to_computed_json(const RunRecord& r) {
  json j;
  // All three axes, or (no result observed all three) the final result's observable ones.
  j["misalignment_deg"] = r.misalignment_deg           ? vec_json(*r.misalignment_deg)
                          : r.partial_misalignment_deg ? axes_json(*r.partial_misalignment_deg)
                                                       : json(nullptr);
  j["final"] = r.final_source.empty() ? json(nullptr) : json(r.final_source);
  json methods = json::object();
  for (const auto& res : r.results)
    methods[res.name] = {{"method", res.result.method},
                         {"step", res.step_kind},
                         {"misalignment_deg", axes_json(res.result.misalignment_deg)},
                         {"raw_deg", axes_json(res.result.raw_deg)},
                         {"uncertainty_deg", axes_json(res.result.uncertainty_deg)},
                         {"details", res.details}};
  j["methods"] = methods;
  json comparison = json::array();
  for (const auto& c : r.comparison)
    comparison.push_back({{"a", c.a},
                          {"b", c.b},
                          {"difference_deg", axes_json(c.difference_deg)},
                          {"bound_deg", axes_json(c.bound_deg)},
                          {"agree", c.agree}});
  j["comparison_deg"] = comparison;
  j["verify"] = verify_json(r.verifies);
  if (!r.imu_estimates.empty()) j["imu_estimates"] = imu_estimates_json(r.imu_estimates);
  return j;
}

json to_result_json(const RunRecord& r) {
  json j = to_computed_json(r);
  j["procedure"] = r.procedure;
  j["file"] = r.file;
  j["parameters"] = r.parameters;
  j["outcome"] = std::string(to_string(r.outcome));
  j["reason"] = r.reason;
  j["started"] = iso_time(r.started);
  j["finished"] = iso_time(r.finished);
  if (r.ins)
    j["ins"] = {{"vendor_id", r.ins->vendor_id},
                {"product_code", r.ins->product_code},
                {"revision", r.ins->revision},
                {"serial", r.ins->serial}};
  else
    j["ins"] = nullptr;
  j["misalignment_complete"] = r.misalignment_deg.has_value();
  if (r.best) {
    json candidates = json::array(), checks = json::array();
    for (const auto& c : r.best->candidates)
      candidates.push_back({{"name", c.name}, {"sigma_rss_deg", c.sigma_rss_deg}});
    for (const auto& c : r.best->checks)
      checks.push_back({{"a", c.a},
                        {"b", c.b},
                        {"difference_deg", axes_json(c.difference_deg)},
                        {"bound_deg", axes_json(c.bound_deg)},
                        {"agree", c.agree}});
    j["best"] = {{"chosen", r.best->chosen.empty() ? json(nullptr) : json(r.best->chosen)},
                 {"why", r.best->why},
                 {"candidates", candidates},
                 {"checks", checks}};
  } else {
    j["best"] = nullptr;
  }

  j["upload"] = r.uploads.empty() ? json(nullptr) : upload_json(r.uploads.back());
  json uploads = json::array();
  for (const auto& u : r.uploads)
    uploads.push_back(upload_json(u));
  j["uploads"] = uploads;

  json steps = json::array();
  for (const auto& s : r.steps) {
    json ms = json::array();
    for (const auto& m : s.measurements)
      ms.push_back(measurement_json(m));
    steps.push_back({{"phase", std::string(to_string(s.phase))},
                     {"index", s.index},
                     {"name", s.name},
                     {"kind", s.kind},
                     {"line", s.where.line},
                     {"started", iso_time(s.started)},
                     {"finished", iso_time(s.finished)},
                     {"outcome", std::string(to_string(s.outcome))},
                     {"message", s.message},
                     {"measurements", ms}});
  }
  j["steps"] = steps;
  // Optional (sessions before the prompt step have none): present when a prompt was answered.
  if (!r.prompts.empty()) {
    json prompts = json::array();
    for (const auto& p : r.prompts)
      prompts.push_back({{"step", p.step},
                         {"name", p.name},
                         {"text", p.text},
                         {"picture", p.picture.empty() ? json(nullptr) : json(p.picture)},
                         {"prompt_id", p.answer.prompt_id},
                         {"answer", p.answer.confirmed ? "confirm" : "abort"},
                         {"note", p.answer.note},
                         {"by", p.answer.by},
                         {"via", p.answer.via},
                         {"opened", iso_time(p.answer.opened)},
                         {"answered", iso_time(p.answer.answered)}});
    j["prompts"] = std::move(prompts);
  }
  json captures = json::array();
  for (const auto& c : r.captures)
    captures.push_back(to_json(c));
  j["captures"] = captures;
  j["stop_table_called"] = r.stop_table_called;
  return j;
}

}  // namespace rig::procedure
