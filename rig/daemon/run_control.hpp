#pragma once
// A procedure run's lifecycle in rigd, from start to record: creating its session, the thread
// the engine runs on, abort and safety stop, progress and timing, the waits of the run's
// thread, and finishing (result.json, report, certificate, manifest, the results database).
// Every run goes through here: `rigctl run` (procedure.run) and `rigctl ins restore`, whose
// generated procedure runs through the same engine.
//
// Threading: everything but the flags is used on the daemon's loop; a finished run's files are
// written off the loop (Rig::off_loop), from copies, once nothing else writes into its session.
// The run's thread reads the
// flags (`abort_requested`, `safety_stopped` and their reasons) and sleeps on `wait()`; the
// reasons are set before their flag turns true and not changed while the run lasts.
// RunControl knows nothing of the devices: what a run needs from the rig comes through `Rig`
// (the daemon fills it in), and an abort or a safety stop only sets the flags and wakes the
// run's thread; the daemon stops the table and the capture itself.
//
// Worked example (what the daemon does):
//
//   RunControl runs(io, config, {.make_ops = [&] { return std::make_unique<DaemonRigOps>(d); },
//                                .run_options = ..., .event = ..., ...});
//   auto started = runs.start(std::move(procedure), overrides, annotations, timeline);
//   // -> {"session": "20261219T120000Z-full-calibration-12345678", "path": "..."}
//   runs.when_finished([](const nlohmann::json& result) { /* result.json, on the loop */ });
//   runs.abort("procedure.abort by uid 1000");  // teardown still runs; outcome aborted
//   runs.status_json();  // {"running": true, "step": "capture level", "overall": 0.4, ...}
#include <atomic>
#include <boost/asio/io_context.hpp>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "drivers/ins/ins_types.hpp"
#include "rig/base/result.hpp"
#include "rig/config/config.hpp"
#include "rig/procedure/engine.hpp"
#include "rig/procedure/plan.hpp"
#include "rig/procedure/rig_ops.hpp"
#include "rig/session/session.hpp"

namespace rig::daemon {

class RunControl {
 public:
  /// What a run needs from the daemon. Each is called on the loop.
  struct Rig {
    /// The operations the engine's thread calls (they post to the loop and wait).
    std::function<std::unique_ptr<procedure::RigOps>()> make_ops;
    procedure::RunOptions run_options;
    /// The INS's identity while known (the session's name carries its serial; run.json all).
    std::function<std::optional<ins::Identity>()> ins_identity;
    /// How many controlled stops the supervisor made so far.
    std::function<std::uint64_t()> stop_count;
    /// Sends what the devices log into this session from now on (nullptr: nowhere).
    std::function<void(std::shared_ptr<Session>)> record_into;
    /// Publishes an event (API stream, session events, rigd's log).
    std::function<void(const std::string& kind, const std::string& message)> event;
    /// Publishes a notification of the API's `progress` stream.
    std::function<void(const nlohmann::json&)> publish_progress;
    /// Hands a finished session to the results database (queued on disk first).
    std::function<Result<void>(const std::filesystem::path&)> record_session;
    /// Runs `job` off the loop and then `done` on the loop (the daemon's pool of heavy jobs):
    /// a finished run's files (result.json, report.md, report.html, the manifest) are written
    /// there. Unset: both run on the loop, one after the other.
    std::function<void(std::function<void()> job, std::function<void()> done)> off_loop;
  };

  RunControl(boost::asio::io_context& io, const config::RigConfig& config, Rig rig);
  /// Aborts a run still going and waits for its thread (join_aborted).
  ~RunControl();
  RunControl(const RunControl&) = delete;
  RunControl& operator=(const RunControl&) = delete;

  /// Starts a run of a validated procedure on its own thread: creates the session (its
  /// procedure, configuration, version, INS files and parameters), records into it from now
  /// on, and returns {session, path}. Errc::busy while another run is going or after
  /// `refuse_runs`. `annotations` (an object) are added to the session's result.json
  /// (ins.restore records where its values came from and who asked). `timeline`: the plan of
  /// the procedure from where the rig stands (PlanOptions::sigmas false is all it needs; the
  /// caller makes it off the loop with the validation), which the time left follows; without
  /// one the time left follows the pace of the steps done.
  Result<nlohmann::json> start(procedure::Procedure procedure, procedure::Overrides overrides,
                               nlohmann::json annotations = nlohmann::json::object(),
                               std::optional<procedure::Plan> timeline = std::nullopt);
  /// Aborts a run still going (no reason given) and waits for its thread without finishing its
  /// session, which stays `running` and is marked interrupted at the next start. For the
  /// daemon's destructor, before the devices the run uses go.
  void join_aborted();
  /// Every later start is refused with Errc::busy and `why` (rigd is shutting down).
  void refuse_runs(std::string why) { refused_ = std::move(why); }
  /// Asks the running procedure to abort with `reason` (the first reason stays) and publishes
  /// an `abort` event. False without a run.
  bool abort(const std::string& reason);
  /// Records a safety stop of the supervisor during the run: the run's motion and measurement
  /// steps then fail with `reason`. True when it is news (a run, not stopped yet).
  bool safety_stop(const std::string& reason);
  /// Runs `callback` on the loop with the session's result.json once the current run has
  /// ended (nothing without a run).
  void when_finished(std::function<void(const nlohmann::json& result)> callback);
  /// The engine's progress, on the loop: kept for the status and published.
  void progress(const procedure::Progress& progress);

  bool running() const { return run_ != nullptr; }
  /// The procedure being run, nullptr when none (its name and step count).
  const procedure::Procedure* procedure() const { return run_ ? &run_->procedure : nullptr; }
  /// The supervisor's stop count when the current run began (nothing without a run).
  std::optional<std::uint64_t> stops_at_start() const;

  /// The `procedure.status` method's answer: the running run, else the last one.
  nlohmann::json status_json() const;
  /// The `procedure` part of the `status` method's answer (null without a run).
  nlohmann::json status_summary() const;
  /// The running procedure's steps done / steps (0 without a run).
  double overall_progress() const;
  /// {overall, steps_done, steps, elapsed_s, time_left_s, time_left_from, planned_s} of the
  /// running procedure ({} without). With a plan (Rig::plan_options) the time left is the
  /// plan's time of the steps not yet done, the current one less the time it has run (never
  /// below 0): `time_left_from` "plan", `planned_s` the plan's total. Without one it is the
  /// pace of the steps done so far ("pace"; null before the first step ends).
  nlohmann::json timing() const;

  // ---- For the run's thread (and the loop's waits for it). ----
  bool abort_requested() const { return abort_requested_.load(); }
  /// Why the run was aborted ("aborted" when no reason was given).
  std::string abort_reason() const { return abort_reason_.empty() ? "aborted" : abort_reason_; }
  /// True once the supervisor stopped the table for a fault or a lost link during the run
  /// (interlock, e-stop, remote off, axis fault, Modbus link).
  bool safety_stopped() const { return safety_stopped_.load(); }
  std::string safety_stop_reason() const { return safety_stop_reason_; }
  /// What the run's thread sleeps on while it waits for an operation (DaemonRigOps::call): it
  /// is woken by the answer, an abort or a safety stop, not by polling. Shared, because an
  /// answer may still come while the daemon's devices are being destroyed.
  struct Wait {
    std::mutex mutex;
    std::condition_variable woken;
  };
  std::shared_ptr<Wait> wait() const { return wait_; }

 private:
  struct Run {
    procedure::Procedure procedure;
    procedure::Overrides overrides;
    std::shared_ptr<Session> session;
    std::unique_ptr<procedure::RigOps> ops;
    std::thread thread;
    std::string step;
    double fraction = 0;
    std::uint64_t stops_at_start = 0;  ///< supervisor stop count when the run began
    bool ended = false;  ///< the engine is done; the session's files are being written
    std::chrono::steady_clock::time_point started{};
    std::size_t steps_total = 0, steps_done = 0;  ///< for the overall progress and time left
    /// The plan's end time of each step (by phase and index), its total; empty without a plan.
    std::map<std::pair<procedure::Phase, std::size_t>, double> planned_end_s;
    double planned_total_s = 0;
    double done_planned_end_s = 0;  ///< the plan's end of the last step that finished
    std::chrono::steady_clock::time_point last_step_finished{};
    nlohmann::json annotations;
    std::vector<std::function<void(const nlohmann::json& result)>> on_finished;
  };
  Result<std::shared_ptr<Session>> create_session(const procedure::Procedure& procedure,
                                                  const procedure::Overrides& overrides,
                                                  const nlohmann::json& annotations);
  void finished(procedure::RunRecord record);
  /// The run's end after its files are written: the results database, the last run, callbacks.
  void ended(const nlohmann::json& result);
  void wake();  ///< after abort_requested_ or safety_stopped_ turned true

  boost::asio::io_context& io_;
  const config::RigConfig& config_;
  Rig rig_;
  std::unique_ptr<Run> run_;
  std::string refused_;
  std::atomic<bool> abort_requested_{false};
  std::string abort_reason_;
  std::atomic<bool> safety_stopped_{false};
  std::string safety_stop_reason_;
  std::shared_ptr<Wait> wait_ = std::make_shared<Wait>();
  nlohmann::json last_run_ = nullptr;  ///< procedure.status after a run ended
};

}  // namespace rig::daemon
