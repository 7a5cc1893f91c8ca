#pragma once
// The daemon: owns the devices (table behind the safety supervisor, the INS power relay, the
// CAN bus and the INS) and the control API (docs/icd.md §E; every method of the API list), and
// wires them to the runs (RunControl: a run's session, thread, abort, progress and finish).
// docs/daemon.md describes how it runs.
//
// Threading (docs/daemon.md, "How it runs"): one io_context thread (the loop) owns all of this
// state. The table lives on the safety supervisor's own thread (supervisor.hpp) and the relay
// on a ModbusWorker thread; a procedure runs on its own thread (RunControl) and reaches the rig
// through `DaemonRigOps`, which posts to the loop and waits; the heavy requests and a finished
// run's files go to a bounded pool of threads (api::JobPool). Nothing here blocks the loop
// except short file writes of the session.
//
// Worked example (what rigd's main does):
//
//   boost::asio::io_context io;
//   auto cfg = rig::config::load_config("config/rig-sim.yaml");
//   rig::daemon::Daemon daemon(io, *cfg);
//   if (auto r = daemon.start(); !r) { std::cerr << r.error().message(); return 3; }
//   // SIGTERM/SIGINT: daemon.shutdown("SIGTERM") aborts a run, stops the table, finishes the
//   // session (outcome aborted, reason SIGTERM), closes the devices; then io.run() returns.
//   io.run();
#include <boost/asio/io_context.hpp>
#include <boost/asio/steady_timer.hpp>
#include <filesystem>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <variant>

#include "drivers/can/can_bus.hpp"
#include "drivers/ins/ins.hpp"
#include "drivers/power/power_switch.hpp"
#include "drivers/table/rate_table.hpp"
#include "rig/api/job_pool.hpp"
#include "rig/api/server.hpp"
#include "rig/base/result.hpp"
#include "rig/config/config.hpp"
#include "rig/daemon/attitude_publisher.hpp"
#include "rig/daemon/capture.hpp"
#include "rig/daemon/event_sink.hpp"
#include "rig/daemon/ins_machine.hpp"
#include "rig/daemon/modbus_worker.hpp"
#include "rig/daemon/prompt_desk.hpp"
#include "rig/daemon/reachability.hpp"
#include "rig/daemon/run_control.hpp"
#include "rig/daemon/session_taps.hpp"
#include "rig/daemon/supervisor.hpp"
#include "rig/math/methods.hpp"
#include "rig/procedure/engine.hpp"
#include "rig/procedure/rig_ops.hpp"
#include "rig/session/recorder.hpp"
#include "rig/session/session.hpp"
#include "rig/web/web_server.hpp"

namespace rig::daemon {

using config::CanConfig;  // the configuration's words (rig/config)
using config::reference_in_date;
using config::RigConfig;
using config::utc_date_today;

template <class T>
using Done = std::function<void(Result<T>)>;

/// A step's seconds as a timer's milliseconds (truncated): to_ms(Seconds(1.5)) == 1500ms.
inline std::chrono::milliseconds to_ms(procedure::Seconds s) {
  return std::chrono::milliseconds(static_cast<long long>(s.count() * 1000.0));
}

class DaemonRigOps;

class Daemon {
 public:
  Daemon(boost::asio::io_context& io, RigConfig config);
  ~Daemon();

  /// Marks interrupted sessions, creates the devices, starts the API and connects (devices
  /// that cannot connect yet are retried; the status shows them inactive).
  Result<void> start();
  /// Aborts a running procedure with `reason`, stops the table, finishes the session, closes the
  /// devices and the API. `done` runs on the loop when all is closed.
  void shutdown(std::string reason, std::function<void()> done);

  // ---- The rig's operations, on the loop (used by the API handlers and DaemonRigOps). ----
  /// Switches the INS's power relay (on its worker) and tells the INS machine.
  void set_ins_power(bool on, Done<void> done);
  /// Moves through the supervisor. Never switches the drives on: with the drives off it is
  /// refused (Errc::unsafe) with the command that switches them on.
  void move_axes(const math::AxisAngles& axes, const procedure::MoveOptions& options,
                 Done<void> done);
  /// Switches the table's drives on or off (`rigctl enable on|off`, a `drives` step).
  void set_drives(bool on, Done<void> done);
  void settle(const procedure::SettleOptions& options, Done<procedure::SettleResult> done);
  /// A capture; with options.rotate one at a constant rate (capture_at_rate).
  void capture(const procedure::CaptureOptions& options, Done<procedure::CaptureResult> done);
  void stop_table(std::string reason, Done<void> done);
  void power_cycle(procedure::Seconds off, procedure::Seconds boot_timeout, Done<void> done);
  /// The run's one open prompt, its timeout and answer (prompt_desk.hpp).
  PromptDesk& prompts() { return prompts_; }
  ins::Ins& ins() { return *ins_; }
  /// Reads the INS identity and keeps it (the session name uses its serial).
  void read_identity(Done<ins::Identity> done);

  const math::TableGeometry& geometry() const { return geometry_; }
  const RigConfig& config() const { return config_; }
  procedure::RigLimits rig_limits() const;
  /// The configuration's plan options from where the table stands now (procedure.plan, and
  /// the time left of a run).
  procedure::PlanOptions plan_options() const;
  procedure::RunOptions run_options() const;

  /// The `status` method's answer.
  nlohmann::json status_json() const;
  /// The runs: starting one (procedure.run, ins.restore), its state, waiting and finishing.
  RunControl& runs() { return *runs_; }
  const RunControl& runs() const { return *runs_; }
  /// Aborts the running procedure with `reason` (its teardown still runs) and stops the table
  /// and a capture in progress. Nothing without a run.
  void abort_procedure(std::string reason);

  /// How much an event matters to whoever reads rigd's log (event_sink.hpp).
  using Severity = rig::daemon::Severity;
  /// Publishes an event to the API `events` stream and the running session, and logs it.
  void event(const std::string& kind, const std::string& message,
             Severity severity = Severity::info);
  /// The same for an event with more fields than kind and message (`e` has both; "time" is
  /// added).
  void event(nlohmann::json e, Severity severity = Severity::info);

  /// The INS's state and its start, stop and waits (ins_machine.hpp), after start().
  ///   daemon.ins_machine().state().word;  // "pre-operational"
  InsMachine& ins_machine() { return *ins_machine_; }

  // For DaemonRigOps.
  boost::asio::io_context& io() { return io_; }

  /// The control API's method table: name, summary, access rule and param schema of every
  /// method rigd serves (handlers left empty). register_api() registers exactly these; the
  /// method table of docs/api.md and the hostile-client tests come from it too.
  static std::vector<api::MethodSpec> api_methods();
  /// The API server (after start()): its connections and ownership, for tests and the fuzzer.
  api::Server& api_server() { return *server_; }
  /// The dashboard's server, when the configuration has a `web` section (after start()).
  web::WebServer* web_server() { return web_.get(); }
  /// The pool of heavy requests (used on the loop), for tests that occupy it on purpose.
  api::JobPool& heavy_jobs() { return *jobs_; }

 private:
  // ---- One named handler per API method (daemon_api.cpp), registered from api_table(). ----
  struct ApiEntry;
  struct ApiTables;  ///< the method table of each noun (daemon_api_detail.hpp)
  static const std::vector<ApiEntry>& api_table();
  using ApiArgs = const nlohmann::json&;
  void api_status(ApiArgs p, const api::ClientInfo& c, api::Reply reply);
  void api_table_enable(ApiArgs p, const api::ClientInfo& c, api::Reply reply);
  void api_table_move(ApiArgs p, const api::ClientInfo& c, api::Reply reply);
  void api_table_rate(ApiArgs p, const api::ClientInfo& c, api::Reply reply);
  void api_table_hold(ApiArgs p, const api::ClientInfo& c, api::Reply reply);
  void api_table_stop(ApiArgs p, const api::ClientInfo& c, api::Reply reply);
  void api_table_fault_reset(ApiArgs p, const api::ClientInfo& c, api::Reply reply);
  void api_ins_power(ApiArgs p, const api::ClientInfo& c, api::Reply reply);
  void api_ins_start(ApiArgs p, const api::ClientInfo& c, api::Reply reply);
  void api_ins_stop(ApiArgs p, const api::ClientInfo& c, api::Reply reply);
  void api_ins_parameters(ApiArgs p, const api::ClientInfo& c, api::Reply reply);
  void api_ins_restore(ApiArgs p, const api::ClientInfo& c, api::Reply reply);
  void api_capture(ApiArgs p, const api::ClientInfo& c, api::Reply reply);
  void api_procedure_validate(ApiArgs p, const api::ClientInfo& c, api::Reply reply);
  void api_procedure_plan(ApiArgs p, const api::ClientInfo& c, api::Reply reply);
  void api_procedure_run(ApiArgs p, const api::ClientInfo& c, api::Reply reply);
  void api_procedure_abort(ApiArgs p, const api::ClientInfo& c, api::Reply reply);
  void api_procedure_status(ApiArgs p, const api::ClientInfo& c, api::Reply reply);
  void api_procedure_prompt(ApiArgs p, const api::ClientInfo& c, api::Reply reply);
  void api_procedure_answer(ApiArgs p, const api::ClientInfo& c, api::Reply reply);
  void api_sessions_list(ApiArgs p, const api::ClientInfo& c, api::Reply reply);
  void api_sessions_show(ApiArgs p, const api::ClientInfo& c, api::Reply reply);
  /// A heavy method's work, on the pool (docs/daemon.md, "Heavy requests"): `work` reads only
  /// what it was given (copies) and returns the answer, which goes to `reply` on the loop once
  /// the pool has counted the job done (so that the client's next request finds it gone).
  /// Refused at once (1008) when the pool or the client is full.
  using HeavyAnswer = std::variant<nlohmann::json, api::RpcError>;
  using HeavyWork = std::function<HeavyAnswer(const api::JobPool::Cancel& cancel)>;
  void heavy(const api::ClientInfo& c, const std::string& what, api::Reply reply, HeavyWork work);
  /// The same for work whose answer comes from the loop: `then` runs there after `work` (not
  /// when the client left); `reply` is answered by `then`, or 1008 here.
  void heavy_then(const api::ClientInfo& c, const std::string& what, api::Reply reply,
                  std::function<void()> work, std::function<void()> then);
  struct Checked;  ///< a procedure validated and timed on the pool, for a run's start

  void register_api();
  /// What every run's result.json records about who ran it where: {operator, rig}.
  nlohmann::json run_annotations(const api::ClientInfo& c,
                                 const std::string& reference_override) const;
  // ---- start()'s steps (daemon.cpp), in its order. ----
  void open_recorder();
  Result<void> make_supervisor();
  void on_supervisor_event(const SupervisorEvent& e);
  Result<void> make_ins_devices();
  Result<void> start_api();
  Result<void> start_web();
  void connect_devices();

  void connect_table();
  void connect_relay();
  void on_sample(const ins::AttitudeSample& sample);
  /// A capture where the table stands.
  void capture_here(const procedure::CaptureOptions& options, Done<procedure::CaptureResult> done);
  /// A capture while an axis turns (procedure::CaptureRotation): through the supervisor the
  /// axis spins up and `done` waits until it turns at the rate, then `settle`, then the window
  /// (capture_here, of whole revolutions), then the axis brakes and holds (the supervisor
  /// waits for the standstill). An abort, a stop or a fault stops the table at once (the
  /// supervisor), the capture ends with its reason.
  void capture_at_rate(const procedure::CaptureOptions& options,
                       Done<procedure::CaptureResult> done);
  /// The capture's window, once the devices it needs are ready (the raw IMU stream on).
  void start_capture(const std::shared_ptr<Capture>& cap, const procedure::CaptureOptions& options,
                     const std::shared_ptr<Session>& session,
                     const std::optional<table::TableStatus>& status_at_start,
                     Done<procedure::CaptureResult> done);
  void on_ins_event(const ins::InsEvent& event);

  boost::asio::io_context& io_;
  RigConfig config_;
  math::TableGeometry geometry_;
  math::SensorSpec sensor_;
  /// The devices' traffic into the recording session; declared before the devices, so that
  /// it outlives their threads' sinks.
  SessionTaps taps_;
  std::unique_ptr<api::Server> server_;
  std::unique_ptr<AttitudePublisher> publisher_;  ///< the live streams (after start())
  std::unique_ptr<web::WebServer> web_;

  std::unique_ptr<can::CanBus> bus_;
  std::unique_ptr<ins::Ins> ins_;
  std::unique_ptr<Supervisor> supervisor_;
  std::unique_ptr<power::PowerSwitch> relay_;
  std::unique_ptr<ModbusWorker> relay_worker_;
  std::unique_ptr<InsMachine> ins_machine_;  ///< the INS's state, power and waits
  /// The devices that could not be reached, and since when (reachability.hpp).
  Reachability table_down_, relay_down_, can_down_;
  /// The events of a device that failed (a warning the first time) or is back.
  void device_failed(Reachability& d, const std::string& kind, const std::string& device,
                     const std::string& error, const std::string& check);
  void device_ok(Reachability& d, const std::string& kind, const std::string& message);
  boost::asio::steady_timer retry_timer_, relay_poll_timer_;
  PromptDesk prompts_;  ///< the run's open prompt
  std::optional<ins::Identity> identity_;

  std::shared_ptr<Capture> capture_;                  ///< set until the capture's files are written
  std::vector<std::function<void()>> after_capture_;  ///< a run's end, waiting for them
  AlignmentCounter alignments_;  ///< every sample's alignment, for the captures
  std::function<void(const ins::AttitudeSample&)> settle_listener_;

  std::unique_ptr<RunControl> runs_;

  bool shutting_down_ = false;
  std::unique_ptr<Recorder> recorder_;      ///< finished sessions into the results database
  std::unique_ptr<SessionIndex> sessions_;  ///< sessions.list/show's pages (any thread)
  /// The heavy requests and a finished run's files, off the loop; declared last, so that it
  /// goes first (its threads joined) when the daemon is destroyed.
  std::unique_ptr<api::JobPool> jobs_;
};

/// `procedure::RigOps` for the engine's thread: every call posts to the daemon's loop and waits
/// for the answer with a deadline; an abort ends the wait with `Errc::aborted`.
class DaemonRigOps final : public procedure::RigOps {
 public:
  explicit DaemonRigOps(Daemon& daemon) : daemon_(daemon) {}

  const math::TableGeometry& table_geometry() const override { return daemon_.geometry(); }
  Result<void> set_ins_power(bool on) override;
  Result<void> set_drives(bool on) override;
  Result<void> wait_ins(procedure::InsCondition condition, procedure::Seconds timeout) override;
  Result<void> move_pose(const math::Euler& pose, const procedure::MoveOptions& options) override;
  Result<void> move_axes(const math::AxisAngles& axes,
                         const procedure::MoveOptions& options) override;
  Result<procedure::SettleResult> settle(const procedure::SettleOptions& options) override;
  Result<procedure::CaptureResult> capture(const procedure::CaptureOptions& options) override;
  Result<void> stop_table() override;
  Result<ins::Identity> ins_identity() override;
  Result<ins::ParameterSet> read_pending() override;
  Result<ins::ParameterSet> read_active() override;
  Result<std::uint32_t> read_stored_crc() override;
  Result<void> write_misalignment(const ins::ParameterSet& set) override;
  Result<ins::BlockValues> read_block(const ins::ParameterBlock& block, bool active) override;
  Result<void> write_block(const ins::ParameterBlock& block,
                           const ins::BlockValues& values) override;
  Result<std::uint32_t> read_block_crc(const ins::ParameterBlock& block) override;
  Result<void> store_parameters() override;
  Result<void> power_cycle(procedure::Seconds off_time, procedure::Seconds boot_timeout) override;
  Result<procedure::PromptAnswer> prompt(const procedure::PromptRequest& request) override;
  bool abort_requested() const override { return daemon_.runs().abort_requested(); }
  void report_progress(const procedure::Progress& progress) override;

 private:
  /// Runs `start(done)` on the loop and waits up to `deadline` (plus a margin) for `done`.
  template <class T>
  Result<T> call(std::function<void(Done<T>)> start, procedure::Seconds deadline,
                 bool abortable = true, bool safety_gated = false);
  /// The same for a step that needs the table safe (move, settle, capture, wait for the INS):
  /// refused, or ended while waiting, once the supervisor made a safety stop during the run.
  template <class T>
  Result<T> safety_gated_call(std::function<void(Done<T>)> start, procedure::Seconds deadline);
  Daemon& daemon_;
};

}  // namespace rig::daemon
