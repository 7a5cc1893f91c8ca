// The control API methods of /work API list (ICD E), registered on the api::Server.
#include <fmt/format.h>

#include <fstream>
#include <sstream>

#include "rig/api/server.hpp"
#include "rig/daemon/daemon.hpp"
#include "rig/math/table_kinematics.hpp"
#include "rig/procedure/procedure.hpp"

namespace rig::daemon {

using json = nlohmann::json;
using api::ClientInfo;
using api::Reply;

namespace {

#define RIG_PARAM(var, expr) \
  auto var = (expr);         \
  if (!var) return reply.fail(var.error())

Result<procedure::Overrides> overrides_of(const json& p) {
  procedure::Overrides o;
  if (!p.contains("set")) return o;
  const json& set = p["set"];
  if (!set.is_object())
    return api::bad_params("parameter 'set' must be an object {name: value}, got " +
                           api::describe(set));
  for (auto it = set.begin(); it != set.end(); ++it)
    o[it.key()] = it->is_string() ? it->get<std::string>() : it->dump();
  return o;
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

json axes_json(const math::AxisAngles& a) {
  return {{"inner", a.inner_deg}, {"middle", a.middle_deg}, {"outer", a.outer_deg}};
}

json capture_json(const procedure::CaptureResult& c) {
  auto e = math::euler_from_quaternion(c.mean);
  auto q = math::canonical(c.mean);
  return {{"name", c.name},
          {"mean_deg", {{"roll", e.roll_deg}, {"pitch", e.pitch_deg}, {"heading", e.heading_deg}}},
          {"quaternion", {q.w(), q.x(), q.y(), q.z()}},
          {"spread_deg", c.spread_deg},
          {"std_deg", {{"roll", c.std_deg.x()}, {"pitch", c.std_deg.y()}, {"yaw", c.std_deg.z()}}},
          {"samples", c.samples},
          {"lost", c.lost},
          {"compensated", c.compensated},
          {"axes", axes_json(c.axes)}};
}

json set_json(const ins::ParameterSet& s) {
  return {{"roll", s.roll_deg}, {"pitch", s.pitch_deg}, {"yaw", s.yaw_deg}, {"enabled", s.enabled}};
}

std::string read_file(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace

void Daemon::register_api() {
  auto& s = *server_;
  for (const char* stream : {"attitude", "table", "events", "progress"})
    s.add_stream(stream);

  // A manual motion method: refused while a procedure runs (1007).
  auto manual = [this](std::string name, api::Handler h) {
    server_->register_motion_method(std::move(name), [this, h](const json& p, const ClientInfo& c,
                                                               Reply reply) {
      if (run_)
        return reply.fail(Error(api::Code::procedure_running,
                                "procedure " + run_->procedure.name +
                                    " is running: manual motion refused (procedure.abort first)"));
      if (shutting_down_) return reply.fail(Error(Errc::busy, "the daemon is shutting down"));
      h(p, c, reply);
    });
  };
  auto done_reply = [](Reply reply) {
    return [reply](Result<void> r) mutable {
      if (!r) return reply.fail(r.error());
      reply.result(json::object());
    };
  };

  s.register_call("status",
                  [this](const json&, const ClientInfo&) -> Result<json> { return status_json(); });

  manual("table.enable", [this, done_reply](const json& p, const ClientInfo&, Reply reply) {
    RIG_PARAM(bad, api::reject_unknown(p, {"on"}, "table.enable"));
    RIG_PARAM(on, api::require_bool(p, "on"));
    supervisor_->enable_drives(*on, done_reply(reply));
  });

  manual("table.move", [this](const json& p, const ClientInfo&, Reply reply) {
    RIG_PARAM(bad, api::reject_unknown(
                       p, {"pose", "axes", "speed_dps", "accel_dps2", "wait", "timeout_s"},
                       "table.move"));
    RIG_PARAM(speed, api::optional_number(p, "speed_dps", {.min = 0.001}));
    RIG_PARAM(accel, api::optional_number(p, "accel_dps2", {.min = 0.001}));
    RIG_PARAM(wait, api::optional_bool(p, "wait"));
    RIG_PARAM(timeout, api::optional_number(p, "timeout_s", {.min = 0.1, .max = 86400}));
    math::AxisAngles target;
    if (p.contains("pose") == p.contains("axes"))
      return reply.fail(
          api::bad_params("give exactly one of 'pose' {roll, pitch, heading} and "
                          "'axes' {inner, middle, outer}"));
    if (p.contains("pose")) {
      RIG_PARAM(pose, api::require_object(p, "pose"));
      RIG_PARAM(roll, api::require_number(*pose, "roll"));
      RIG_PARAM(pitch, api::require_number(*pose, "pitch", {.min = -90, .max = 90}));
      RIG_PARAM(heading, api::require_number(*pose, "heading"));
      auto axes = math::axes_for_housing_attitude(geometry_,
                                                  math::dcm_from_euler({*roll, *pitch, *heading}));
      if (!axes) return reply.fail(Error(Errc::unsafe, axes.error().message()));
      target = *axes;
    } else {
      RIG_PARAM(axes, api::require_object(p, "axes"));
      RIG_PARAM(inner, api::require_number(*axes, "inner"));
      RIG_PARAM(outer, api::require_number(*axes, "outer"));
      RIG_PARAM(middle, api::optional_number(*axes, "middle"));
      target = {*inner, middle->value_or(0.0), *outer};
    }
    procedure::MoveOptions o;
    o.speed_dps = *speed;
    o.accel_dps2 = *accel;
    o.timeout =
        wait->value_or(true) ? procedure::Seconds(timeout->value_or(120)) : procedure::Seconds(0);
    move_axes(target, o, [reply, target](Result<void> r) mutable {
      if (!r) return reply.fail(r.error());
      reply.result({{"axes", axes_json(target)}});
    });
  });

  manual("table.rate", [this, done_reply](const json& p, const ClientInfo&, Reply reply) {
    RIG_PARAM(bad, api::reject_unknown(p, {"axis", "rate_dps", "accel_dps2"}, "table.rate"));
    RIG_PARAM(axis, api::require_choice(p, "axis", {"inner", "middle", "outer"}));
    RIG_PARAM(rate, api::require_number(p, "rate_dps"));
    RIG_PARAM(accel, api::optional_number(p, "accel_dps2", {.min = 0.001}));
    table::Axis a = *axis == "inner"    ? table::Axis::inner
                    : *axis == "middle" ? table::Axis::middle
                                        : table::Axis::outer;
    supervisor_->set_rate(a, *rate, accel->value_or(config_.table.accel_dps2), done_reply(reply));
  });

  manual("table.hold", [this, done_reply](const json& p, const ClientInfo&, Reply reply) {
    RIG_PARAM(bad, api::reject_unknown(p, {"axis"}, "table.hold"));
    std::optional<table::Axis> axis;
    if (p.contains("axis")) {
      RIG_PARAM(name, api::require_choice(p, "axis", {"inner", "middle", "outer"}));
      axis = *name == "inner"    ? table::Axis::inner
             : *name == "middle" ? table::Axis::middle
                                 : table::Axis::outer;
    }
    supervisor_->hold(axis, done_reply(reply));
  });

  // Safety first: every client may stop the table, and a stop also aborts a running procedure.
  s.register_method("table.stop",
                    [this, done_reply](const json&, const ClientInfo& c, Reply reply) {
                      std::string reason = "table.stop by " + c.describe();
                      if (run_) abort_procedure(reason);
                      supervisor_->stop(reason, done_reply(reply));
                    });

  manual("table.fault_reset", [this, done_reply](const json&, const ClientInfo&, Reply reply) {
    supervisor_->fault_reset(done_reply(reply));
  });

  manual("ins.power", [this, done_reply](const json& p, const ClientInfo&, Reply reply) {
    RIG_PARAM(bad, api::reject_unknown(p, {"on"}, "ins.power"));
    RIG_PARAM(on, api::require_bool(p, "on"));
    set_ins_power(*on, done_reply(reply));
  });

  s.register_method("ins.parameters", [this](const json&, const ClientInfo&, Reply reply) {
    auto out = std::make_shared<json>(json::object());
    auto fail = [reply](const Error& e) mutable {
      reply.fail(e.context("reading the INS parameters"));
    };
    ins_->read_identity([this, out, reply, fail](Result<ins::Identity> id) mutable {
      if (!id) return fail(id.error());
      identity_ = *id;
      (*out)["identity"] = {{"vendor_id", id->vendor_id},
                            {"product_code", id->product_code},
                            {"revision", id->revision},
                            {"serial", id->serial}};
      ins_->read_pending([this, out, reply, fail](Result<ins::ParameterSet> pending) mutable {
        if (!pending) return fail(pending.error());
        (*out)["pending"] = set_json(*pending);
        ins_->read_active(
            [this, out, reply, fail, pending = *pending](Result<ins::ParameterSet> active) mutable {
              if (!active) return fail(active.error());
              (*out)["active"] = set_json(*active);
              ins_->read_stored_crc(
                  [out, reply, fail, pending, active = *active](Result<std::uint32_t> crc) mutable {
                    if (!crc) return fail(crc.error());
                    (*out)["stored_crc"] = *crc;
                    (*out)["expected_crc"] = ins::expected_crc(pending);
                    (*out)["active_crc"] = ins::expected_crc(active);
                    reply.result(*out);
                  });
            });
      });
    });
  });

  manual("ins.restore", [this](const json& p, const ClientInfo&, Reply reply) {
    RIG_PARAM(bad, api::reject_unknown(p, {"session"}, "ins.restore"));
    RIG_PARAM(id, api::require_string(p, "session"));
    auto path = config_.sessions_dir / *id;
    auto result = json::parse(read_file(path / "result.json"), nullptr, false);
    if (!result.is_object())
      return reply.fail(Error(Errc::not_found, "session " + *id + " has no result.json"));
    // The set the INS had before the run's first upload: upload.previous.pending.
    const json* previous = nullptr;
    auto pick = [&](const json& u) {
      if (!previous && u.is_object() && u.contains("previous") && u["previous"].is_object() &&
          u["previous"].contains("pending") && u["previous"]["pending"].is_object())
        previous = &u["previous"]["pending"];
    };
    if (result.contains("uploads") && result["uploads"].is_array())
      for (const auto& u : result["uploads"])
        pick(u);
    if (result.contains("upload")) pick(result["upload"]);
    if (!previous)
      return reply.fail(Error(Errc::not_found, "session " + *id +
                                                   " recorded no previous parameter set (no "
                                                   "upload in it)"));
    ins::ParameterSet set;
    set.roll_deg = previous->value("roll", previous->value("roll_deg", 0.0));
    set.pitch_deg = previous->value("pitch", previous->value("pitch_deg", 0.0));
    set.yaw_deg = previous->value("yaw", previous->value("yaw_deg", 0.0));
    set.enabled = previous->value("enabled", false);
    if (restoring_.exchange(true))
      return reply.fail(Error(Errc::busy, "another ins.restore is in progress"));
    if (restore_thread_.joinable()) restore_thread_.join();  // the previous one, finished
    // All-or-nothing, like the upload: write, read back, store, re-power, read active and CRC.
    // On its own thread (the calls wait on the loop); a shutdown waits for it to finish.
    restore_thread_ = std::thread([this, set, reply]() mutable {
      auto restored = [this, &set]() -> Result<json> {
        DaemonRigOps ops(*this);
        if (auto r = ops.write_misalignment(set); !r) return r.error();
        auto back = ops.read_pending();
        if (!back) return back.error();
        if (!(*back == set))
          return Error(Errc::failed, "read-back differs from what was written; not stored");
        if (auto r = ops.store_parameters(); !r) return r.error();
        if (auto r = ops.power_cycle(procedure::Seconds(2), procedure::Seconds(30)); !r)
          return r.error();
        auto active = ops.read_active();
        if (!active) return active.error();
        auto crc = ops.read_stored_crc();
        if (!crc) return crc.error();
        if (!(*active == set) || *crc != ins::expected_crc(set))
          return Error(Errc::failed,
                       fmt::format("after the re-power the active set or its CRC differs "
                                   "(CRC 0x{:08x}, expected 0x{:08x})",
                                   *crc, ins::expected_crc(set)));
        return json{{"restored", set_json(set)}, {"stored_crc", *crc}};
      }();
      restoring_ = false;  // before the reply: a script may run a procedure right after it
      if (!restored) return reply.fail(restored.error().context("restoring the INS parameters"));
      reply.result(*restored);
    });
  });

  manual("capture", [this](const json& p, const ClientInfo&, Reply reply) {
    RIG_PARAM(bad, api::reject_unknown(p, {"duration_s", "name"}, "capture"));
    RIG_PARAM(duration, api::require_number(p, "duration_s", {.min = 0.1, .max = 3600}));
    RIG_PARAM(name, api::optional_string(p, "name"));
    procedure::CaptureOptions o;
    o.name = name->value_or("manual");
    o.duration = procedure::Seconds(*duration);
    capture(o, [reply](Result<procedure::CaptureResult> r) mutable {
      if (!r) return reply.fail(r.error());
      reply.result(capture_json(*r));
    });
  });

  s.register_method("procedure.validate", [this](const json& p, const ClientInfo&, Reply reply) {
    RIG_PARAM(bad, api::reject_unknown(p, {"path", "set"}, "procedure.validate"));
    RIG_PARAM(path, api::require_string(p, "path"));
    RIG_PARAM(overrides, overrides_of(p));
    auto v = procedure::validate_file(*path, *overrides, rig_limits());
    if (!v.ok()) return reply.fail(invalid(v.diagnostics));
    std::size_t steps =
        v.procedure->setup.size() + v.procedure->main.size() + v.procedure->teardown.size();
    reply.result({{"valid", true}, {"name", v.procedure->name}, {"steps", steps}});
  });

  server_->register_motion_method(
      "procedure.run", [this](const json& p, const ClientInfo&, Reply reply) {
        RIG_PARAM(bad, api::reject_unknown(p, {"path", "set"}, "procedure.run"));
        RIG_PARAM(path, api::require_string(p, "path"));
        RIG_PARAM(overrides, overrides_of(p));
        if (run_)
          return reply.fail(Error(api::Code::procedure_running,
                                  "procedure " + run_->procedure.name + " is already running"));
        if (restoring_)
          return reply.fail(Error(Errc::busy,
                                  "the INS parameters are being restored (ins.restore); run the "
                                  "procedure when that has finished"));
        auto v = procedure::validate_file(*path, *overrides, rig_limits());
        if (!v.ok()) return reply.fail(invalid(v.diagnostics));
        reply.finish(start_run(std::move(*v.procedure), *overrides));
      });

  s.register_method("procedure.abort", [this](const json&, const ClientInfo& c, Reply reply) {
    if (!run_) return reply.fail(Error(Errc::not_found, "no procedure is running"));
    abort_procedure("procedure.abort by " + c.describe());
    reply.result(json::object());
  });

  s.register_call("procedure.status", [this](const json&, const ClientInfo&) -> Result<json> {
    return procedure_status();
  });

  s.register_call("sessions.list", [this](const json&, const ClientInfo&) -> Result<json> {
    json list = json::array();
    for (const auto& info : list_sessions(config_.sessions_dir))
      list.push_back({{"id", info.id},
                      {"path", info.path.string()},
                      {"procedure", info.procedure},
                      {"outcome", info.outcome},
                      {"started", info.started}});
    return json{{"sessions", list}};
  });

  s.register_call("sessions.show", [this](const json& p, const ClientInfo&) -> Result<json> {
    auto id = api::require_string(p, "id");
    if (!id) return id.error();
    if (id->find('/') != std::string::npos || *id == ".." || id->empty())
      return api::bad_params("parameter 'id' must be a session directory name");
    auto path = config_.sessions_dir / *id;
    if (!std::filesystem::exists(path / "result.json"))
      return Error(Errc::not_found, "no session '" + *id + "' with a result in " +
                                        config_.sessions_dir.string() +
                                        " (sessions.list shows them)");
    auto j = json::parse(read_file(path / "result.json"), nullptr, false);
    if (j.is_discarded()) return Error(Errc::io, (path / "result.json").string() + " is not JSON");
    return j;
  });
}

}  // namespace rig::daemon
