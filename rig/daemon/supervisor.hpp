#pragma once
// The safety supervisor: the ONLY path to table motion. Everything that moves the table (the
// procedure's RigOps, the control API's table.* methods) asks the supervisor, which
//   - keeps the controller's watchdog fed (sets watchdog_ms at connect, heartbeat every
//     heartbeat_ms) so that the table stops by itself if the daemon dies;
//   - polls the table status every poll_ms;
//   - before every motion command re-reads the status and checks interlock, e-stop, remote,
//     latched faults, drives, and the configured soft limits (per-axis travel, rate,
//     acceleration); a refusal is `Errc::unsafe` with the reason in words;
//   - waits for a move's in-position and its timeout itself;
//   - commands a controlled stop on a table fault, an opened interlock, a pressed e-stop,
//     remote switched off, a lost Modbus link, whenever the daemon calls `trip()` (lost INS
//     heartbeat or stale attitude during a capture, operator abort, SIGTERM), and when the
//     daemon's loop has not answered for `loop_stall` while the table moves; records why
//     (`last_stop_reason()`, an event);
//   - never retries motion on its own: a failed or interrupted move is reported, not repeated.
//
// A bench without a table (`table: none`) gives no table: the supervisor is then in its "no
// table" state (`has_table()` false, state `none`): no connect, watchdog, heartbeat or poll;
// every table command (drives, move, rate, hold, fault reset) is refused with `no_table()`'s
// error; `stop()` and `trip()` still record the reason and count the stop (a run's safety gate
// reads them: an INS lost during a capture ends the run the same way), with nothing to command.
//
// Threading (docs/daemon.md, "The safety supervisor"): the supervisor has a thread and an
// io_context of its own, the safety thread. Its timers (heartbeat, poll, move timeouts), the
// table's Modbus I/O, its judgement of each status and its stops run there and nowhere else,
// so that nothing on the daemon's loop (a request, a session write, logging, a database call)
// can delay them. The daemon's side is one narrow interface, used on the loop:
//   - commands (start, move_axes, set_rate, hold, stop, trip, ...) are posted to the safety
//     thread; their `done` runs on the loop;
//   - events go to the listeners on the loop, in the order they happened, through a bounded
//     queue (a stalled loop costs memory that stays bounded; `status` events are coalesced);
//   - what the supervisor knows (`snapshot()` and the getters) is read under a lock.
// The safety thread never calls spdlog, never writes a file and never takes a lock that the
// loop holds for longer than a copy.
//
// Worked example (on the loop):
//
//   Supervisor sup(io.get_executor(), std::move(table), options);
//   sup.add_event_listener([](const SupervisorEvent& e) { log(e.message); });   // on the loop
//   sup.start([&](rig::Result<void> r) {
//     sup.enable_drives(true, [&](rig::Result<void>) {
//       sup.move_axes({180, 0, 0}, {.speed_dps = 20, .accel_dps2 = 20}, std::chrono::seconds(60),
//                     [](rig::Result<void> r) { /* in position, or why not */ });
//     });
//   });
//   sup.trip("INS heartbeat lost during capture roll180");   // controlled stop, reason recorded
//   sup.snapshot().status;   // the last status read, as of snapshot().status_time
#include <array>
#include <boost/asio/any_io_executor.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/steady_timer.hpp>
#include <chrono>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "drivers/table/rate_table.hpp"
#include "rig/base/result.hpp"
#include "rig/config/config.hpp"
#include "rig/math/table_kinematics.hpp"

namespace rig::daemon {

using config::AxisLimits;  // the configuration's words (rig/config)
using config::LimitsConfig;
using std::chrono::milliseconds;

/// The pure checks, usable on any thread (the supervisor runs them on its thread right before
/// the command they guard).
///   check_motion_allowed(status);   // Errc::unsafe "interlock open: close the enclosure door"
Result<void> check_motion_allowed(const table::TableStatus& status);
///   check_move(status, limits, Axis::middle, 120, {.speed_dps = 20, .accel_dps2 = 20})
///   // Errc::unsafe "middle axis target 120.000 deg is outside its travel [-95, 95]"
Result<void> check_move(const table::TableStatus& status, const LimitsConfig& limits,
                        table::Axis axis, double target_deg, const table::MoveProfile& profile);
Result<void> check_rate(const table::TableStatus& status, const LimitsConfig& limits,
                        table::Axis axis, double rate_dps, double accel_dps2);

/// When a commanded rate counts as reached (Supervisor::set_rate's wait, a rotating capture's
/// check that the rate held): within this fraction of the rate, or kRateSteadyDps.
inline constexpr double kRateSteadyFraction = 1e-3;
inline constexpr double kRateSteadyDps = 0.01;
/// Whether `axis` turns at `rate_dps` by that rule (state rate).
bool at_rate(const table::AxisStatus& axis, double rate_dps);

struct SupervisorEvent {
  enum class Kind { connected, link_lost, link_restored, fault, stop, refused, status };
  Kind kind;
  std::string message;
};

/// `none`: the rig has no such device (`table: none`).
enum class DeviceState { configured, active, inactive, none };
const char* to_string(DeviceState state);

class Supervisor {
 public:
  struct Options {
    milliseconds watchdog{1000};
    milliseconds heartbeat{200};
    milliseconds poll{100};
    /// How long the daemon's loop may leave the supervisor's pings unanswered while the table
    /// moves before the supervisor stops it (a hung rigd ends in a stopped table): the
    /// configuration's table.loop_stall_ms.
    milliseconds loop_stall{10000};
    LimitsConfig limits;
  };

  /// What the supervisor knows, copied under its lock (the safety thread keeps it current).
  struct Snapshot {
    bool connected = false;
    DeviceState state = DeviceState::configured;
    std::optional<table::TableStatus> status;
    std::chrono::steady_clock::time_point status_time{};
    std::string last_stop_reason;
    std::uint64_t stop_count = 0;
  };

  /// `loop` is the daemon's loop: every `done` and every listener runs there. A null `table`
  /// is a bench without one (`table: none`): the supervisor's "no table" state.
  ///   Supervisor sup(io.get_executor(), nullptr, options);   // sup.has_table() == false
  Supervisor(boost::asio::any_io_executor loop, std::unique_ptr<table::RateTable> table,
             Options options);
  /// Stops the safety thread (a job in progress finishes first); no `done` runs afterwards.
  ~Supervisor();
  Supervisor(const Supervisor&) = delete;
  Supervisor& operator=(const Supervisor&) = delete;

  /// Connects, sets the watchdog, starts the heartbeat and the status poll. The device is
  /// `active` once this succeeded. Without a table: state `none`, nothing started, ok.
  void start(std::function<void(Result<void>)> done);
  /// Controlled stop, watchdog left armed, link closed, timers cancelled; `done` when finished.
  void shutdown(std::string reason, std::function<void()> done);

  void enable_drives(bool on, std::function<void(Result<void>)> done);
  /// Checks every axis first, then commands them all; with a timeout > 0 waits until every
  /// commanded axis is in position (a stop, a fault or the timeout ends the wait with an
  /// error; the timeout also stops the table).
  void move_axes(const math::AxisAngles& target, table::MoveProfile profile,
                 std::chrono::milliseconds wait_timeout, std::function<void(Result<void>)> done);
  /// Rate mode on a continuous axis (check_rate first). With a wait_timeout > 0 `done` waits
  /// until the axis turns at the rate (state rate, within kRateSteadyFraction of it or
  /// kRateSteadyDps): a stop, a fault or the timeout ends the wait with an error (the timeout
  /// also stops the table). The heartbeat, the polls and every stop reason hold meanwhile, and
  /// afterwards while the axis keeps turning.
  ///   sup.set_rate(Axis::outer, 30, 20, [](Result<void> r) { /* at 30 deg/s */ }, 10s);
  void set_rate(table::Axis axis, double rate_dps, double accel_dps2,
                std::function<void(Result<void>)> done,
                std::chrono::milliseconds wait_timeout = std::chrono::milliseconds(0));
  /// Hold (one axis, or every axis): the axes brake at the acceleration they were commanded
  /// with. With a wait_timeout > 0 `done` waits until they stand still (holding, |rate| at most
  /// kRateSteadyDps), the timeout stopping the table.
  void hold(std::optional<table::Axis> axis, std::function<void(Result<void>)> done,
            std::chrono::milliseconds wait_timeout = std::chrono::milliseconds(0));
  /// Controlled stop, always allowed; `reason` is recorded as the last stop reason.
  void stop(std::string reason, std::function<void(Result<void>)> done);
  void fault_reset(std::function<void(Result<void>)> done);

  /// A stop the supervisor must make because something else went wrong (INS lost, stale data,
  /// abort, signal): ends any move waiting for position with `Errc::unsafe` + reason.
  void trip(std::string reason);

  /// Called on the loop for every event; add listeners before `start`.
  void add_event_listener(std::function<void(const SupervisorEvent&)> listener);

  /// A copy of what the supervisor knows now.
  Snapshot snapshot() const;
  bool connected() const;
  DeviceState state() const;
  /// The last status read (a copy: keep it in a variable before using its members).
  std::optional<table::TableStatus> status() const;
  std::chrono::steady_clock::time_point status_time() const;
  std::string last_stop_reason() const;
  /// How many stops were commanded so far (a run compares it to see a safety stop happened).
  std::uint64_t stop_count() const;
  /// Motion would be accepted now (from the last polled status), and if not, why.
  bool motion_allowed() const;
  std::string motion_refusal() const;
  int axis_count() const { return axis_count_; }
  const Options& options() const { return options_; }
  /// False on a bench without a table (`table: none`).
  bool has_table() const { return table_ != nullptr; }
  /// Whether table commands can be sent now: the `no_table()` error, "the table is not
  /// connected: <last stop reason>", or ok.
  ///   if (auto r = sup.table_ready(); !r) return done(r.error());
  Result<void> table_ready() const;
  /// What every table command answers on a bench without a table (Errc::unsafe).
  ///   no_table().message();   // "this rig has no table (table: none in its configuration): ..."
  static Error no_table();

 private:
  struct MoveWait;
  struct Shared;  // what both threads reach: the snapshot, the event queue, the loop's ping
  // ---- On the safety thread. ----
  void emit(SupervisorEvent::Kind kind, std::string message);
  void publish();  ///< the snapshot from the safety thread's state
  void schedule_heartbeat();
  void schedule_poll();
  void check_loop();
  bool loop_stalled() const;
  void on_status(Result<table::TableStatus> status);
  void fail_waiters(const Error& error);
  void check_waiters();
  /// Waits (on the safety thread) until every axis of `w` has reached, at most `timeout`.
  void wait_for(std::shared_ptr<MoveWait> w, std::chrono::milliseconds timeout);
  void command_stop(std::string reason, std::function<void(Result<void>)> done);
  /// Runs `job` on the safety thread (posted from the loop).
  void on_safety(std::function<void()> job);
  /// Hands `result` to `done` on the loop.
  void answer(std::function<void(Result<void>)> done, Result<void> result);
  /// Sends `send` to the table and reads back the status it left (the answer carries the
  /// state the command made); the status is acted on (on_status: a fault it shows is handled
  /// now, not at the next poll), `answered` sees the result, and `done` gets it on the loop.
  /// With `check`, the status is read first and nothing is sent unless `check` passes it (that
  /// status is the one acted on then).
  ///   command([](table::RateTable& t) { return t.stop(); }, std::move(done));
  void command(std::function<Result<void>(table::RateTable&)> send,
               std::function<void(Result<void>)> done,
               std::function<Result<void>(const table::TableStatus&)> check = {},
               std::function<void(const Result<void>&)> answered = {});
  Result<void> refuse_motion() const;  ///< not connected, or the loop stalled: why

  boost::asio::any_io_executor loop_;
  std::unique_ptr<table::RateTable> table_;
  const Options options_;
  int axis_count_ = 3;
  std::vector<std::function<void(const SupervisorEvent&)>> listeners_;  ///< used on the loop
  std::shared_ptr<bool> alive_;  ///< on the loop: handlers posted there check it
  std::shared_ptr<Shared> shared_;

  // The safety thread's state (touched only there once the thread runs).
  boost::asio::io_context io_{1};
  boost::asio::steady_timer heartbeat_timer_, poll_timer_;
  bool running_ = false, connected_ = false;
  DeviceState state_ = DeviceState::configured;
  std::optional<table::TableStatus> status_;
  std::chrono::steady_clock::time_point status_time_{};
  std::string last_stop_reason_;
  std::uint64_t stop_count_ = 0;
  std::string last_fault_text_;
  std::vector<std::shared_ptr<MoveWait>> waiters_;
  std::chrono::steady_clock::time_point ping_sent_{};
  bool stall_stopped_ = false;  ///< this stall of the loop has had its stop
  std::thread thread_;          ///< last: it starts once everything above exists
};

}  // namespace rig::daemon
