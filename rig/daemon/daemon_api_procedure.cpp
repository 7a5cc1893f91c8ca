// The control API's procedure methods (procedure.validate, plan, run, abort, status, prompt,
// answer): their table entries and handlers. The checks and the plan run on the heavy pool.
#include <fmt/format.h>

#include "rig/base/shown_text.hpp"
#include "rig/daemon/daemon.hpp"
#include "rig/daemon/daemon_api_detail.hpp"

namespace rig::daemon {

using namespace api_detail;

std::vector<Daemon::ApiEntry> Daemon::ApiTables::procedure() {
  return {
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
  };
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
  reply.result(prompts_.to_json());
}

void Daemon::api_procedure_answer(ApiArgs p, const ClientInfo& c, Reply reply) {
  procedure::PromptAnswer a;
  a.prompt_id = p["prompt_id"].get<std::string>();
  a.confirmed = p["answer"].get<std::string>() == "confirm";
  a.note = p.contains("note") ? p["note"].get<std::string>() : "";
  a.by = c.describe();
  a.via = c.address.empty() ? "unix" : "web";
  auto answered = prompts_.answer(std::move(a));
  if (!answered) return reply.fail(answered.error());
  reply.result(std::move(*answered));
}

}  // namespace rig::daemon
