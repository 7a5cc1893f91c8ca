#include "rig/daemon/run_control.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <boost/asio/post.hpp>
#include <map>

#include "rig/base/version.hpp"
#include "rig/procedure/budget.hpp"
#include "rig/session/certificate.hpp"
#include "rig/session/embedded_files.hpp"
#include "rig/session/report_markdown.hpp"

namespace rig::daemon {

using json = nlohmann::json;

RunControl::RunControl(boost::asio::io_context& io, const config::RigConfig& config, Rig rig)
    : io_(io), config_(config), rig_(std::move(rig)) {}

RunControl::~RunControl() {
  join_aborted();
}

void RunControl::join_aborted() {
  if (run_ && run_->thread.joinable()) {
    abort_requested_ = true;
    wake();
    run_->thread.join();
  }
}

std::optional<std::uint64_t> RunControl::stops_at_start() const {
  if (!run_) return std::nullopt;
  return run_->stops_at_start;
}

Result<std::shared_ptr<Session>> RunControl::create_session(const procedure::Procedure& procedure,
                                                            const procedure::Overrides& overrides,
                                                            const json& annotations) {
  const auto identity = rig_.ins_identity();
  std::string tag;
  if (identity && identity->serial != 0)
    tag = std::to_string(identity->serial);
  else
    tag = fmt::format("{:03d}", session_ids(config_.sessions_dir).size() + 1);
  auto created =
      Session::create(config_.sessions_dir, procedure.name, tag, std::chrono::system_clock::now());
  if (!created) return created.error();
  std::shared_ptr<Session> session = std::move(*created);
  json set = json::object();
  for (const auto& [k, v] : overrides)
    set[k] = v;
  // What the results database records of the session should rigd die before result.json.
  json run_start = {{"procedure", procedure.name},
                    {"started", iso_time(std::chrono::system_clock::now())}};
  if (annotations.is_object()) run_start.update(annotations);
  if (identity)
    run_start["ins"] = {{"vendor_id", identity->vendor_id},
                        {"product_code", identity->product_code},
                        {"revision", identity->revision},
                        {"serial", identity->serial}};
  for (auto r : {session->write_file("procedure.yaml", procedure.source_text),
                 session->write_file("config.yaml", config_.text),
                 session->write_file("version.txt", std::string(rig::version()) + "\n"),
                 session->write_json("run.json", run_start),
                 session->write_file("ins.dbc", ins_dbc(config_.ins.node_id)),
                 session->write_file("ins.eds", embedded::ins_eds()),
                 session->write_json("parameters.json", {{"overrides", set},
                                                         {"values", procedure.parameter_values()},
                                                         {"procedure_file", procedure.file},
                                                         {"config_file", config_.file.string()}})})
    if (!r) return r.error().context("writing session " + session->path().string());
  return session;
}

Result<json> RunControl::start(procedure::Procedure procedure, procedure::Overrides overrides,
                               json annotations, std::optional<procedure::Plan> timeline) {
  if (run_) return Error(Errc::busy, "procedure " + run_->procedure.name + " is running");
  if (!refused_.empty()) return Error(Errc::busy, refused_);
  auto session = create_session(procedure, overrides, annotations);
  if (!session) return session.error();

  abort_requested_ = false;
  abort_reason_.clear();
  safety_stopped_ = false;
  safety_stop_reason_.clear();
  run_ = std::make_unique<Run>();
  run_->procedure = std::move(procedure);
  run_->overrides = std::move(overrides);
  run_->annotations = std::move(annotations);
  run_->session = *session;
  run_->stops_at_start = rig_.stop_count();
  run_->started = std::chrono::steady_clock::now();
  run_->steps_total =
      run_->procedure.setup.size() + run_->procedure.main.size() + run_->procedure.teardown.size();
  run_->last_step_finished = run_->started;
  if (timeline) {
    for (const auto& step : timeline->steps)
      run_->planned_end_s[{step.phase, step.index}] = step.start_s + step.duration_s;
    run_->planned_total_s = timeline->total_s;
  }
  run_->ops = rig_.make_ops();
  rig_.record_into(*session);
  rig_.event("procedure_started", run_->procedure.name + " in session " + (*session)->id());

  auto options = rig_.run_options;
  options.on_step = [this](const procedure::StepRecord& step) {
    std::string text = fmt::format("{} {}: {}{}", procedure::to_string(step.phase), step.name,
                                   procedure::to_string(step.outcome),
                                   step.message.empty() ? "" : " (" + step.message + ")");
    const auto key = std::make_pair(step.phase, step.index);
    boost::asio::post(io_, [this, text, key] {
      rig_.event("step", text);
      if (!run_) return;
      run_->last_step_finished = std::chrono::steady_clock::now();
      // A step the plan does not time (it takes no time) ends where the one before it did.
      auto it = run_->planned_end_s.upper_bound(key);
      if (it != run_->planned_end_s.begin())
        run_->done_planned_end_s = std::max(run_->done_planned_end_s, std::prev(it)->second);
    });
  };
  Run* run = run_.get();
  run_->thread = std::thread([this, run, options] {
    auto record = procedure::run_procedure(run->procedure, *run->ops, options);
    boost::asio::post(
        io_, [this, record = std::move(record)]() mutable { finished(std::move(record)); });
  });
  return json{{"session", (*session)->id()}, {"path", (*session)->path().string()}};
}

namespace {

/// Writes a finished run's files: result.json, report.md, report.html (the certificate reads
/// the files before it), then finishes the session (the manifest, last). Off the loop: every
/// input is a copy or the session, which nothing else writes into any more. The errors, for
/// the loop to report.
std::vector<std::string> write_session_end(const std::shared_ptr<Session>& session,
                                           const procedure::RunRecord& record, const json& result) {
  std::vector<std::string> errors;
  auto note = [&errors](const Result<void>& r) {
    if (!r) errors.push_back(r.error().message());
  };
  note(session->write_json("result.json", result));
  auto md = report_markdown(record);
  note(md ? session->write_file("report.md", *md)
          : Result<void>(md.error().context("writing report.md")));
  auto html = certificate_html(session->path(), {.manifest_written = false});
  note(html ? session->write_file("report.html", *html)
            : Result<void>(html.error().context("writing report.html")));
  note(session->finish());
  return errors;
}

}  // namespace

void RunControl::finished(procedure::RunRecord record) {
  if (!run_) return;
  if (run_->thread.joinable()) run_->thread.join();
  run_->ended = true;
  if (record.outcome == procedure::Outcome::aborted && !abort_reason_.empty())
    record.reason = abort_reason_;
  auto session = run_->session;
  json result = procedure::to_result_json(record);
  result["session"] = session->id();
  if (run_->annotations.is_object())
    for (auto it = run_->annotations.begin(); it != run_->annotations.end(); ++it)
      result[it.key()] = it.value();
  {
    std::map<std::string, procedure::CaptureResult> captures;
    for (const auto& c : record.captures)
      captures[c.name] = c;
    auto budget = procedure::uncertainty_budget(run_->procedure, captures, rig_.run_options);
    result["uncertainty_budget"] = budget ? *budget : json(nullptr);
  }
  std::string outcome(procedure::to_string(record.outcome));
  rig_.event("procedure_finished", run_->procedure.name + ": " + outcome +
                                       (record.reason.empty() ? "" : " (" + record.reason + ")"));
  rig_.record_into(nullptr);  // from here on nothing but the writes below touches the session
  last_run_ = {{"running", false},         {"name", run_->procedure.name},
               {"session", session->id()}, {"path", session->path().string()},
               {"step", run_->step},       {"outcome", outcome},
               {"reason", record.reason}};
  auto errors = std::make_shared<std::vector<std::string>>();
  auto write = [session, record = std::make_shared<procedure::RunRecord>(std::move(record)), result,
                errors] { *errors = write_session_end(session, *record, result); };
  auto then = [this, session, result, errors] {
    if (!errors->empty()) {
      spdlog::error("session {} is incomplete: {}", session->path().string(), errors->front());
      rig_.event("session_error", errors->front());
    }
    ended(result);
  };
  // Still `running` until its files are written: a new run waits for this one's record.
  if (rig_.off_loop) return rig_.off_loop(std::move(write), std::move(then));
  write();
  then();
}

void RunControl::ended(const json& result) {
  if (!run_) return;
  auto session = run_->session;
  if (rig_.record_session)
    if (auto queued = rig_.record_session(session->path()); !queued)
      rig_.event("session_error", queued.error().message());
  auto callbacks = std::move(run_->on_finished);
  run_.reset();
  for (auto& c : callbacks)
    c(result);
}

void RunControl::wake() {
  { const std::lock_guard lock(wait_->mutex); }  // a waiter is checking or asleep, not between
  wait_->woken.notify_all();
}

bool RunControl::abort(const std::string& reason) {
  if (!run_ || run_->ended) return false;
  if (!abort_requested_) {
    abort_reason_ = reason;
    abort_requested_ = true;
    wake();
  }
  rig_.event("abort", "procedure " + run_->procedure.name + " aborted: " + reason);
  return true;
}

bool RunControl::safety_stop(const std::string& reason) {
  if (!run_ || run_->ended || safety_stopped_) return false;
  safety_stop_reason_ = reason;
  safety_stopped_ = true;
  wake();
  return true;
}

void RunControl::when_finished(std::function<void(const json& result)> callback) {
  if (run_) run_->on_finished.push_back(std::move(callback));
}

void RunControl::progress(const procedure::Progress& p) {
  if (!run_) return;
  run_->step = p.step;
  run_->fraction = p.fraction;
  if (p.fraction >= 1 && run_->steps_done < run_->steps_total) ++run_->steps_done;
  rig_.publish_progress({{"session", run_->session->id()},
                         {"step", p.step},
                         {"fraction", p.fraction},
                         {"overall", overall_progress()},
                         {"message", p.message}});
}

double RunControl::overall_progress() const {
  if (!run_ || run_->steps_total == 0) return 0;
  return std::min(1.0,
                  static_cast<double>(run_->steps_done) / static_cast<double>(run_->steps_total));
}

json RunControl::timing() const {
  if (!run_) return json::object();
  const double elapsed_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - run_->started).count();
  json time_left = nullptr;
  const bool planned = !run_->planned_end_s.empty();
  if (planned) {
    // The plan's time of what is left, the current step less the time it has run so far; a
    // step that overruns its plan counts as ending now.
    const double in_step_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - run_->last_step_finished)
            .count();
    auto next = run_->planned_end_s.begin();
    while (next != run_->planned_end_s.end() && next->second <= run_->done_planned_end_s)
      ++next;
    const double current_s =
        next == run_->planned_end_s.end() ? 0 : next->second - run_->done_planned_end_s;
    const double after_current_s = run_->planned_total_s - run_->done_planned_end_s - current_s;
    time_left = std::max(0.0, after_current_s) + std::max(0.0, current_s - in_step_s);
  } else if (run_->steps_done > 0) {
    // From the pace so far: the steps left take as long as the steps done did, on average.
    time_left = elapsed_s * static_cast<double>(run_->steps_total - run_->steps_done) /
                static_cast<double>(run_->steps_done);
  }
  json out = {{"overall", overall_progress()}, {"steps_done", run_->steps_done},
              {"steps", run_->steps_total},    {"elapsed_s", elapsed_s},
              {"time_left_s", time_left},      {"time_left_from", planned ? "plan" : "pace"}};
  if (planned) out["planned_s"] = run_->planned_total_s;
  return out;
}

json RunControl::status_summary() const {
  if (!run_) return nullptr;
  json out = {{"running", true},
              {"name", run_->procedure.name},
              {"session", run_->session->path().string()},
              {"step", run_->step},
              {"progress", run_->fraction}};
  out.update(timing());
  return out;
}

json RunControl::status_json() const {
  if (run_) {
    json out = {{"running", true},
                {"name", run_->procedure.name},
                {"session", run_->session->id()},
                {"path", run_->session->path().string()},
                {"step", run_->step},
                {"progress", run_->fraction}};
    out.update(timing());
    return out;
  }
  if (!last_run_.is_null()) return last_run_;
  return {{"running", false}};
}

}  // namespace rig::daemon
