// The control API (docs/api.md): one table of methods — name, summary, access rule, param schema
// and the named handler — registered on the api::Server. The server checks every request's
// params against the schema before a handler runs, so the handlers below read params of the
// declared shape.
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <pwd.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "drivers/table/axes.hpp"
#include "rig/api/server.hpp"
#include "rig/base/crc_text.hpp"
#include "rig/base/json_input.hpp"
#include "rig/base/procedure_path.hpp"
#include "rig/base/session_id.hpp"
#include "rig/base/shown_text.hpp"
#include "rig/daemon/daemon.hpp"
#include "rig/math/table_kinematics.hpp"
#include "rig/procedure/plan.hpp"
#include "rig/procedure/procedure.hpp"
#include "rig/procedure/upload.hpp"

namespace rig::daemon {

using json = nlohmann::json;
using api::Access;
using api::ClientInfo;
using api::Param;
using api::Reply;

/// A method of the table: its spec, its handler, and whether it is manual motion (refused
/// while a procedure runs, 1007).
struct Daemon::ApiEntry {
  api::MethodSpec spec;
  void (Daemon::*handle)(ApiArgs, const ClientInfo&, Reply);
  bool manual = false;
};

namespace {

constexpr api::NumberRange kSpeed{.min = 0.001, .max = 1000};
constexpr api::NumberRange kAccel{.min = 0.001, .max = 1000};
constexpr api::NumberRange kAngle{.min = table::kTargetMinDeg, .max = table::kTargetMaxDeg};
constexpr api::NumberRange kPitch{.min = table::kPitchMinDeg, .max = table::kPitchMaxDeg};
constexpr api::NumberRange kCaptureSeconds{.min = 0.1, .max = 3600};

Param axis_param() {
  return Param::choice("axis", {"inner", "middle", "outer"});
}

api::RpcError invalid(const std::vector<procedure::Diagnostic>& diagnostics) {
  api::RpcError e;
  e.code = static_cast<int>(api::Code::procedure_invalid);
  e.message = "procedure invalid:\n" + procedure::to_string(diagnostics);
  json errors = json::array();
  for (const auto& d : diagnostics)
    errors.push_back({{"file", d.file}, {"line", d.line}, {"message", d.message}});
  e.data = {{"errors", errors}};
  return e;
}

/// The procedure file a request's `path` names, canonical, inside the configured procedure
/// directories (rig/base/procedure_path.hpp), else a -32602 error that says what to do. Every
/// method with a procedure `path` parameter calls this before anything reads the file.
Result<std::string> procedure_file(const json& p, const RigConfig& config) {
  auto file = resolve_procedure_path(config.procedure_dirs, p["path"].get<std::string>());
  if (!file) return api::bad_params(file.error().message());
  return file->string();
}

/// `set` {name: value} as the loader's overrides: strings as they are, other values as JSON text.
procedure::Overrides overrides_of(const json& p) {
  procedure::Overrides o;
  if (auto it = p.find("set"); it != p.end() && it->is_object())
    for (auto v = it->begin(); v != it->end(); ++v)
      o[v.key()] = v->is_string() ? v->get<std::string>() : json_input::dump(*v);
  return o;
}

/// The numbers of a pose or axes object (already checked to be numbers by the schema).
table::TargetValues target_values(const json& object) {
  table::TargetValues values;
  for (auto it = object.begin(); it != object.end(); ++it)
    if (it->is_number()) values.emplace_back(it.key(), it->get<double>());
  return values;
}

json axes_json(const math::AxisAngles& a) {
  return {{"inner", a.inner_deg}, {"middle", a.middle_deg}, {"outer", a.outer_deg}};
}

json set_json(const ins::ParameterSet& s) {
  return {{"roll", s.roll_deg}, {"pitch", s.pitch_deg}, {"yaw", s.yaw_deg}, {"enabled", s.enabled}};
}

/// Passes a Result<void> on to the reply as {} or the error.
std::function<void(Result<void>)> done_reply(Reply reply) {
  return [reply](Result<void> r) mutable {
    if (!r) return reply.fail(r.error());
    reply.result(json::object());
  };
}

/// What ins.parameters reads from the INS, filled in as the reads arrive.
struct ParameterReads {
  int left = 4;  ///< reads still to arrive
  std::optional<Error> error;
  ins::Identity identity;
  ins::ParameterSet pending, active;
  std::uint32_t stored_crc = 0;
};

/// The ins.parameters answer: identity, both sets and the CRCs (stored, and of each set).
json parameters_json(const ParameterReads& r) {
  return {{"identity",
           {{"vendor_id", r.identity.vendor_id},
            {"product_code", r.identity.product_code},
            {"revision", r.identity.revision},
            {"serial", r.identity.serial}}},
          {"pending", set_json(r.pending)},
          {"active", set_json(r.active)},
          {"stored_crc", format_crc(r.stored_crc)},
          {"expected_crc", format_crc(ins::expected_crc(r.pending))},
          {"active_crc", format_crc(ins::expected_crc(r.active))}};
}

/// The parameter set a session found in the INS before its first upload (its as-found set):
/// uploads[0].previous.active of its result.json, read as outside input.
/// What a session found in the INS before it first wrote each set: the misalignment set of its
/// first upload that wrote one, and each sensor block of the first upload that wrote it (the
/// wire integers it read, written back exactly).
struct AsFound {
  std::optional<ins::ParameterSet> set;
  std::vector<procedure::BlockWrite> blocks;
};

Result<AsFound> as_found(const std::filesystem::path& dir, const std::string& id) {
  auto doc = json_input::read_file(dir / "result.json", file_kind::session_file);
  if (!doc) {
    if (doc.error() == Errc::not_found)
      return Error(Errc::not_found, "session " + id + " has no result.json (it did not finish)");
    return doc.error();
  }
  json_input::Fields result(*doc, id + "/result.json");
  auto uploads = result.optional_array("uploads");
  if (!uploads) return uploads.error();
  AsFound out;
  if (*uploads)
    for (const auto& upload : **uploads) {
      auto previous = upload.object("previous");
      if (!previous) return previous.error();
      auto active = previous->optional_object("active");
      if (!active) return active.error();
      if (*active && !out.set) {
        const api::NumberRange range{.min = -procedure::kInsMisalignmentRangeDeg,
                                     .max = procedure::kInsMisalignmentRangeDeg};
        auto roll = (*active)->number("roll", range);
        if (!roll) return roll.error();
        auto pitch = (*active)->number("pitch", range);
        if (!pitch) return pitch.error();
        auto yaw = (*active)->number("yaw", range);
        if (!yaw) return yaw.error();
        auto enabled = (*active)->boolean("enabled");
        if (!enabled) return enabled.error();
        out.set = ins::ParameterSet{*roll, *pitch, *yaw, *enabled};
      }
      // Sessions recorded before uploads wrote sensor blocks have none.
      auto blocks = upload.optional_array("blocks");
      if (!blocks) return blocks.error();
      if (!*blocks) continue;
      for (const auto& b : **blocks) {
        auto key = b.string("key");
        if (!key) return key.error();
        const auto* block = ins::parameter_block(*key);
        if (!block || *key == "misalignment")
          return Error(Errc::invalid_argument,
                       id + "/result.json: an upload names the unknown block '" + *key + "'");
        if (std::any_of(out.blocks.begin(), out.blocks.end(),
                        [&](const auto& w) { return w.key == *key; }))
          continue;
        auto prev = b.object("previous");
        if (!prev) return prev.error();
        auto set = prev->optional_object("active");
        if (!set) return set.error();
        if (!*set) continue;
        auto values = (*set)->array("values");
        if (!values) return values.error();
        if (values->size() != block->fields.size())
          return Error(Errc::invalid_argument,
                       fmt::format("{}/result.json: the as-found {} has {} values, the block {}",
                                   id, block->name, values->size(), block->fields.size()));
        procedure::BlockWrite w{*key, ins::default_values(*block)};
        const json* raw = (*set)->find("values");
        for (std::size_t i = 0; i < values->size(); ++i) {
          const json& v = (*raw)[i];
          if (!v.is_number_integer() ||
              v.get<std::int64_t>() < std::numeric_limits<std::int32_t>::min() ||
              v.get<std::int64_t>() > std::numeric_limits<std::int32_t>::max())
            return Error(Errc::invalid_argument,
                         fmt::format("{}/result.json: the as-found {} value {} is not a 32-bit "
                                     "integer",
                                     id, block->name, i + 1));
          w.values.values[i] = static_cast<std::int32_t>(v.get<std::int64_t>());
        }
        auto enabled = (*set)->boolean("enabled");
        if (!enabled) return enabled.error();
        w.values.enabled = *enabled;
        out.blocks.push_back(std::move(w));
      }
    }
  if (!out.set && out.blocks.empty())
    return Error(Errc::not_found,
                 "session " + id + " uploaded nothing, so it recorded no as-found set to restore");
  return out;
}

/// The procedure an ins.restore runs: one upload of the as-found sets, recorded as a session.
std::string restore_procedure_text(const std::string& id, const AsFound& found,
                                   std::optional<double> limit_deg, const std::string& who) {
  std::string text = fmt::format(
      "# Written by rigd for ins.restore, asked by {}.\n"
      "name: ins-restore\n"
      "description: >\n"
      "  Puts back the parameter sets that session {} found in the INS before it first\n"
      "  wrote them (its as-found sets), through the same upload as a calibration.\n"
      "setup:\n"
      "  - power: {{on: true}}\n"
      "  - wait_ins: {{until: booted, timeout_s: 30}}\n"
      "main:\n"
      "  - upload:\n"
      "      from: \"session {}\"\n",
      who, id, id);
  if (found.set) {
    const auto wire = found.set->on_wire();
    text +=
        fmt::format("      set: {{roll: {:.6f}, pitch: {:.6f}, yaw: {:.6f}, enabled: {}}}\n",
                    wire.roll_deg, wire.pitch_deg, wire.yaw_deg, wire.enabled ? "true" : "false");
  }
  if (!found.blocks.empty()) {
    text += "      blocks:\n";
    for (const auto& b : found.blocks)
      text += fmt::format("        {}: {{values: [{}], enabled: {}}}\n", b.key,
                          fmt::join(b.values.values, ", "), b.values.enabled ? "true" : "false");
  }
  if (limit_deg) text += fmt::format("      limit_deg: {:.6f}\n", *limit_deg);
  return text;
}

/// A manual capture's length from `duration_s`, or `until_sigma_deg` with `max_s` (and `min_s`),
/// checked as a procedure's capture step is (the schema has checked types and ranges, and that
/// exactly one of duration_s and until_sigma_deg is given).
Result<void> capture_length(const json& p, procedure::CaptureOptions& o) {
  if (p.contains("duration_s")) {
    for (const char* key : {"max_s", "min_s"})
      if (p.contains(key))
        return api::bad_params(std::string("parameter '") + key +
                               "' applies only with until_sigma_deg (give until_sigma_deg, "
                               "max_s and min_s, or duration_s alone)");
    o.duration = procedure::Seconds(p["duration_s"].get<double>());
    return ok();
  }
  const double sigma = p["until_sigma_deg"].get<double>();
  if (auto fine = procedure::check_until_sigma_deg(sigma); !fine)
    return api::bad_params("parameter 'until_sigma_deg': " + fine.error().message());
  if (!p.contains("max_s"))
    return api::bad_params(
        "parameter 'until_sigma_deg' needs max_s, the longest the capture may take (it ends "
        "then with the sigma it reached)");
  o.until_sigma_deg = sigma;
  o.duration = procedure::Seconds(p["max_s"].get<double>());
  o.min_duration = std::min(procedure::kDefaultMinCapture, o.duration);
  if (p.contains("min_s")) {
    const procedure::Seconds min(p["min_s"].get<double>());
    if (auto fine = procedure::check_capture_min_max(min, o.duration); !fine)
      return api::bad_params("parameter 'min_s': " + fine.error().message());
    o.min_duration = min;
  }
  return ok();
}

/// The timeline of a run (the plan without sigmas: what its time left needs), made with the
/// validation on the pool; nothing when the plan fails (the run then follows its pace).
std::optional<procedure::Plan> timeline_of(const procedure::Procedure& procedure,
                                           procedure::PlanOptions options) {
  options.sigmas = false;
  options.order = false;
  auto plan = procedure::plan_procedure(procedure, options);
  if (!plan) return std::nullopt;
  return std::move(*plan);
}

}  // namespace

json Daemon::run_annotations(const ClientInfo& c, const std::string& reference_override) const {
  std::string user = "uid " + std::to_string(c.uid);
  if (auto* pw = ::getpwuid(c.uid)) user = pw->pw_name;
  const auto& rig = config_.rig;
  return {{"operator", {{"user", user}, {"uid", c.uid}, {"client", c.describe()}}},
          {"rig",
           {{"id", rig.id},
            {"reference",
             {{"model", rig.reference_model},
              {"serial", rig.reference_serial},
              {"calibration_due", rig.calibration_due}}},
            {"reference_override",
             reference_override.empty() ? json(nullptr) : json(reference_override)}}}};
}

const std::vector<Daemon::ApiEntry>& Daemon::api_table() {
  static const std::vector<ApiEntry> table = {
      {{.name = "status",
        .summary = "the rig's state: table, INS, power, supervisor, procedure, owner"},
       &Daemon::api_status},
      {{.name = "table.enable",
        .summary = "switches the table's drives on or off (moves never switch them on)",
        .access = Access::motion,
        .params = {Param::boolean("on").required()}},
       &Daemon::api_table_enable,
       true},
      {{.name = "table.move",
        .summary = "moves the housing to a pose, or the axes to angles (continuous axes take "
                   "the shortest way); waits until in position unless wait is false",
        .access = Access::motion,
        .params = {Param::object("pose", {Param::number("roll", kAngle).required(),
                                          Param::number("pitch", kPitch).required(),
                                          Param::number("heading", kAngle).required()})
                       .doc("housing attitude, deg"),
                   Param::object("axes", {Param::number("inner", kAngle).required(),
                                          Param::number("middle", kAngle),
                                          Param::number("outer", kAngle).required()})
                       .doc("table axis angles, deg"),
                   Param::number("speed_dps", kSpeed), Param::number("accel_dps2", kAccel),
                   Param::boolean("wait"), Param::number("timeout_s", {.min = 0.1, .max = 86400})},
        .exactly_one_of = {{"pose", "axes"}}},
       &Daemon::api_table_move,
       true},
      {{.name = "table.rate",
        .summary = "turns one continuous axis at a constant rate",
        .access = Access::motion,
        .params = {axis_param().required(),
                   Param::number("rate_dps", {.min = -1000, .max = 1000}).required(),
                   Param::number("accel_dps2", kAccel)}},
       &Daemon::api_table_rate,
       true},
      {{.name = "table.hold",
        .summary = "stops and holds one axis, or all",
        .access = Access::motion,
        .params = {axis_param()}},
       &Daemon::api_table_hold,
       true},
      {{.name = "table.stop",
        .summary = "controlled stop of every axis; aborts a running procedure (anyone may)",
        .access = Access::safety},
       &Daemon::api_table_stop},
      {{.name = "table.fault_reset",
        .summary = "clears the table's latched faults whose cause is gone",
        .access = Access::motion},
       &Daemon::api_table_fault_reset,
       true},
      {{.name = "ins.power",
        .summary = "switches the INS's power relay",
        .access = Access::motion,
        .params = {Param::boolean("on").required()}},
       &Daemon::api_ins_power,
       true},
      {{.name = "ins.start",
        .summary = "starts the INS's attitude stream (NMT start) and answers once it is "
                   "operational, or aligned with until: aligned",
        .access = Access::motion,
        .params = {Param::choice("until", {"operational", "aligned"})
                       .doc("what to wait for (default operational)"),
                   Param::number("timeout_s", {.min = 0.1, .max = 3600})
                       .doc("how long to wait (default 60)")}},
       &Daemon::api_ins_start,
       true},
      {{.name = "ins.stop",
        .summary = "stops the INS's attitude stream (NMT enter pre-operational; its parameters "
                   "stay readable)",
        .access = Access::motion},
       &Daemon::api_ins_stop,
       true},
      {{.name = "ins.parameters",
        .summary = "the INS's identity, pending and active misalignment sets and CRCs"},
       &Daemon::api_ins_parameters},
      {{.name = "ins.restore",
        .summary = "puts back the set a session found in the INS, through the upload, as a "
                   "session of its own",
        .access = Access::motion,
        .params = {Param::string("session", 1024).required().doc("a session id"),
                   Param::string("override_limit", 500)
                       .doc("why a set beyond the misalignment limit is restored anyway "
                            "(recorded)")}},
       &Daemon::api_ins_restore,
       true},
      {{.name = "capture",
        .summary = "averages the INS's attitude for a while (a manual capture): for duration_s, "
                   "or until the mean is until_sigma_deg precise, within max_s",
        .access = Access::motion,
        .params = {Param::number("duration_s", kCaptureSeconds).doc("a fixed length"),
                   Param::number("until_sigma_deg", {.min = 0, .max = procedure::kMaxUntilSigmaDeg})
                       .doc("end once the standard error of the mean is at most this on every "
                            "axis (above 0); needs max_s"),
                   Param::number("max_s", kCaptureSeconds)
                       .doc("with until_sigma_deg: the longest it may take"),
                   Param::number("min_s", {.min = 0, .max = kCaptureSeconds.max})
                       .doc("with until_sigma_deg: never end before (default 1 s)"),
                   Param::string("name", 64),
                   Param::boolean("imu").doc(
                       "also average the raw IMU stream (rigd switches it on); default false")},
        .exactly_one_of = {{"duration_s", "until_sigma_deg"}}},
       &Daemon::api_capture,
       true},
      {{.name = "procedure.validate",
        .summary = "checks a procedure file against this rig without moving anything",
        .params = {Param::string("path").required(), Param::values("set")}},
       &Daemon::api_procedure_validate},
      {{.name = "procedure.plan",
        .summary = "predicts a procedure's duration, result sigmas and pose contributions "
                   "without moving anything",
        .params = {Param::string("path").required(), Param::values("set"),
                   Param::boolean("order").doc(
                       "also find the station order with the least travel (the file is not "
                       "rewritten)")}},
       &Daemon::api_procedure_plan},
      {{.name = "procedure.run",
        .summary = "starts a procedure; answers {session, path} at once",
        .access = Access::motion,
        .params = {Param::string("path").required(), Param::values("set"),
                   Param::string("override_calibration_due")
                       .doc("why a supervised run goes ahead with the reference equipment past "
                            "its calibration due date (recorded)")}},
       &Daemon::api_procedure_run},
      {{.name = "procedure.abort",
        .summary = "aborts the running procedure (anyone may)",
        .access = Access::safety},
       &Daemon::api_procedure_abort},
      {{.name = "procedure.status", .summary = "the running or last procedure and its step"},
       &Daemon::api_procedure_status},
      {{.name = "procedure.prompt",
        .summary = "the running procedure's open prompt, or null when none is open"},
       &Daemon::api_procedure_prompt},
      {{.name = "procedure.answer",
        .summary = "answers the open prompt: confirm (the run goes on) or abort (the run is "
                   "aborted)",
        .access = Access::answer,
        .params = {Param::string("prompt_id", 64).required().doc("the open prompt's prompt_id"),
                   Param::choice("answer", {"confirm", "abort"}).required(),
                   Param::string("note", 500).doc("recorded with the answer")}},
       &Daemon::api_procedure_answer},
      {{.name = "sessions.list",
        .summary = "the latest sessions with their outcome, a page at a time (oldest first)",
        .params = {Param::integer("limit", {.min = 1, .max = static_cast<double>(kMaxSessionPage)})
                       .doc("sessions in the page (default 50)"),
                   Param::string("before", kSessionIdMaxLength)
                       .doc("only sessions older than this session id (the last page's "
                            "next_before)")}},
       &Daemon::api_sessions_list},
      {{.name = "sessions.show",
        .summary = "a session's result.json (or, for a run that did not finish, what it left)",
        .params = {Param::string("id", 1024).required().doc("a session id")}},
       &Daemon::api_sessions_show},
  };
  return table;
}

std::vector<api::MethodSpec> Daemon::api_methods() {
  std::vector<api::MethodSpec> out;
  for (const auto& e : api_table())
    out.push_back(e.spec);
  return out;
}

void Daemon::register_api() {
  for (const char* stream : {"attitude", "table", "events", "progress", "captures"})
    server_->add_stream(stream);
  for (const auto& entry : api_table()) {
    api::MethodSpec spec = entry.spec;
    // Manual commands are refused while a procedure runs, before anyone's motion ownership is
    // looked at: the run's own client owns motion, and "busy" would hide why.
    if (entry.manual)
      spec.gate = [this]() -> Result<void> {
        if (const auto* running = runs_->procedure())
          return Error(api::Code::procedure_running,
                       "procedure " + running->name +
                           " is running: abort it first (rigctl abort) to command the rig by hand");
        if (shutting_down_) return Error(Errc::busy, "the daemon is shutting down");
        return ok();
      };
    spec.handler = [this, handle = entry.handle](const json& p, const ClientInfo& c, Reply reply) {
      (this->*handle)(p, c, std::move(reply));
    };
    server_->add_method(std::move(spec));
  }
}

void Daemon::heavy(const ClientInfo& c, const std::string& what, Reply reply, HeavyWork work) {
  auto answer = std::make_shared<HeavyAnswer>();
  auto queued = jobs_->submit(
      c.id, what,
      [answer, what, work = std::move(work)](const api::JobPool::Cancel& cancel) {
        try {
          *answer = work(cancel);
        } catch (const std::exception& e) {
          *answer = api::RpcError{static_cast<int>(api::Code::internal_error),
                                  fmt::format("'{}' failed inside the daemon: {} (a bug: please "
                                              "report it with the daemon log)",
                                              what, e.what()),
                                  nullptr};
        }
      },
      [answer, reply]() mutable {
        if (auto* error = std::get_if<api::RpcError>(answer.get()))
          return reply.fail(std::move(*error));
        reply.result(std::move(std::get<json>(*answer)));
      });
  if (!queued) reply.fail(queued.error());
}

void Daemon::heavy_then(const ClientInfo& c, const std::string& what, Reply reply,
                        std::function<void()> work, std::function<void()> then) {
  auto queued = jobs_->submit(
      c.id, what,
      [work = std::move(work)](const api::JobPool::Cancel&) {
        try {
          work();
        } catch (const std::exception&) {
          // `then` finds nothing made and answers so
        }
      },
      std::move(then));
  if (!queued) reply.fail(queued.error());
}

// ---- The handlers, in the order of the table. ----

void Daemon::api_status(ApiArgs, const ClientInfo&, Reply reply) {
  reply.result(status_json());
}

void Daemon::api_table_enable(ApiArgs p, const ClientInfo&, Reply reply) {
  set_drives(p["on"].get<bool>(), done_reply(reply));
}

void Daemon::api_table_move(ApiArgs p, const ClientInfo&, Reply reply) {
  math::AxisAngles target;
  if (p.contains("pose")) {
    auto pose = table::pose_from(target_values(p["pose"]));
    if (!pose) return reply.fail(api::bad_params("parameter 'pose': " + pose.error().message()));
    auto axes = math::axes_for_housing_attitude(geometry_, math::dcm_from_euler(*pose));
    if (!axes) return reply.fail(Error(Errc::unsafe, axes.error().message()));
    target = *axes;
  } else {
    auto axes = table::axes_from(target_values(p["axes"]));
    if (!axes) return reply.fail(api::bad_params("parameter 'axes': " + axes.error().message()));
    if (auto fits = table::check_table_axes(*axes, geometry_.axes); !fits)
      return reply.fail(api::bad_params("parameter 'axes': " + fits.error().message()));
    target = *axes;
  }
  auto f = api::fields(p);
  procedure::MoveOptions o;
  o.speed_dps = f.optional_number("speed_dps").value_or(std::nullopt);
  o.accel_dps2 = f.optional_number("accel_dps2").value_or(std::nullopt);
  const bool wait = f.boolean_or("wait", true).value_or(true);
  o.timeout = wait ? procedure::Seconds(f.number_or("timeout_s", 120).value_or(120))
                   : procedure::Seconds(0);
  move_axes(target, o, [this, reply, target](Result<void> r) mutable {
    if (!r) return reply.fail(r.error());
    json out = {{"target", axes_json(target)}};
    // Where the axes are (a continuous axis reads in (-180, 180] after the shortest way).
    if (const auto status = supervisor_->status()) out["position"] = axes_json(status->positions());
    reply.result(out);
  });
}

void Daemon::api_table_rate(ApiArgs p, const ClientInfo&, Reply reply) {
  auto f = api::fields(p);
  const auto axis = table::axis_from_name(p["axis"].get<std::string>());
  supervisor_->set_rate(*axis, p["rate_dps"].get<double>(),
                        f.number_or("accel_dps2", config_.table.accel_dps2).value_or(1),
                        done_reply(reply));
}

void Daemon::api_table_hold(ApiArgs p, const ClientInfo&, Reply reply) {
  std::optional<table::Axis> axis;
  if (p.contains("axis")) axis = table::axis_from_name(p["axis"].get<std::string>());
  supervisor_->hold(axis, done_reply(reply));
}

void Daemon::api_table_stop(ApiArgs, const ClientInfo& c, Reply reply) {
  // Safety first: every client may stop the table, and a stop also aborts a running procedure.
  std::string reason = "table.stop by " + c.describe();
  if (runs_->running()) abort_procedure(reason);
  supervisor_->stop(reason, done_reply(reply));
}

void Daemon::api_table_fault_reset(ApiArgs, const ClientInfo&, Reply reply) {
  supervisor_->fault_reset(done_reply(reply));
}

void Daemon::api_ins_power(ApiArgs p, const ClientInfo&, Reply reply) {
  set_ins_power(p["on"].get<bool>(), done_reply(reply));
}

void Daemon::api_ins_start(ApiArgs p, const ClientInfo&, Reply reply) {
  auto f = api::fields(p);
  const bool aligned = f.string_or("until", "operational").value_or("operational") == "aligned";
  const double timeout = f.number_or("timeout_s", 60).value_or(60);
  ins_machine_->start(aligned, procedure::Seconds(timeout), [this, reply](Result<void> r) mutable {
    if (!r) return reply.fail(r.error());
    reply.result(
        {{"state", ins_machine_->state().word}, {"node_state", ins::describe(ins_->node_state())}});
  });
}

void Daemon::api_ins_stop(ApiArgs, const ClientInfo&, Reply reply) {
  ins_machine_->stop([this, reply](Result<void> r) mutable {
    if (!r) return reply.fail(r.error());
    reply.result(
        {{"state", ins_machine_->state().word}, {"node_state", ins::describe(ins_->node_state())}});
  });
}

void Daemon::api_ins_parameters(ApiArgs, const ClientInfo&, Reply reply) {
  auto reads = std::make_shared<ParameterReads>();
  // The last read to arrive answers; the INS's identity is kept (the session name uses it).
  auto answer = [this, reads, reply]() mutable {
    if (reads->error) return reply.fail(*reads->error);
    identity_ = reads->identity;
    reply.result(parameters_json(*reads));
  };
  // Each read keeps its value in its slot, or the first error, and counts down.
  auto into = [reads, answer](auto slot) {
    return [reads, answer, slot](auto r) mutable {
      if (r)
        (*reads).*slot = *r;
      else if (!reads->error)
        reads->error = r.error().context("reading the INS parameters");
      if (--reads->left == 0) answer();
    };
  };
  // Four reads queued on the INS at once (its SDO client runs them in turn); one answer.
  ins_->read_identity(into(&ParameterReads::identity));
  ins_->read_pending(into(&ParameterReads::pending));
  ins_->read_active(into(&ParameterReads::active));
  ins_->read_stored_crc(into(&ParameterReads::stored_crc));
}

void Daemon::api_ins_restore(ApiArgs p, const ClientInfo& c, Reply reply) {
  const std::string id = p["session"].get<std::string>();
  std::string override_reason;
  if (auto it = p.find("override_limit"); it != p.end() && it->is_string()) {
    override_reason = it->get<std::string>();
    if (override_reason.find_first_not_of(" \t") == std::string::npos)
      return reply.fail(api::bad_params(
          "parameter 'override_limit' must say why the limit is overridden (it is recorded)"));
  }
  // The session's manifest, its as-found set and the restore's procedure are checked on the
  // pool (a session's files can be large); the run starts back on the loop.
  struct Check {
    std::optional<api::RpcError> refusal;
    std::optional<ins::ParameterSet> set;  ///< none: the session wrote sensor blocks only
    json blocks = json::array();
    std::optional<procedure::Procedure> procedure;
    std::optional<procedure::Plan> timeline;
  };
  auto check = std::make_shared<Check>();
  heavy_then(
      c, "ins.restore", reply,
      [check, id, overriding = !override_reason.empty(), limits = rig_limits(),
       options = plan_options(), sessions_dir = config_.sessions_dir,
       who = c.describe()]() mutable {
        auto refuse = [&](const Error& e) { check->refusal = api::to_rpc_error(e); };
        auto dir = resolve_session_dir(sessions_dir, id);
        if (!dir) {
          if (dir.error() == Errc::invalid_argument)
            return refuse(api::bad_params("parameter 'session': " + dir.error().message()));
          return refuse(dir.error());
        }
        // A record to restore from must be the record that was written.
        if (auto intact = verify_manifest(*dir); !intact)
          return refuse(Error(Errc::failed, "session " + id +
                                                " does not match its manifest, so its as-found "
                                                "set cannot be trusted: " +
                                                intact.error().message()));
        auto found = as_found(*dir, id);
        if (!found) return refuse(found.error());
        const ins::ParameterSet none{};
        const ins::ParameterSet* set = found->set ? &*found->set : &none;
        const double largest =
            std::max({std::abs(set->roll_deg), std::abs(set->pitch_deg), std::abs(set->yaw_deg)});
        std::optional<double> limit;
        if (overriding && largest > limits.misalignment_limit_deg) {
          limit = std::min(procedure::kInsMisalignmentRangeDeg, std::ceil(largest * 1e6) / 1e6);
          limits.misalignment_limit_deg = *limit;
        }
        auto text = restore_procedure_text(id, *found, limit, who);
        auto checked = procedure::validate_text(text, "ins-restore (written by rigd)", {}, limits);
        if (!checked.ok()) {
          if (largest > limits.misalignment_limit_deg)
            return refuse(Error(
                Errc::out_of_range,
                fmt::format("session {} found {} in the INS: {:g} deg is beyond the rig's "
                            "misalignment limit of {:g} deg, so it is not restored; to restore it "
                            "anyway under supervision, say why: rigctl ins restore {} "
                            "--override-limit \"REASON\" (API: override_limit; recorded in the "
                            "restore's session)",
                            id, set->text(), largest, limits.misalignment_limit_deg, id)));
          check->refusal = invalid(checked.diagnostics);
          return;
        }
        check->set = found->set;
        for (const auto& b : found->blocks)
          check->blocks.push_back(
              {{"key", b.key}, {"values", b.values.values}, {"enabled", b.values.enabled}});
        check->timeline = timeline_of(*checked.procedure, options);
        check->procedure = std::move(*checked.procedure);
      },
      [this, check, id, override_reason, c, reply]() mutable {
        if (check->refusal) return reply.fail(*check->refusal);
        json annotations = run_annotations(c, "");
        annotations.update(
            json{{"restore",
                  {{"from_session", id},
                   {"requested_by", c.describe()},
                   {"set", check->set ? set_json(check->set->on_wire()) : json(nullptr)},
                   {"blocks", check->blocks},
                   {"override_limit",
                    override_reason.empty() ? json(nullptr) : json(override_reason)}}}});
        if (!override_reason.empty())
          event("limit_override", fmt::format("ins.restore of session {} by {} overrides the "
                                              "misalignment limit: {}",
                                              id, c.describe(), override_reason));
        auto started =
            runs_->start(std::move(*check->procedure), {}, annotations, std::move(check->timeline));
        if (!started) return reply.fail(started.error());
        // Answered when the restore's run has ended, with what it left in the INS.
        runs_->when_finished([reply, started = *started](const json& result) mutable {
          // Restored when the upload passed, whatever came after it (a SIGTERM during the upload
          // lets it finish and marks the run aborted).
          const json* upload = nullptr;
          if (auto u = result.find("uploads"); u != result.end() && u->is_array() && !u->empty())
            upload = &u->back();
          if (!upload || !upload->is_object() || !upload->contains("pass") ||
              (*upload)["pass"] != true) {
            json_input::Fields r(result, "result");
            return reply.fail(
                Error(Errc::failed,
                      "the restore did not complete: " + r.string_or("reason", "").value_or("") +
                          " (session " + r.string_or("session", "").value_or("") + " records it)"));
          }
          json out = started;
          for (auto [from, to] : {std::pair{"previous", "as_found"}, std::pair{"active", "as_left"},
                                  std::pair{"crc", "stored_crc"}, std::pair{"written", "restored"}})
            out[to] = upload->contains(from) ? (*upload)[from] : json(nullptr);
          reply.result(out);
        });
      });
}

void Daemon::api_capture(ApiArgs p, const ClientInfo&, Reply reply) {
  auto f = api::fields(p);
  procedure::CaptureOptions o;
  o.name = f.string_or("name", "manual").value_or("manual");
  if (auto named = procedure::check_capture_name(o.name); !named)
    return reply.fail(api::bad_params("parameter 'name': " + named.error().message()));
  if (auto length = capture_length(p, o); !length) return reply.fail(length.error());
  o.imu = p.value("imu", false);
  // Refused with what the INS really is doing (off, booting, pre-operational, not aligned,
  // silent), not later with a stale-attitude timeout that blames the CAN link.
  if (auto state = ins_machine_->state(); !state.ready)
    return reply.fail(Error(Errc::failed, "capture refused: " + state.detail));
  capture(o, [reply, until = o.until_sigma_deg](Result<procedure::CaptureResult> r) mutable {
    if (!r) return reply.fail(r.error());
    json out = procedure::to_json(*r);
    // The caller judges an until-sigma capture that ended at max_s (a procedure's step fails).
    if (until) out["sigma_reached"] = r->mean_sigma_deg && r->mean_sigma_deg->maxCoeff() <= *until;
    reply.result(out);
  });
}

void Daemon::api_procedure_validate(ApiArgs p, const ClientInfo& c, Reply reply) {
  auto file = procedure_file(p, config_);
  if (!file) return reply.fail(file.error());
  heavy(c, "procedure.validate", std::move(reply),
        [file = *file, overrides = overrides_of(p),
         limits = rig_limits()](const api::JobPool::Cancel&) -> HeavyAnswer {
          auto v = procedure::validate_file(file, overrides, limits);
          if (!v.ok()) return invalid(v.diagnostics);
          std::size_t steps =
              v.procedure->setup.size() + v.procedure->main.size() + v.procedure->teardown.size();
          return json{{"valid", true}, {"name", v.procedure->name}, {"steps", steps}};
        });
}

void Daemon::api_procedure_plan(ApiArgs p, const ClientInfo& c, Reply reply) {
  auto file = procedure_file(p, config_);
  if (!file) return reply.fail(file.error());
  auto options = plan_options();  // where the table stands now, copied for the job
  options.order = api::fields(p).boolean_or("order", false).value_or(false);
  heavy(c, "procedure.plan", std::move(reply),
        [file = *file, overrides = overrides_of(p),
         options](const api::JobPool::Cancel& cancel) -> HeavyAnswer {
          auto planned = procedure::plan_file(file, overrides, options);
          if (cancel.requested()) return api::to_rpc_error(cancel.check().error());
          if (!planned.plan) return invalid(planned.diagnostics);
          return procedure::to_json(*planned.plan);
        });
}

/// What a run's start needs from the pool: the validated procedure and its timeline.
struct Daemon::Checked {
  procedure::Validation validation;
  std::optional<procedure::Plan> timeline;
};

void Daemon::api_procedure_run(ApiArgs p, const ClientInfo& c, Reply reply) {
  if (const auto* running = runs_->procedure())
    return reply.fail(Error(api::Code::procedure_running,
                            "procedure " + running->name +
                                " is already running: wait for it or abort it (rigctl abort)"));
  auto file = procedure_file(p, config_);
  if (!file) return reply.fail(file.error());
  // Measured against reference equipment out of calibration, a result is not traceable:
  // refused before anything moves, unless a supervisor says why it goes ahead.
  std::string override_reason;
  if (auto it = p.find("override_calibration_due"); it != p.end() && it->is_string())
    override_reason = it->get<std::string>();
  auto in_date = reference_in_date(config_.rig, utc_date_today());
  if (in_date) override_reason.clear();  // nothing was overridden
  auto overrides = overrides_of(p);
  // Validated and timed on the pool; started back on the loop.
  auto checked = std::make_shared<Checked>();
  heavy_then(
      c, "procedure.run", reply,
      [checked, file = *file, overrides, limits = rig_limits(), options = plan_options()] {
        checked->validation = procedure::validate_file(file, overrides, limits);
        if (checked->validation.ok())
          checked->timeline = timeline_of(*checked->validation.procedure, options);
      },
      [this, checked, overrides, override_reason, in_date, c, reply]() mutable {
        auto& v = checked->validation;
        if (!v.ok()) return reply.fail(invalid(v.diagnostics));
        if (!in_date) {
          if (override_reason.find_first_not_of(" \t") == std::string::npos)
            return reply.fail(in_date.error());
          event("calibration_due_override",
                fmt::format("{} runs {} with the reference equipment past its calibration due "
                            "date {}: {}",
                            c.describe(), v.procedure->name, config_.rig.calibration_due,
                            override_reason));
        }
        reply.finish(runs_->start(std::move(*v.procedure), overrides,
                                  run_annotations(c, override_reason),
                                  std::move(checked->timeline)));
      });
}

void Daemon::api_procedure_abort(ApiArgs, const ClientInfo& c, Reply reply) {
  if (!runs_->running()) return reply.fail(Error(Errc::not_found, "no procedure is running"));
  abort_procedure("procedure.abort by " + c.describe());
  reply.result(json::object());
}

void Daemon::api_procedure_status(ApiArgs, const ClientInfo&, Reply reply) {
  reply.result(runs_->status_json());
}

void Daemon::api_procedure_prompt(ApiArgs, const ClientInfo&, Reply reply) {
  reply.result(prompt_json());
}

void Daemon::api_procedure_answer(ApiArgs p, const ClientInfo& c, Reply reply) {
  const std::string id = p["prompt_id"].get<std::string>();
  if (!prompt_)
    return reply.fail(Error(Errc::not_found,
                            "no prompt is open (it was answered, timed out or its run ended): "
                            "rigctl prompt shows the open one"));
  if (prompt_->id != id)
    return reply.fail(Error(Errc::not_found, "prompt " + shown_text(id, 64) +
                                                 " is not the open one: the open prompt is '" +
                                                 prompt_->id + "' at " + prompt_->request.step +
                                                 " (rigctl prompt shows it)"));
  procedure::PromptAnswer a;
  a.prompt_id = id;
  a.confirmed = p["answer"].get<std::string>() == "confirm";
  a.note = p.contains("note") ? p["note"].get<std::string>() : "";
  a.by = c.describe();
  a.via = c.address.empty() ? "unix" : "web";
  a.opened = prompt_->opened;
  a.answered = std::chrono::system_clock::now();
  const auto step = prompt_->request.step, name = prompt_->request.name;
  event(json{{"kind", "prompt_answered"},
             {"prompt_id", id},
             {"step", step},
             {"answer", a.confirmed ? "confirm" : "abort"},
             {"note", a.note},
             {"by", a.by},
             {"via", a.via},
             {"message", step + " " + name + ": " + (a.confirmed ? "confirmed" : "aborted") +
                             " by " + a.by + (a.note.empty() ? "" : ": " + a.note)}});
  json out = {{"prompt_id", id}, {"step", step}, {"answer", a.confirmed ? "confirm" : "abort"}};
  finish_prompt(std::move(a));
  reply.result(std::move(out));
}

void Daemon::api_sessions_list(ApiArgs p, const ClientInfo& c, Reply reply) {
  auto request = session_page_request(p);
  if (!request) return reply.fail(api::bad_params(request.error().message()));
  heavy(c, "sessions.list", std::move(reply),
        [index = sessions_.get(), request = *request](const api::JobPool::Cancel&) -> HeavyAnswer {
          return to_json(index->page(request.limit, request.before));
        });
}

void Daemon::api_sessions_show(ApiArgs p, const ClientInfo& c, Reply reply) {
  heavy(c, "sessions.show", std::move(reply),
        [sessions_dir = config_.sessions_dir, index = sessions_.get(),
         id = p["id"].get<std::string>()](const api::JobPool::Cancel&) -> HeavyAnswer {
          auto dir = resolve_session_dir(sessions_dir, id);
          if (!dir) {
            if (dir.error() == Errc::invalid_argument)
              return api::to_rpc_error(api::bad_params("parameter 'id': " + dir.error().message()));
            return api::to_rpc_error(dir.error());
          }
          auto result = json_input::read_file(*dir / "result.json", file_kind::session_file);
          if (result) return std::move(*result);
          if (result.error() != Errc::not_found) return api::to_rpc_error(result.error());
          // A run that did not finish has no result: say what it left instead.
          if (auto info = index->find(id)) {
            json out = {{"session", id},
                        {"procedure", info->procedure},
                        {"outcome", info->outcome},
                        {"started", info->started},
                        {"path", info->path.string()}};
            if (auto note = json_input::read_file(*dir / "interrupted", file_kind::session_file);
                note && note->is_object())
              out["interrupted"] = *note;
            return out;
          }
          return api::to_rpc_error(Error(Errc::not_found, "session " + id + " has no result.json"));
        });
}

}  // namespace rig::daemon
