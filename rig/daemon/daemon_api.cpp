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
#include "rig/daemon/daemon_api_detail.hpp"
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

namespace api_detail {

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

}  // namespace api_detail

using namespace api_detail;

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
  // One table per noun, each beside its handlers (daemon_api_<noun>.cpp), in the order of
  // docs/api.md.
  static const std::vector<ApiEntry> table = [] {
    std::vector<ApiEntry> all = {
        {{.name = "status",
          .summary = "the rig's state: table, INS, power, supervisor, procedure, owner"},
         &Daemon::api_status},
    };
    for (auto part : {ApiTables::table(), ApiTables::ins(), ApiTables::capture(),
                      ApiTables::procedure(), ApiTables::sessions()})
      all.insert(all.end(), std::make_move_iterator(part.begin()),
                 std::make_move_iterator(part.end()));
    return all;
  }();
  return table;
}

std::vector<Daemon::ApiEntry> Daemon::ApiTables::ins() {
  return {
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
  };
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

}  // namespace rig::daemon
