#include "rig/daemon/supervisor.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/post.hpp>
#include <cmath>
#include <deque>
#include <mutex>
#include <utility>

#include "drivers/table/table_profile.hpp"
#include "rig/math/attitude.hpp"

namespace rig::daemon {

using table::Axis;
using table::AxisState;
using table::TableStatus;

namespace {

Error unsafe(std::string why) {
  return Error(Errc::unsafe, std::move(why));
}

std::string fmt_travel(const AxisLimits& l) {
  if (!l.min_deg || !l.max_deg) return "continuous";
  return fmt::format("[{:g}, {:g}]", *l.min_deg, *l.max_deg);
}

std::string fault_text(const TableStatus& s) {
  std::string out;
  for (const auto& a : s.axes)
    if (a.state == AxisState::fault || a.fault != table::FaultCode::none)
      out += (out.empty() ? "" : "; ") + std::string(table::to_string(a.axis)) +
             " axis: " + table::describe(a.fault);
  if (out.empty() && s.fault) out = "the controller reports a latched fault";
  return out;
}

}  // namespace

const char* to_string(DeviceState state) {
  switch (state) {
    case DeviceState::configured:
      return "configured";
    case DeviceState::active:
      return "active";
    case DeviceState::inactive:
      return "inactive";
    case DeviceState::none:
      return "none";
  }
  return "?";
}

Result<void> check_motion_allowed(const TableStatus& s) {
  if (!s.estop_ok)
    return unsafe(
        "emergency stop is pressed or its circuit is open: release it, then reset the faults "
        "(rigctl fault-reset)");
  if (!s.interlock_closed) return unsafe("interlock open: close the enclosure door");
  if (!s.remote)
    return unsafe("table controller is in local mode: set its front-panel switch to remote");
  if (s.fault) {
    auto text = fault_text(s);
    return unsafe("table fault latched (" + text +
                  "): remove the cause, then reset it (rigctl fault-reset)");
  }
  if (!s.drives_enabled)
    return unsafe(
        "drives disabled: switch them on first (rigctl enable on; in a procedure, a "
        "'drives: {on: true}' step)");
  return ok();
}

namespace {

Result<void> check_dynamics(const LimitsConfig& limits, Axis axis, double rate, double accel,
                            const char* what) {
  const auto& l = limits.axes[static_cast<int>(axis)];
  if (!std::isfinite(rate) || std::abs(rate) > l.max_rate_dps)
    return unsafe(fmt::format("{} axis {} {:.3f} deg/s is over its limit {:g} deg/s",
                              table::to_string(axis), what, rate, l.max_rate_dps));
  if (!std::isfinite(accel) || accel <= 0 || accel > l.max_accel_dps2)
    return unsafe(fmt::format("{} axis acceleration {:.3f} deg/s^2 is outside (0, {:g}] deg/s^2",
                              table::to_string(axis), accel, l.max_accel_dps2));
  return ok();
}

Result<void> check_axis_exists(const TableStatus& s, Axis axis) {
  if (s.find(axis)) return ok();
  if (axis == Axis::middle) return unsafe("this is a 2-axis table: it has no middle axis");
  return unsafe(fmt::format("the table reported no {} axis", table::to_string(axis)));
}

}  // namespace

Result<void> check_move(const TableStatus& s, const LimitsConfig& limits, Axis axis,
                        double target_deg, const table::MoveProfile& profile) {
  if (auto r = check_motion_allowed(s); !r) return r;
  if (auto r = check_axis_exists(s, axis); !r) return r;
  if (!std::isfinite(target_deg))
    return unsafe(fmt::format("{} axis target is not a number", table::to_string(axis)));
  const auto& l = limits.axes[static_cast<int>(axis)];
  double target = math::wrap_180(target_deg);
  if (l.min_deg && l.max_deg && (target < *l.min_deg - 1e-9 || target > *l.max_deg + 1e-9))
    return unsafe(fmt::format("{} axis target {:.3f} deg is outside its travel {}",
                              table::to_string(axis), target_deg, fmt_travel(l)));
  if (profile.speed_dps <= 0)
    return unsafe(fmt::format("{} axis move speed must be > 0", table::to_string(axis)));
  return check_dynamics(limits, axis, profile.speed_dps, profile.accel_dps2, "move speed");
}

Result<void> check_rate(const TableStatus& s, const LimitsConfig& limits, Axis axis,
                        double rate_dps, double accel_dps2) {
  if (auto r = check_motion_allowed(s); !r) return r;
  if (auto r = check_axis_exists(s, axis); !r) return r;
  const auto& l = limits.axes[static_cast<int>(axis)];
  if (l.min_deg && l.max_deg && rate_dps != 0)
    return unsafe(
        fmt::format("{} axis has limited travel {}: rate mode is only allowed on a "
                    "continuous axis",
                    table::to_string(axis), fmt_travel(l)));
  return check_dynamics(limits, axis, rate_dps, accel_dps2, "rate");
}

struct Supervisor::MoveWait {
  std::vector<Axis> axes;
  /// When an axis counts as arrived: in position (a move), at its rate (set_rate), stopped (hold).
  std::function<bool(const table::AxisStatus&)> reached = [](const table::AxisStatus& a) {
    return a.state == AxisState::in_position;
  };
  std::string what = "reach its position";  ///< for the timeout's message
  std::function<void(Result<void>)> done;
  std::unique_ptr<boost::asio::steady_timer> timer;
  bool seen_moving = false;
  int polls = 0;
};

/// What the loop and the safety thread share, each access under `mutex` and only as long as a
/// copy takes.
struct Supervisor::Shared {
  /// Events waiting for the loop (at most kMaxEvents: the oldest go first, counted).
  static constexpr std::size_t kMaxEvents = 256;
  std::mutex mutex;
  Snapshot snapshot;
  std::deque<SupervisorEvent> events;
  bool drain_posted = false;
  bool status_queued = false;  ///< a `status` event waits already (they are coalesced)
  std::uint64_t events_dropped = 0;
  /// The loop's answer to the safety thread's ping: true while a ping waits for the loop.
  std::atomic<bool> ping_pending{false};
};

namespace {

std::chrono::milliseconds since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now() -
                                                               t);
}

bool moving(const TableStatus& s) {
  return std::any_of(s.axes.begin(), s.axes.end(), [](const table::AxisStatus& a) {
    return a.state == AxisState::moving || a.state == AxisState::rate ||
           std::abs(a.rate_dps) > 1e-6;
  });
}

}  // namespace

Supervisor::Supervisor(boost::asio::any_io_executor loop, std::unique_ptr<table::RateTable> table,
                       Options options)
    : loop_(std::move(loop)),
      table_(std::move(table)),
      options_(std::move(options)),
      axis_count_(table_ ? table_->axis_count() : 0),
      alive_(std::make_shared<bool>(true)),
      shared_(std::make_shared<Shared>()),
      heartbeat_timer_(io_),
      poll_timer_(io_),
      thread_([this] {
        auto guard = boost::asio::make_work_guard(io_);
        io_.run();
      }) {}

Supervisor::~Supervisor() {
  io_.stop();
  if (thread_.joinable()) thread_.join();
  alive_.reset();  // what the safety thread posted to the loop and has not run finds it gone
}

void Supervisor::add_event_listener(std::function<void(const SupervisorEvent&)> listener) {
  listeners_.push_back(std::move(listener));
}

// ---- The loop's side: read under the lock, post to the safety thread. ----

Supervisor::Snapshot Supervisor::snapshot() const {
  std::lock_guard lock(shared_->mutex);
  return shared_->snapshot;
}

bool Supervisor::connected() const {
  std::lock_guard lock(shared_->mutex);
  return shared_->snapshot.connected;
}

DeviceState Supervisor::state() const {
  std::lock_guard lock(shared_->mutex);
  return shared_->snapshot.state;
}

std::optional<TableStatus> Supervisor::status() const {
  std::lock_guard lock(shared_->mutex);
  return shared_->snapshot.status;
}

std::chrono::steady_clock::time_point Supervisor::status_time() const {
  std::lock_guard lock(shared_->mutex);
  return shared_->snapshot.status_time;
}

std::string Supervisor::last_stop_reason() const {
  std::lock_guard lock(shared_->mutex);
  return shared_->snapshot.last_stop_reason;
}

std::uint64_t Supervisor::stop_count() const {
  std::lock_guard lock(shared_->mutex);
  return shared_->snapshot.stop_count;
}

bool Supervisor::motion_allowed() const {
  auto s = snapshot();
  return s.connected && s.status && check_motion_allowed(*s.status).ok();
}

Error Supervisor::no_table() {
  return unsafe(
      "this rig has no table (table: none in its configuration): nothing here moves or switches "
      "drives. Procedures on manual fixtures run (station: {fixture: ..., pose: ..., prompt: "
      "...}); for the table, run on a rig with one or give its table section in the "
      "configuration");
}

Result<void> Supervisor::table_ready() const {
  if (!table_) return no_table();
  auto s = snapshot();
  if (!s.connected) return unsafe("the table is not connected: " + s.last_stop_reason);
  return ok();
}

std::string Supervisor::motion_refusal() const {
  if (!table_) return no_table().message();
  auto s = snapshot();
  if (!s.connected) return "the table is not connected";
  if (!s.status) return "no table status yet";
  auto r = check_motion_allowed(*s.status);
  return r ? "" : r.error().message();
}

void Supervisor::on_safety(std::function<void()> job) {
  boost::asio::post(io_, std::move(job));
}

void Supervisor::answer(std::function<void(Result<void>)> done, Result<void> result) {
  if (!done) return;
  boost::asio::post(loop_, [alive = std::weak_ptr<bool>(alive_), done = std::move(done),
                            result = std::move(result)]() mutable {
    if (!alive.expired()) done(std::move(result));
  });
}

// ---- The safety thread. ----

void Supervisor::publish() {
  std::lock_guard lock(shared_->mutex);
  auto& s = shared_->snapshot;
  s.connected = connected_;
  s.state = state_;
  s.status = status_;
  s.status_time = status_time_;
  s.last_stop_reason = last_stop_reason_;
  s.stop_count = stop_count_;
}

void Supervisor::emit(SupervisorEvent::Kind kind, std::string message) {
  publish();  // a listener reading the snapshot sees the state the event speaks of
  std::lock_guard lock(shared_->mutex);
  auto& sh = *shared_;
  if (kind == SupervisorEvent::Kind::status) {
    if (sh.status_queued) return;  // the listener reads the latest status anyway
    sh.status_queued = true;
  }
  if (sh.events.size() >= Shared::kMaxEvents) {
    if (sh.events.front().kind == SupervisorEvent::Kind::status) sh.status_queued = false;
    sh.events.pop_front();
    ++sh.events_dropped;
  }
  sh.events.push_back({kind, std::move(message)});
  if (sh.drain_posted) return;
  sh.drain_posted = true;
  // On the loop: every waiting event to the listeners, in order.
  boost::asio::post(loop_, [this, alive = std::weak_ptr<bool>(alive_), shared = shared_] {
    if (alive.expired()) return;
    std::deque<SupervisorEvent> events;
    std::uint64_t dropped = 0;
    {
      std::lock_guard lock(shared->mutex);
      events.swap(shared->events);
      dropped = std::exchange(shared->events_dropped, 0);
      shared->drain_posted = false;
      shared->status_queued = false;
    }
    if (dropped > 0)
      events.push_front({SupervisorEvent::Kind::stop,
                         fmt::format("{} supervisor events were dropped while rigd's loop did not "
                                     "answer (the last {} are kept)",
                                     dropped, Shared::kMaxEvents)});
    for (const auto& e : events)
      for (auto& l : listeners_)
        l(e);
  });
}

void Supervisor::start(std::function<void(Result<void>)> done) {
  on_safety([this, done = std::move(done)]() mutable {
    if (!table_) {  // the "no table" state: nothing to connect, watch or poll
      state_ = DeviceState::none;
      publish();
      return answer(std::move(done), ok());
    }
    auto* t = table_.get();
    auto status = [&]() -> Result<TableStatus> {
      if (auto r = t->connect(); !r) return r.error();
      if (auto r = t->set_watchdog(options_.watchdog); !r)
        return r.error().context("setting the watchdog");
      if (auto r = t->heartbeat(); !r) return r.error();
      return t->read_status();
    }();
    if (!status) {
      state_ = DeviceState::inactive;
      publish();
      answer(std::move(done), status.error().context("connecting the table"));
      return;
    }
    connected_ = true;
    state_ = DeviceState::active;
    running_ = true;
    on_status(std::move(status));
    emit(SupervisorEvent::Kind::connected,
         "table connected, watchdog " + std::to_string(options_.watchdog.count()) + " ms armed");
    schedule_heartbeat();
    schedule_poll();
    answer(std::move(done), ok());
  });
}

void Supervisor::shutdown(std::string reason, std::function<void()> done) {
  on_safety([this, reason = std::move(reason), done = std::move(done)]() mutable {
    if (connected_) command_stop(reason, {});
    running_ = false;
    heartbeat_timer_.cancel();
    poll_timer_.cancel();
    if (table_) table_->disconnect();
    connected_ = false;
    state_ = table_ ? DeviceState::inactive : DeviceState::none;
    publish();
    boost::asio::post(loop_, [alive = std::weak_ptr<bool>(alive_), done = std::move(done)] {
      if (!alive.expired()) done();
    });
  });
}

void Supervisor::schedule_heartbeat() {
  if (!running_) return;
  heartbeat_timer_.expires_after(options_.heartbeat);
  heartbeat_timer_.async_wait([this](const boost::system::error_code& ec) {
    if (ec || !running_) return;
    auto r = table_->heartbeat();
    if (!r && connected_) on_status(r.error().context("table heartbeat"));
    schedule_heartbeat();
  });
}

void Supervisor::schedule_poll() {
  if (!running_) return;
  poll_timer_.expires_after(options_.poll);
  poll_timer_.async_wait([this](const boost::system::error_code& ec) {
    if (ec || !running_) return;
    on_status(table_->read_status());
    check_loop();
    schedule_poll();
  });
}

bool Supervisor::loop_stalled() const {
  return shared_->ping_pending.load() && since(ping_sent_) > options_.loop_stall;
}

void Supervisor::check_loop() {
  if (!shared_->ping_pending.load()) {
    // The loop answered the last ping: a new one, and a new stall (if any) gets its own stop.
    stall_stopped_ = false;
    ping_sent_ = std::chrono::steady_clock::now();
    shared_->ping_pending.store(true);
    boost::asio::post(loop_, [shared = shared_] { shared->ping_pending.store(false); });
    return;
  }
  if (!loop_stalled()) return;
  // One stop for each stall (no new motion is accepted meanwhile: refuse_motion).
  const bool motion = !waiters_.empty() || (status_ && moving(*status_));
  if (stall_stopped_ || !motion) return;
  stall_stopped_ = true;
  std::string reason = fmt::format(
      "rigd's main loop has not answered for {:.1f} s (the limit is table.loop_stall_ms {}): "
      "the table is stopped rather than left moving under a daemon that does not answer",
      since(ping_sent_).count() / 1000.0, options_.loop_stall.count());
  fail_waiters(unsafe(reason));
  command_stop(reason, {});
}

Result<void> Supervisor::refuse_motion() const {
  if (!table_) return no_table();
  if (!connected_)
    return unsafe("the table is not connected (" + last_stop_reason_ +
                  "): no motion until the link is back");
  if (loop_stalled())
    return unsafe(
        fmt::format("rigd's main loop has not answered for {:.1f} s: no motion until "
                    "it does",
                    since(ping_sent_).count() / 1000.0));
  return ok();
}

void Supervisor::on_status(Result<TableStatus> r) {
  if (!r) {
    if (connected_) {
      connected_ = false;
      std::string reason = "lost the Modbus link to the table: " + r.error().message();
      last_stop_reason_ = reason;
      emit(SupervisorEvent::Kind::link_lost, reason);
      fail_waiters(unsafe(reason));
      // The link is down, so the stop may not reach the controller; its watchdog stops it.
      command_stop(reason, {});
    }
    publish();
    return;
  }
  if (!connected_) {
    connected_ = true;
    emit(SupervisorEvent::Kind::link_restored, "Modbus link to the table restored");
  }
  status_ = std::move(*r);
  status_time_ = std::chrono::steady_clock::now();
  std::string faults = fault_text(*status_);
  std::string safety;
  if (!status_->estop_ok)
    safety = "emergency stop pressed";
  else if (!status_->interlock_closed)
    safety = "interlock opened";
  else if (!status_->remote)
    safety = "remote switched off: the controller is in local mode";
  // The safety circuit first: an e-stop latches every axis's fault, and the status words are
  // read in more than one transaction, so a poll can see the controller's fault bit before
  // the axes' codes; the reason must still say "emergency stop".
  std::string problem = safety;
  if (!faults.empty()) problem += (problem.empty() ? "" : "; ") + ("table fault: " + faults);
  if (!problem.empty() && problem != last_fault_text_) {
    last_fault_text_ = problem;
    emit(SupervisorEvent::Kind::fault, problem);
    // Any new fault: controlled stop (harmless when idle) and the reason recorded.
    fail_waiters(unsafe(problem));
    command_stop(problem, {});
  } else if (problem.empty()) {
    last_fault_text_.clear();
  }
  check_waiters();
  emit(SupervisorEvent::Kind::status, "");
}

void Supervisor::fail_waiters(const Error& error) {
  auto waiters = std::move(waiters_);
  waiters_.clear();
  for (auto& w : waiters) {
    if (w->timer) w->timer->cancel();
    answer(std::move(w->done), error);
  }
}

void Supervisor::check_waiters() {
  if (!status_) return;
  std::vector<std::shared_ptr<MoveWait>> keep;
  auto waiters = std::move(waiters_);
  waiters_.clear();
  for (auto& w : waiters) {
    ++w->polls;
    bool all_in = true;
    for (Axis a : w->axes) {
      const auto* axis = status_->find(a);
      if (!axis) continue;
      if (axis->state == AxisState::moving) w->seen_moving = true;
      if (!w->reached(*axis)) all_in = false;
    }
    if (all_in) {
      if (w->timer) w->timer->cancel();
      answer(std::move(w->done), ok());
    } else {
      keep.push_back(std::move(w));
    }
  }
  for (auto& w : keep)
    waiters_.push_back(std::move(w));
}

void Supervisor::command(std::function<Result<void>(table::RateTable&)> send,
                         std::function<void(Result<void>)> done,
                         std::function<Result<void>(const TableStatus&)> check,
                         std::function<void(const Result<void>&)> answered) {
  if (!table_) {
    if (answered) answered(no_table());
    return answer(std::move(done), no_table());
  }
  auto* t = table_.get();
  std::optional<TableStatus> seen;
  auto r = [&]() -> Result<void> {
    if (check) {
      auto s = t->read_status();
      if (!s) return s.error();
      seen = *s;
      if (auto c = check(*s); !c) return c;
    }
    auto sent = send(*t);
    // The answer carries the state the command left: status read right after it is true.
    if (auto after = t->read_status()) seen = *after;
    return sent;
  }();
  if (answered) answered(r);
  if (seen) on_status(std::move(*seen));
  publish();
  answer(std::move(done), std::move(r));
}

void Supervisor::enable_drives(bool on, std::function<void(Result<void>)> done) {
  on_safety([this, on, done = std::move(done)]() mutable {
    std::function<Result<void>(const TableStatus&)> check;
    if (on)
      check = [](const TableStatus& s) -> Result<void> {
        if (!s.estop_ok) return unsafe("emergency stop is pressed: release it first");
        if (!s.interlock_closed) return unsafe("interlock open: close the enclosure door");
        if (!s.remote) return unsafe("table controller is in local mode: set its switch to remote");
        return ok();
      };
    command([on](table::RateTable& t) { return t.enable_drives(on); }, std::move(done),
            std::move(check));
  });
}

void Supervisor::move_axes(const math::AxisAngles& target, table::MoveProfile profile,
                           std::chrono::milliseconds wait_timeout,
                           std::function<void(Result<void>)> done) {
  on_safety([this, target, profile, wait_timeout, done = std::move(done)]() mutable {
    if (auto refused = refuse_motion(); !refused) return answer(std::move(done), refused);
    if (auto r = table::check_table_axes(target, axis_count_); !r)
      return answer(std::move(done), unsafe(r.error().message()));
    std::vector<std::pair<Axis, double>> commands;
    for (Axis a : table::table_axes(axis_count_))
      commands.push_back({a, a == Axis::inner    ? target.inner_deg
                             : a == Axis::middle ? target.middle_deg
                                                 : target.outer_deg});
    auto* t = table_.get();
    std::optional<TableStatus> seen;
    auto r = [&]() -> Result<void> {
      auto s = t->read_status();
      if (!s) return s.error().context("reading the table status before the move");
      seen = *s;
      for (auto [axis, deg] : commands)
        if (auto c = check_move(*s, options_.limits, axis, deg, profile); !c) return c;
      for (auto [axis, deg] : commands)
        if (auto m = t->move_to(axis, math::wrap_180(deg), profile); !m) {
          (void)t->stop();
          return m.error().context(std::string("moving the ") +
                                   std::string(table::to_string(axis)) + " axis (table stopped)");
        }
      return ok();
    }();
    // The status the command read is news for the supervisor too: a fault it found is acted
    // on now (controlled stop, reason recorded), not at the next poll.
    if (seen) on_status(std::move(*seen));
    if (!r) {
      if (r.error() == Errc::unsafe) emit(SupervisorEvent::Kind::refused, r.error().message());
      return answer(std::move(done), std::move(r));
    }
    if (wait_timeout.count() <= 0) return answer(std::move(done), ok());
    auto w = std::make_shared<MoveWait>();
    for (auto& c : commands)
      w->axes.push_back(c.first);
    w->done = std::move(done);
    // The controller latched the blocks already; wait for the next polls to see them.
    wait_for(std::move(w), wait_timeout);
  });
}

void Supervisor::wait_for(std::shared_ptr<MoveWait> w, std::chrono::milliseconds wait_timeout) {
  w->timer = std::make_unique<boost::asio::steady_timer>(io_, wait_timeout);
  w->timer->async_wait([this, weak = std::weak_ptr<MoveWait>(w),
                        wait_timeout](const boost::system::error_code& ec) {
    if (ec) return;
    auto w = weak.lock();
    if (!w) return;
    std::erase(waiters_, w);
    std::string reason =
        fmt::format("the table did not {} within {:.1f} s", w->what, wait_timeout.count() / 1000.0);
    command_stop(reason, {});
    answer(std::move(w->done), Error(Errc::timeout, reason + " (table stopped)"));
  });
  waiters_.push_back(std::move(w));
}

bool at_rate(const table::AxisStatus& a, double rate_dps) {
  return a.state == AxisState::rate &&
         std::abs(a.rate_dps - rate_dps) <=
             std::max(kRateSteadyFraction * std::abs(rate_dps), kRateSteadyDps);
}

void Supervisor::set_rate(Axis axis, double rate_dps, double accel_dps2,
                          std::function<void(Result<void>)> done,
                          std::chrono::milliseconds wait_timeout) {
  on_safety([this, axis, rate_dps, accel_dps2, wait_timeout, done = std::move(done)]() mutable {
    if (auto refused = refuse_motion(); !refused) return answer(std::move(done), refused);
    auto* t = table_.get();
    std::optional<TableStatus> seen;
    auto r = [&]() -> Result<void> {
      auto s = t->read_status();
      if (!s) return s.error();
      seen = *s;
      if (auto c = check_rate(*s, options_.limits, axis, rate_dps, accel_dps2); !c) return c;
      if (auto sent = t->set_rate(axis, rate_dps, accel_dps2); !sent) {
        (void)t->stop();
        return sent.error().context("table stopped");
      }
      return ok();
    }();
    if (seen) on_status(std::move(*seen));
    if (!r && r.error() == Errc::unsafe) emit(SupervisorEvent::Kind::refused, r.error().message());
    if (!r || wait_timeout.count() <= 0) return answer(std::move(done), std::move(r));
    auto w = std::make_shared<MoveWait>();
    w->axes = {axis};
    w->reached = [rate_dps](const table::AxisStatus& a) { return at_rate(a, rate_dps); };
    w->what = fmt::format("reach {:.3f} deg/s on the {} axis", rate_dps, table::to_string(axis));
    w->done = std::move(done);
    wait_for(std::move(w), wait_timeout);
  });
}

void Supervisor::hold(std::optional<Axis> axis, std::function<void(Result<void>)> done,
                      std::chrono::milliseconds wait_timeout) {
  on_safety([this, axis, wait_timeout, done = std::move(done)]() mutable {
    std::vector<Axis> axes;
    if (axis)
      axes = {*axis};
    else
      for (Axis a : table::table_axes(axis_count_))
        axes.push_back(a);
    // Answered on the safety thread: a wait for the standstill starts right there.
    auto answered = [this, axes, wait_timeout, done](const Result<void>& r) {
      if (!r || wait_timeout.count() <= 0) return answer(done, r);
      auto w = std::make_shared<MoveWait>();
      w->axes = axes;
      w->reached = [](const table::AxisStatus& a) {
        return (a.state == AxisState::holding || a.state == AxisState::in_position) &&
               std::abs(a.rate_dps) <= kRateSteadyDps;
      };
      w->what = "come to a standstill";
      w->done = done;
      wait_for(std::move(w), wait_timeout);
    };
    command(
        [axes](table::RateTable& t) -> Result<void> {
          for (Axis a : axes)
            if (auto h = t.hold(a); !h) return h;
          return ok();
        },
        {}, {}, std::move(answered));
  });
}

void Supervisor::command_stop(std::string reason, std::function<void(Result<void>)> done) {
  last_stop_reason_ = reason;
  ++stop_count_;
  if (!table_) {  // recorded and counted (a run's safety gate reads them); nothing to command
    emit(SupervisorEvent::Kind::stop, "stop (no table to stop): " + reason);
    return answer(std::move(done), ok());
  }
  emit(SupervisorEvent::Kind::stop, "controlled stop: " + reason);
  command([](table::RateTable& t) { return t.stop(); }, std::move(done));
}

void Supervisor::stop(std::string reason, std::function<void(Result<void>)> done) {
  on_safety([this, reason = std::move(reason), done = std::move(done)]() mutable {
    fail_waiters(Error(Errc::aborted, "stopped: " + reason));
    command_stop(std::move(reason), std::move(done));
  });
}

void Supervisor::trip(std::string reason) {
  on_safety([this, reason = std::move(reason)]() mutable {
    fail_waiters(unsafe(reason));
    command_stop(std::move(reason), {});
  });
}

void Supervisor::fault_reset(std::function<void(Result<void>)> done) {
  on_safety([this, done = std::move(done)]() mutable {
    command([](table::RateTable& t) { return t.reset_faults(); }, std::move(done), {},
            [this](const Result<void>& r) {
              if (r) last_fault_text_.clear();
            });
  });
}

}  // namespace rig::daemon
