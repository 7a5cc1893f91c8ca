#include "rig/daemon/supervisor.hpp"

#include <fmt/format.h>

#include <boost/asio/post.hpp>
#include <cmath>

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
  std::function<void(Result<void>)> done;
  std::unique_ptr<boost::asio::steady_timer> timer;
  bool seen_moving = false;
  int polls = 0;
};

Supervisor::Supervisor(boost::asio::any_io_executor loop, std::unique_ptr<table::RateTable> table,
                       Options options)
    : loop_(loop),
      table_(std::move(table)),
      options_(std::move(options)),
      worker_(std::make_unique<ModbusWorker>(loop, "table")),
      heartbeat_timer_(loop),
      poll_timer_(loop),
      alive_(std::make_shared<bool>(true)) {
  axis_count_ = table_->axis_count();
}

Supervisor::~Supervisor() {
  running_ = false;
  heartbeat_timer_.cancel();
  poll_timer_.cancel();
  worker_->shutdown();
}

void Supervisor::add_event_listener(std::function<void(const SupervisorEvent&)> listener) {
  listeners_.push_back(std::move(listener));
}

void Supervisor::emit(SupervisorEvent::Kind kind, std::string message) {
  SupervisorEvent e{kind, std::move(message)};
  for (auto& l : listeners_)
    l(e);
}

void Supervisor::start(std::function<void(Result<void>)> done) {
  auto* t = table_.get();
  auto watchdog = options_.watchdog;
  std::weak_ptr<bool> alive = alive_;
  worker_->run(
      [t, watchdog]() -> Result<TableStatus> {
        if (auto r = t->connect(); !r) return r.error();
        if (auto r = t->set_watchdog(watchdog); !r)
          return r.error().context("setting the watchdog");
        if (auto r = t->heartbeat(); !r) return r.error();
        return t->read_status();
      },
      [this, alive, done = std::move(done)](Result<TableStatus> r) {
        if (alive.expired()) return;
        if (!r) {
          state_ = DeviceState::inactive;
          done(r.error().context("connecting the table"));
          return;
        }
        connected_ = true;
        state_ = DeviceState::active;
        running_ = true;
        on_status(std::move(r));
        emit(
            SupervisorEvent::Kind::connected,
            "table connected, watchdog " + std::to_string(options_.watchdog.count()) + " ms armed");
        schedule_heartbeat();
        schedule_poll();
        done(ok());
      });
}

void Supervisor::shutdown(std::string reason, std::function<void()> done) {
  std::weak_ptr<bool> alive = alive_;
  auto finish = [this, alive, done = std::move(done)](Result<void>) {
    if (alive.expired()) return;
    running_ = false;
    heartbeat_timer_.cancel();
    poll_timer_.cancel();
    auto* t = table_.get();
    worker_->run([t] { t->disconnect(); },
                 [this, alive, done] {
                   if (alive.expired()) return;
                   connected_ = false;
                   state_ = DeviceState::inactive;
                   done();
                 });
  };
  if (connected_)
    command_stop(std::move(reason), std::move(finish));
  else
    finish(ok());
}

void Supervisor::schedule_heartbeat() {
  if (!running_) return;
  heartbeat_timer_.expires_after(options_.heartbeat);
  std::weak_ptr<bool> alive = alive_;
  heartbeat_timer_.async_wait([this, alive](const boost::system::error_code& ec) {
    if (ec || alive.expired() || !running_) return;
    if (!heartbeat_in_flight_) {
      heartbeat_in_flight_ = true;
      auto* t = table_.get();
      worker_->run([t] { return t->heartbeat(); },
                   [this, alive](Result<void> r) {
                     if (alive.expired()) return;
                     heartbeat_in_flight_ = false;
                     if (!r && connected_) on_status(r.error().context("table heartbeat"));
                   });
    }
    schedule_heartbeat();
  });
}

void Supervisor::schedule_poll() {
  if (!running_) return;
  poll_timer_.expires_after(options_.poll);
  std::weak_ptr<bool> alive = alive_;
  poll_timer_.async_wait([this, alive](const boost::system::error_code& ec) {
    if (ec || alive.expired() || !running_) return;
    if (!poll_in_flight_) {
      poll_in_flight_ = true;
      auto* t = table_.get();
      worker_->run([t] { return t->read_status(); },
                   [this, alive](Result<TableStatus> r) {
                     if (alive.expired()) return;
                     poll_in_flight_ = false;
                     on_status(std::move(r));
                   });
    }
    schedule_poll();
  });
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
      command_stop(reason, [](Result<void>) {});
    }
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
  std::string problem = !faults.empty() ? "table fault: " + faults : safety;
  if (!problem.empty() && problem != last_fault_text_) {
    last_fault_text_ = problem;
    emit(SupervisorEvent::Kind::fault, problem);
    // Any new fault: controlled stop (harmless when idle) and the reason recorded.
    fail_waiters(unsafe(problem));
    command_stop(problem, [](Result<void>) {});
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
    w->done(error);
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
      auto st = axis->state;
      if (st == AxisState::moving) w->seen_moving = true;
      if (st != AxisState::in_position) all_in = false;
    }
    if (all_in) {
      if (w->timer) w->timer->cancel();
      w->done(ok());
    } else {
      keep.push_back(std::move(w));
    }
  }
  for (auto& w : keep)
    waiters_.push_back(std::move(w));
}

bool Supervisor::motion_allowed() const {
  return connected_ && status_ && check_motion_allowed(*status_).ok();
}

std::string Supervisor::motion_refusal() const {
  if (!connected_) return "the table is not connected";
  if (!status_) return "no table status yet";
  auto r = check_motion_allowed(*status_);
  return r ? "" : r.error().message();
}

void Supervisor::command(std::function<Result<void>(table::RateTable&)> send,
                         std::function<void(Result<void>)> done,
                         std::function<Result<void>(const TableStatus&)> check,
                         std::function<void(const Result<void>&)> answered) {
  auto* t = table_.get();
  std::weak_ptr<bool> alive = alive_;
  auto seen = std::make_shared<std::optional<TableStatus>>();
  worker_->run(
      [t, seen, send = std::move(send), check = std::move(check)]() -> Result<void> {
        if (check) {
          auto s = t->read_status();
          if (!s) return s.error();
          *seen = *s;
          if (auto r = check(*s); !r) return r;
        }
        auto r = send(*t);
        // The answer carries the state the command left: status read right after it is true.
        if (auto after = t->read_status()) *seen = *after;
        return r;
      },
      [this, alive, seen, done = std::move(done), answered = std::move(answered)](Result<void> r) {
        if (alive.expired()) return;
        if (answered) answered(r);
        if (*seen) on_status(std::move(**seen));
        done(std::move(r));
      });
}

void Supervisor::enable_drives(bool on, std::function<void(Result<void>)> done) {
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
}

void Supervisor::move_axes(const math::AxisAngles& target, table::MoveProfile profile,
                           std::chrono::milliseconds wait_timeout,
                           std::function<void(Result<void>)> done) {
  if (!connected_) {
    done(unsafe("the table is not connected (" + last_stop_reason_ +
                "): no motion until the link is back"));
    return;
  }
  if (auto r = table::check_table_axes(target, axis_count_); !r) {
    done(unsafe(r.error().message()));
    return;
  }
  std::vector<std::pair<Axis, double>> commands;
  for (Axis a : table::table_axes(axis_count_))
    commands.push_back({a, a == Axis::inner    ? target.inner_deg
                           : a == Axis::middle ? target.middle_deg
                                               : target.outer_deg});
  auto* t = table_.get();
  auto limits = options_.limits;
  std::weak_ptr<bool> alive = alive_;
  auto seen = std::make_shared<std::optional<TableStatus>>();
  worker_->run(
      [t, commands, profile, limits, seen]() -> Result<void> {
        auto s = t->read_status();
        if (!s) return s.error().context("reading the table status before the move");
        *seen = *s;
        for (auto [axis, deg] : commands)
          if (auto r = check_move(*s, limits, axis, deg, profile); !r) return r;
        for (auto [axis, deg] : commands)
          if (auto r = t->move_to(axis, math::wrap_180(deg), profile); !r) {
            (void)t->stop();
            return r.error().context(std::string("moving the ") +
                                     std::string(table::to_string(axis)) + " axis (table stopped)");
          }
        return ok();
      },
      [this, alive, seen, commands, wait_timeout, done = std::move(done)](Result<void> r) mutable {
        if (alive.expired()) return;
        // The status the command read is news for the supervisor too: a fault it found is acted
        // on now (controlled stop, reason recorded), not at the next poll.
        if (*seen) on_status(std::move(**seen));
        if (!r) {
          if (r.error() == Errc::unsafe) emit(SupervisorEvent::Kind::refused, r.error().message());
          done(std::move(r));
          return;
        }
        if (wait_timeout.count() <= 0) {
          done(ok());
          return;
        }
        auto w = std::make_shared<MoveWait>();
        for (auto& c : commands)
          w->axes.push_back(c.first);
        w->done = std::move(done);
        w->timer = std::make_unique<boost::asio::steady_timer>(loop_, wait_timeout);
        std::weak_ptr<MoveWait> weak = w;
        w->timer->async_wait([this, alive, weak,
                              wait_timeout](const boost::system::error_code& ec) {
          if (ec || alive.expired()) return;
          auto w = weak.lock();
          if (!w) return;
          std::erase(waiters_, w);
          std::string reason = fmt::format("the table did not reach its position within {:.1f} s",
                                           wait_timeout.count() / 1000.0);
          command_stop(reason, [](Result<void>) {});
          w->done(Error(Errc::timeout, reason + " (table stopped)"));
        });
        // The controller latched the blocks already; wait for the next polls to see them.
        waiters_.push_back(std::move(w));
      });
}

void Supervisor::set_rate(Axis axis, double rate_dps, double accel_dps2,
                          std::function<void(Result<void>)> done) {
  if (!connected_) {
    done(unsafe("the table is not connected (" + last_stop_reason_ +
                "): no motion until the link is back"));
    return;
  }
  auto* t = table_.get();
  auto limits = options_.limits;
  std::weak_ptr<bool> alive = alive_;
  auto seen = std::make_shared<std::optional<TableStatus>>();
  worker_->run(
      [t, axis, rate_dps, accel_dps2, limits, seen]() -> Result<void> {
        auto s = t->read_status();
        if (!s) return s.error();
        *seen = *s;
        if (auto r = check_rate(*s, limits, axis, rate_dps, accel_dps2); !r) return r;
        return t->set_rate(axis, rate_dps, accel_dps2);
      },
      [this, alive, seen, done = std::move(done)](Result<void> r) {
        if (alive.expired()) return;
        if (*seen) on_status(std::move(**seen));
        if (!r && r.error() == Errc::unsafe)
          emit(SupervisorEvent::Kind::refused, r.error().message());
        done(std::move(r));
      });
}

void Supervisor::hold(std::optional<Axis> axis, std::function<void(Result<void>)> done) {
  command(
      [axis, count = axis_count_](table::RateTable& t) -> Result<void> {
        if (axis) return t.hold(*axis);
        for (Axis a : table::table_axes(count))
          if (auto h = t.hold(a); !h) return h;
        return ok();
      },
      std::move(done));
}

void Supervisor::command_stop(std::string reason, std::function<void(Result<void>)> done) {
  last_stop_reason_ = reason;
  ++stop_count_;
  emit(SupervisorEvent::Kind::stop, "controlled stop: " + reason);
  command([](table::RateTable& t) { return t.stop(); }, std::move(done));
}

void Supervisor::stop(std::string reason, std::function<void(Result<void>)> done) {
  fail_waiters(Error(Errc::aborted, "stopped: " + reason));
  command_stop(std::move(reason), std::move(done));
}

void Supervisor::trip(std::string reason) {
  fail_waiters(unsafe(reason));
  command_stop(std::move(reason), [](Result<void>) {});
}

void Supervisor::fault_reset(std::function<void(Result<void>)> done) {
  command([](table::RateTable& t) { return t.reset_faults(); }, std::move(done), {},
          [this](const Result<void>& r) {
            if (r) last_fault_text_.clear();
          });
}

}  // namespace rig::daemon
