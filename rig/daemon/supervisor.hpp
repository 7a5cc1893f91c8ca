#pragma once
// The safety supervisor: the ONLY path to table motion. Everything that moves the table (the
// procedure's RigOps, the control API's table.* methods) asks the supervisor, which
//   - keeps the controller's watchdog fed (sets watchdog_ms at connect, heartbeat every
//     heartbeat_ms) so that the table stops by itself if the daemon dies;
//   - polls the table status every poll_ms;
//   - before every motion command re-reads the status on the table's worker and checks
//     interlock, e-stop, remote, latched faults, drives, and the configured soft limits (per-axis
//     travel, rate, acceleration); a refusal is `Errc::unsafe` with the reason in words;
//   - commands a controlled stop on a table fault, a lost Modbus link, and whenever the daemon
//     calls `trip()` (lost INS heartbeat or stale attitude during a capture, operator abort,
//     SIGTERM), and records why (`last_stop_reason()`, an event);
//   - never retries motion on its own: a failed or interrupted move is reported, not repeated.
//
// Threading: a Supervisor lives on the daemon's loop; every method is called there and every
// handler runs there. The table itself is only touched on its `ModbusWorker` thread.
//
// Worked example (on the loop):
//
//   Supervisor sup(io.get_executor(), std::move(table), options);
//   sup.add_event_listener([](const SupervisorEvent& e) { log(e.message); });
//   sup.start([&](rig::Result<void> r) {
//     sup.enable_drives(true, [&](rig::Result<void>) {
//       sup.move_axes({180, 0, 0}, {.speed_dps = 20, .accel_dps2 = 20}, std::chrono::seconds(60),
//                     [](rig::Result<void> r) { /* in position, or why not */ });
//     });
//   });
//   sup.trip("INS heartbeat lost during capture roll180");   // controlled stop, reason recorded
#include <array>
#include <boost/asio/any_io_executor.hpp>
#include <boost/asio/steady_timer.hpp>
#include <chrono>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "drivers/table/rate_table.hpp"
#include "rig/base/result.hpp"
#include "rig/config/config.hpp"
#include "rig/daemon/modbus_worker.hpp"
#include "rig/math/table_kinematics.hpp"

namespace rig::daemon {

using config::AxisLimits;  // the configuration's words (rig/config)
using config::LimitsConfig;
using std::chrono::milliseconds;

/// The pure checks, usable on any thread (the supervisor runs them on the table's worker right
/// before the command they guard).
///   check_motion_allowed(status);   // Errc::unsafe "interlock open: close the enclosure door"
Result<void> check_motion_allowed(const table::TableStatus& status);
///   check_move(status, limits, Axis::middle, 120, {.speed_dps = 20, .accel_dps2 = 20})
///   // Errc::unsafe "middle axis target 120.000 deg is outside its travel [-95, 95]"
Result<void> check_move(const table::TableStatus& status, const LimitsConfig& limits,
                        table::Axis axis, double target_deg, const table::MoveProfile& profile);
Result<void> check_rate(const table::TableStatus& status, const LimitsConfig& limits,
                        table::Axis axis, double rate_dps, double accel_dps2);

struct SupervisorEvent {
  enum class Kind { connected, link_lost, link_restored, fault, stop, refused, status };
  Kind kind;
  std::string message;
};

enum class DeviceState { configured, active, inactive };
const char* to_string(DeviceState state);

class Supervisor {
 public:
  struct Options {
    milliseconds watchdog{1000};
    milliseconds heartbeat{200};
    milliseconds poll{100};
    LimitsConfig limits;
  };

  Supervisor(boost::asio::any_io_executor loop, std::unique_ptr<table::RateTable> table,
             Options options);
  ~Supervisor();

  /// Connects, sets the watchdog, starts the heartbeat and the status poll. The device is
  /// `active` once this succeeded.
  void start(std::function<void(Result<void>)> done);
  /// Controlled stop, watchdog left armed, link closed, timers cancelled; `done` when finished.
  void shutdown(std::string reason, std::function<void()> done);

  void enable_drives(bool on, std::function<void(Result<void>)> done);
  /// Checks every axis first, then commands them all; with a timeout > 0 waits until every
  /// commanded axis is in position (a stop, a fault or the timeout ends the wait with an
  /// error; the timeout also stops the table).
  void move_axes(const math::AxisAngles& target, table::MoveProfile profile,
                 std::chrono::milliseconds wait_timeout, std::function<void(Result<void>)> done);
  void set_rate(table::Axis axis, double rate_dps, double accel_dps2,
                std::function<void(Result<void>)> done);
  void hold(std::optional<table::Axis> axis, std::function<void(Result<void>)> done);
  /// Controlled stop, always allowed; `reason` is recorded as the last stop reason.
  void stop(std::string reason, std::function<void(Result<void>)> done);
  void fault_reset(std::function<void(Result<void>)> done);

  /// A stop the supervisor must make because something else went wrong (INS lost, stale data,
  /// abort, signal): ends any move waiting for position with `Errc::unsafe` + reason.
  void trip(std::string reason);

  void add_event_listener(std::function<void(const SupervisorEvent&)> listener);

  bool connected() const { return connected_; }
  DeviceState state() const { return state_; }
  const std::optional<table::TableStatus>& status() const { return status_; }
  std::chrono::steady_clock::time_point status_time() const { return status_time_; }
  const std::string& last_stop_reason() const { return last_stop_reason_; }
  /// How many stops were commanded so far (a run compares it to see a safety stop happened).
  std::uint64_t stop_count() const { return stop_count_; }
  /// Motion would be accepted now (from the last polled status), and if not, why.
  bool motion_allowed() const;
  std::string motion_refusal() const;
  int axis_count() const { return axis_count_; }
  const Options& options() const { return options_; }

 private:
  struct MoveWait;
  void emit(SupervisorEvent::Kind kind, std::string message);
  void schedule_heartbeat();
  void schedule_poll();
  void on_status(Result<table::TableStatus> status);
  void fail_waiters(const Error& error);
  void check_waiters();
  void command_stop(std::string reason, std::function<void(Result<void>)> done);
  /// Sends `send` to the table on the worker and reads back the status it left (the answer
  /// carries the state the command made); on the loop `answered` sees the result, the status
  /// is acted on (on_status: a fault it shows is handled now, not at the next poll) and `done`
  /// gets the result. With `check`, the status is read first and nothing is sent unless
  /// `check` passes it (that status is the one acted on then).
  ///   command([](table::RateTable& t) { return t.stop(); }, std::move(done));
  void command(std::function<Result<void>(table::RateTable&)> send,
               std::function<void(Result<void>)> done,
               std::function<Result<void>(const table::TableStatus&)> check = {},
               std::function<void(const Result<void>&)> answered = {});

  boost::asio::any_io_executor loop_;
  std::unique_ptr<table::RateTable> table_;
  Options options_;
  std::unique_ptr<ModbusWorker> worker_;
  boost::asio::steady_timer heartbeat_timer_, poll_timer_;
  bool running_ = false, heartbeat_in_flight_ = false, poll_in_flight_ = false;
  bool connected_ = false;
  DeviceState state_ = DeviceState::configured;
  int axis_count_ = 3;
  std::optional<table::TableStatus> status_;
  std::chrono::steady_clock::time_point status_time_{};
  std::string last_stop_reason_;
  std::uint64_t stop_count_ = 0;
  std::string last_fault_text_;
  std::vector<std::shared_ptr<MoveWait>> waiters_;
  std::vector<std::function<void(const SupervisorEvent&)>> listeners_;
  std::shared_ptr<bool> alive_;
};

}  // namespace rig::daemon
