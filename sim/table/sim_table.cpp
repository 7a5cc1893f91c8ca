#include "sim/table/sim_table.hpp"

#include <algorithm>
#include <array>
#include <cmath>

#include "rig/base/yaml_input.hpp"

namespace rig::sim {

using table::AxisState;
using table::FaultCode;
using table::RejectCode;
using namespace std::chrono_literals;

namespace {

constexpr double kMovingThresholdDps = 1e-4;
constexpr auto kStep = 1ms;

double wrap180(double deg) {
  double r = std::fmod(deg, 360.0);
  if (r <= -180.0) r += 360.0;
  if (r > 180.0) r -= 360.0;
  return r;
}

void brake(double& pos, double& vel, double accel, double dt) {
  const double v0 = vel;
  if (std::abs(vel) <= accel * dt)
    vel = 0;
  else
    vel -= std::copysign(accel * dt, vel);
  pos += 0.5 * (v0 + vel) * dt;
}

const char* axis_key(int k) {
  return k == 0 ? "inner" : k == 1 ? "middle" : "outer";
}

// A map of three angles in degrees keyed by `names`, each 0 when left out.
Result<std::array<double, 3>> three_angles(const yamlcfg::Section& sec,
                                           const std::array<const char*, 3>& names) {
  RIG_TRY(sec.only({names[0], names[1], names[2]}));
  std::array<double, 3> v{};
  for (std::size_t k = 0; k < 3; ++k) {
    RIG_ASSIGN(v[k], sec.get<double>(names[k], 0.0));
  }
  return v;
}

}  // namespace

SimTable::SimTable(SimTableConfig config, const SimClock& clock)
    : config_(std::move(config)), clock_(clock) {
  config_.geometry.axes = config_.axes;
  power_up_ = last_update_ = record_start_ = clock_.now();
  interlock_closed_ = config_.interlock_closed;
  estop_ok_ = config_.estop_ok;
  remote_ = config_.remote;
  watchdog_ms_ = config_.watchdog_ms;
  for (int k = 0; k < 3; ++k) {
    auto& a = axes_[std::size_t(k)];
    a.present = config_.axes == 3 || k != 1;
    a.limits = config_.limits[std::size_t(k)];
    a.pos = a.present ? config_.initial_position_deg[std::size_t(k)] : 0.0;
    if (a.limits.unlimited) a.pos = wrap180(a.pos);
    a.target = a.pos;
  }
}

void SimTable::advance() const {
  const auto now = clock_.now();
  while (last_update_ < now) {
    auto dt = std::min<SimClock::duration>(kStep, now - last_update_);
    bool quiet = true;
    for (const auto& a : axes_) {
      if (!a.present) continue;
      const bool settling =
          a.mode == Mode::position &&
          a.settled_s < std::chrono::duration<double>(config_.settle_time).count();
      if (a.vel != 0 || a.mode == Mode::rate || (a.mode == Mode::position && a.pos != a.target) ||
          settling)
        quiet = false;
    }
    const bool watching = watchdog_armed_ && watchdog_ms_ > 0;
    const auto expiry = last_kick_ + std::chrono::milliseconds(watchdog_ms_);
    if (quiet) {
      dt = now - last_update_;
      if (watching && expiry > last_update_)
        dt = std::min<SimClock::duration>(dt, expiry - last_update_);
    }
    const auto t = last_update_ + dt;
    if (watching && t >= expiry) {
      watchdog_armed_ = false;
      if (drives_enabled_) {
        controlled_stop_locked("watchdog expired", expiry);
        latch_all_locked(FaultCode::watchdog_expired);
      }
    }
    step(std::chrono::duration<double>(dt).count());
    last_update_ = t;
  }
}

void SimTable::step(double dt) const {
  if (dt <= 0) return;
  for (auto& a : axes_) {
    if (!a.present) continue;
    const double amax = a.limits.max_accel_dps2;
    if (!drives_enabled_ || a.fault != FaultCode::none) {
      brake(a.pos, a.vel, amax, dt);
    } else if (a.mode == Mode::hold) {
      brake(a.pos, a.vel, a.accel > 0 ? a.accel : amax, dt);
    } else if (a.mode == Mode::rate) {
      const double v0 = a.vel;
      a.vel += std::clamp(a.speed - a.vel, -a.accel * dt, a.accel * dt);
      a.pos += 0.5 * (v0 + a.vel) * dt;
      if (!a.limits.unlimited && a.vel != 0) {
        const double stopping = a.vel * a.vel / (2 * amax);
        if ((a.vel > 0 && a.pos + stopping >= a.limits.max_deg) ||
            (a.vel < 0 && a.pos - stopping <= a.limits.min_deg)) {
          a.fault = FaultCode::travel_limit;
          a.mode = Mode::hold;
          a.accel = amax;
        }
      }
    } else {
      double err = a.target - a.pos;
      if (a.limits.unlimited) err = wrap180(err);
      const double acc = a.accel;
      const double v_des =
          std::copysign(std::min(a.speed, std::sqrt(2 * acc * std::abs(err))), err);
      const double v_new = a.vel + std::clamp(v_des - a.vel, -acc * dt, acc * dt);
      const double travel = 0.5 * (a.vel + v_new) * dt;
      if (std::abs(err) < 1e-12 ||
          (travel * err >= err * err && std::abs(v_new) <= 2 * acc * dt + 1e-9)) {
        a.pos = a.target;
        a.vel = 0;
      } else {
        a.pos += travel;
        a.vel = v_new;
      }
    }
    if (a.limits.unlimited) {
      a.pos = wrap180(a.pos);
    } else if (a.pos > a.limits.max_deg || a.pos < a.limits.min_deg) {
      a.pos = std::clamp(a.pos, a.limits.min_deg, a.limits.max_deg);
      a.vel = 0;
    }
    double err = a.target - a.pos;
    if (a.limits.unlimited) err = wrap180(err);
    if (a.mode == Mode::position && a.vel == 0 && std::abs(err) <= config_.in_position_window_deg)
      a.settled_s += dt;
    else
      a.settled_s = 0;
  }
}

void SimTable::controlled_stop_locked(const char* reason, SimClock::time_point at) const {
  for (auto& a : axes_) {
    a.mode = Mode::hold;
    a.accel = a.limits.max_accel_dps2;
  }
  stop_began_ = at;
  stop_reason_ = reason;
}

void SimTable::latch_all_locked(FaultCode fault) const {
  for (auto& a : axes_)
    if (a.present) a.fault = fault;
}

bool SimTable::any_motion_locked() const {
  for (const auto& a : axes_) {
    if (!a.present) continue;
    if (std::abs(a.vel) > kMovingThresholdDps) return true;
    if (drives_enabled_ &&
        (a.mode == Mode::rate || (a.mode == Mode::position && a.pos != a.target)))
      return true;
  }
  return false;
}

AxisState SimTable::state_locked(const AxisSim& a) const {
  if (a.fault != FaultCode::none) return AxisState::fault;
  if (!drives_enabled_) return AxisState::disabled;
  switch (a.mode) {
    case Mode::rate:
      return AxisState::rate;
    case Mode::position:
      return a.settled_s >= std::chrono::duration<double>(config_.settle_time).count()
                 ? AxisState::in_position
                 : AxisState::moving;
    case Mode::hold:
      return a.vel != 0 ? AxisState::moving : AxisState::holding;
  }
  return AxisState::holding;
}

void SimTable::write_drives_enable(bool on) {
  std::lock_guard lock(mutex_);
  advance();
  if (on) {
    if (!remote_ || !estop_ok_) return;
    drives_coil_ = true;
    if (!drives_enabled_) {
      drives_enabled_ = true;
      for (auto& a : axes_) {
        a.mode = Mode::hold;
        a.accel = a.limits.max_accel_dps2;
      }
    }
  } else {
    drives_coil_ = false;
    if (drives_enabled_ && any_motion_locked())
      controlled_stop_locked("drives disabled", last_update_);
    drives_enabled_ = false;
    for (auto& a : axes_)
      a.mode = Mode::hold;
  }
}

void SimTable::write_stop() {
  std::lock_guard lock(mutex_);
  advance();
  controlled_stop_locked("stop coil", last_update_);
}

void SimTable::write_fault_reset() {
  std::lock_guard lock(mutex_);
  advance();
  if (!remote_) return;
  for (auto& a : axes_) {
    if (a.fault == FaultCode::interlock_opened && !interlock_closed_) continue;
    if (a.fault == FaultCode::estop && !estop_ok_) continue;
    if (a.fault != FaultCode::none) {
      a.fault = FaultCode::none;
      a.mode = Mode::hold;
      a.accel = a.limits.max_accel_dps2;
    }
  }
}

void SimTable::write_heartbeat(std::uint16_t value) {
  std::lock_guard lock(mutex_);
  advance();
  const auto now = clock_.now();
  if (heard_) worst_heartbeat_gap_ = std::max(worst_heartbeat_gap_, now - last_heartbeat_);
  heard_ = true;
  last_heartbeat_ = now;
  ++heartbeat_writes_;
  if (!watchdog_armed_ || value != heartbeat_) last_kick_ = last_update_;
  watchdog_armed_ = true;
  heartbeat_ = value;
}

void SimTable::write_watchdog_ms(std::uint16_t ms) {
  std::lock_guard lock(mutex_);
  advance();
  watchdog_ms_ = ms;
  last_kick_ = last_update_;
}

RejectCode SimTable::write_command(int k, const CommandBlock& b, std::uint16_t seq) {
  std::lock_guard lock(mutex_);
  advance();
  if (k < 0 || k > 2) return RejectCode::bad_mode;
  auto& a = axes_[std::size_t(k)];
  const double amax = a.limits.max_accel_dps2;
  auto decide = [&]() -> RejectCode {
    if (!remote_) return RejectCode::not_remote;
    if (!a.present || b.mode > 2) return RejectCode::bad_mode;
    if (b.mode == 0) return RejectCode::accepted;
    if (a.fault != FaultCode::none) return RejectCode::faulted;
    if (!interlock_closed_) return RejectCode::interlock_open;
    if (!drives_enabled_) return RejectCode::drives_disabled;
    auto within = [](double v, double max) { return std::isfinite(v) && v > 0 && v <= max; };
    if (b.mode == 1) {
      if (!std::isfinite(b.target_deg)) return RejectCode::target_outside_travel;
      if (!a.limits.unlimited &&
          (b.target_deg < a.limits.min_deg || b.target_deg > a.limits.max_deg))
        return RejectCode::target_outside_travel;
      if (!within(b.rate_dps, a.limits.max_rate_dps) || !within(b.accel_dps2, amax))
        return RejectCode::rate_or_accel_over_limit;
    } else {
      if (!std::isfinite(b.rate_dps) || std::abs(b.rate_dps) > a.limits.max_rate_dps ||
          !within(b.accel_dps2, amax))
        return RejectCode::rate_or_accel_over_limit;
    }
    return RejectCode::accepted;
  };
  const RejectCode reject = decide();
  a.ack_seq = seq;
  a.reject = reject;
  if (reject != RejectCode::accepted) return reject;
  switch (b.mode) {
    case 0:
      a.mode = Mode::hold;
      a.accel = (std::isfinite(b.accel_dps2) && b.accel_dps2 > 0 && b.accel_dps2 <= amax)
                    ? b.accel_dps2
                    : amax;
      break;
    case 1:
      a.mode = Mode::position;
      a.target = a.limits.unlimited ? wrap180(b.target_deg) : b.target_deg;
      a.speed = b.rate_dps;
      a.accel = b.accel_dps2;
      a.settled_s = 0;
      break;
    default:
      a.mode = Mode::rate;
      a.speed = b.rate_dps;
      a.accel = b.accel_dps2;
      break;
  }
  return reject;
}

void SimTable::set_interlock_closed(bool closed) {
  std::lock_guard lock(mutex_);
  advance();
  if (!closed && interlock_closed_ && any_motion_locked()) {
    controlled_stop_locked("interlock opened", last_update_);
    latch_all_locked(FaultCode::interlock_opened);
  }
  interlock_closed_ = closed;
}

void SimTable::set_estop_pressed(bool pressed) {
  std::lock_guard lock(mutex_);
  advance();
  if (pressed && estop_ok_) {
    drives_enabled_ = false;
    drives_coil_ = false;
    controlled_stop_locked("e-stop", last_update_);
    latch_all_locked(FaultCode::estop);
  }
  estop_ok_ = !pressed;
}

void SimTable::set_remote(bool remote) {
  std::lock_guard lock(mutex_);
  advance();
  remote_ = remote;
}

void SimTable::latch_fault(int k, FaultCode fault) {
  std::lock_guard lock(mutex_);
  advance();
  if (k < 0 || k > 2 || !axes_[std::size_t(k)].present) return;
  auto& a = axes_[std::size_t(k)];
  a.fault = fault;
  a.mode = Mode::hold;
  a.accel = a.limits.max_accel_dps2;
}

SimTableSnapshot SimTable::snapshot() const {
  std::lock_guard lock(mutex_);
  advance();
  SimTableSnapshot s;
  for (std::size_t k = 0; k < 3; ++k) {
    const auto& a = axes_[k];
    auto& o = s.axes[k];
    o.present = a.present;
    o.ack_seq = a.ack_seq;  // an absent axis still acknowledges, with reject code 1
    o.reject = a.reject;
    if (!a.present) continue;
    o.position_deg = wrap180(a.pos);
    o.rate_dps = a.vel;
    o.state = state_locked(a);
    o.fault = a.fault;
    o.ack_seq = a.ack_seq;
    o.reject = a.reject;
    s.fault = s.fault || a.fault != FaultCode::none;
    s.all_stopped = s.all_stopped && std::abs(a.vel) <= kMovingThresholdDps;
  }
  s.interlock_closed = interlock_closed_;
  s.estop_ok = estop_ok_;
  s.drives_enabled = drives_enabled_;
  s.drives_coil = drives_coil_;
  s.remote = remote_;
  s.heartbeat_echo = heartbeat_;
  s.watchdog_ms = watchdog_ms_;
  s.controller_time_ms = std::uint32_t(
      std::chrono::duration_cast<std::chrono::milliseconds>(last_update_ - power_up_).count());
  s.stop_began = stop_began_;
  s.stop_reason = stop_reason_;
  return s;
}

HeartbeatRecord SimTable::heartbeat_record(bool reset) {
  std::lock_guard lock(mutex_);
  const auto now = clock_.now();
  HeartbeatRecord r;
  r.writes = heartbeat_writes_;
  r.worst_gap = worst_heartbeat_gap_;
  if (heard_) r.worst_gap = std::max(r.worst_gap, now - last_heartbeat_);
  r.since = now - record_start_;
  if (reset) {
    record_start_ = now;
    heartbeat_writes_ = 0;
    worst_heartbeat_gap_ = SimClock::duration{0};
  }
  return r;
}

bool SimTable::all_stopped() const {
  return snapshot().all_stopped;
}

std::optional<SimClock::time_point> SimTable::stop_began() const {
  std::lock_guard lock(mutex_);
  advance();
  return stop_began_;
}

rig::math::AxisAngles SimTable::angles_locked() const {
  return {wrap180(axes_[0].pos), axes_[1].present ? wrap180(axes_[1].pos) : 0.0,
          wrap180(axes_[2].pos)};
}

Eigen::Quaterniond SimTable::true_housing_attitude() const {
  std::lock_guard lock(mutex_);
  advance();
  return rig::math::housing_quaternion(config_.geometry, angles_locked());
}

HousingState SimTable::true_housing_state() const {
  std::lock_guard lock(mutex_);
  advance();
  return {last_update_, rig::math::housing_quaternion(config_.geometry, angles_locked()),
          rate_locked()};
}

Eigen::Vector3d SimTable::true_housing_rate() const {
  std::lock_guard lock(mutex_);
  advance();
  return rate_locked();
}

Eigen::Vector3d SimTable::rate_locked() const {
  constexpr double h = 1e-3;
  const auto a0 = angles_locked();
  auto a1 = a0;
  a1.inner_deg += axes_[0].vel * h;
  if (axes_[1].present) a1.middle_deg += axes_[1].vel * h;
  a1.outer_deg += axes_[2].vel * h;
  const Eigen::Matrix3d c0 = rig::math::housing_attitude(config_.geometry, a0);
  const Eigen::Matrix3d c1 = rig::math::housing_attitude(config_.geometry, a1);
  const Eigen::AngleAxisd delta(Eigen::Matrix3d(c0.transpose() * c1));
  return delta.axis() * (delta.angle() / h);
}

bool SimTable::housing_moving() const {
  std::lock_guard lock(mutex_);
  advance();
  for (const auto& a : axes_)
    if (a.present && std::abs(a.vel) > kMovingThresholdDps) return true;
  return false;
}

Result<SimTableConfig> load_sim_table_config(const YAML::Node& node, std::string_view file) {
  SimTableConfig c;
  if (!node) return c;
  yamlcfg::Section s(node, file, "table");
  RIG_TRY(s.only({"axes", "word_order", "watchdog_ms", "in_position_window_deg", "settle_time_ms",
                  "interlock_closed", "estop_ok", "remote", "initial_position_deg", "limits",
                  "geometry"}));
  {
    RIG_ASSIGN(auto axes, s.get<int>("axes", c.axes));
    RIG_ASSIGN(auto order, s.get<std::string>("word_order", "abcd"));
    RIG_ASSIGN(auto wd, s.get<int>("watchdog_ms", c.watchdog_ms));
    RIG_ASSIGN(auto window, s.get<double>("in_position_window_deg", c.in_position_window_deg));
    RIG_ASSIGN(auto settle, s.get<int>("settle_time_ms", int(c.settle_time.count())));
    RIG_ASSIGN(c.interlock_closed, s.get<bool>("interlock_closed", c.interlock_closed));
    RIG_ASSIGN(c.estop_ok, s.get<bool>("estop_ok", c.estop_ok));
    RIG_ASSIGN(c.remote, s.get<bool>("remote", c.remote));
    if (axes != 2 && axes != 3) return s.error(s["axes"], "axes must be 2 or 3");
    auto wo = rig::modbus::parse_word_order(order);
    if (!wo) return s.error(s["word_order"], wo.error().message());
    if (wd < 0 || wd > 65535) return s.error(s["watchdog_ms"], "watchdog_ms must be 0..65535");
    if (window <= 0) return s.error(s["in_position_window_deg"], "must be positive");
    if (settle < 0) return s.error(s["settle_time_ms"], "must not be negative");
    c.axes = axes;
    c.word_order = *wo;
    c.watchdog_ms = std::uint16_t(wd);
    c.in_position_window_deg = window;
    c.settle_time = std::chrono::milliseconds(settle);
  }
  if (s.has("initial_position_deg")) {
    auto sec = s.child("initial_position_deg");
    RIG_TRY(sec.only({"inner", "middle", "outer"}));
    for (int k = 0; k < 3; ++k) {
      auto& position = c.initial_position_deg[std::size_t(k)];
      RIG_ASSIGN(position, sec.get<double>(axis_key(k), position));
    }
  }
  if (s.has("limits")) {
    auto limits = s.child("limits");
    RIG_TRY(limits.only({"inner", "middle", "outer"}));
    for (int k = 0; k < 3; ++k) {
      if (!limits.has(axis_key(k))) continue;
      auto sec = limits.child(axis_key(k));
      RIG_TRY(sec.only({"unlimited", "min_deg", "max_deg", "max_rate_dps", "max_accel_dps2"}));
      auto& l = c.limits[std::size_t(k)];
      RIG_ASSIGN(auto unlimited,
                 sec.get<bool>("unlimited", !(sec.has("min_deg") || sec.has("max_deg"))));
      RIG_ASSIGN(auto lo, sec.get<double>("min_deg", l.min_deg));
      RIG_ASSIGN(auto hi, sec.get<double>("max_deg", l.max_deg));
      RIG_ASSIGN(auto rate, sec.get<double>("max_rate_dps", l.max_rate_dps));
      RIG_ASSIGN(auto acc, sec.get<double>("max_accel_dps2", l.max_accel_dps2));
      if (!unlimited && !(lo < hi)) return sec.error("min_deg must be below max_deg");
      if (rate <= 0 || acc <= 0) return sec.error("max_rate_dps and max_accel_dps2 must be > 0");
      l = {unlimited, lo, hi, rate, acc};
    }
  }
  if (s.has("geometry")) {
    auto sec = s.child("geometry");
    RIG_TRY(sec.only({"base_azimuth_deg", "base_tilt_roll_deg", "base_tilt_pitch_deg",
                      "encoder_offset_deg", "inner_middle_nonorthogonality_deg",
                      "middle_outer_nonorthogonality_deg", "fixture_error_deg"}));
    auto& g = c.geometry;
    RIG_ASSIGN(g.base_azimuth_deg, sec.get<double>("base_azimuth_deg", 0.0));
    RIG_ASSIGN(g.base_tilt_roll_deg, sec.get<double>("base_tilt_roll_deg", 0.0));
    RIG_ASSIGN(g.base_tilt_pitch_deg, sec.get<double>("base_tilt_pitch_deg", 0.0));
    RIG_ASSIGN(g.inner_middle_nonorthogonality_deg,
               sec.get<double>("inner_middle_nonorthogonality_deg", 0.0));
    RIG_ASSIGN(g.middle_outer_nonorthogonality_deg,
               sec.get<double>("middle_outer_nonorthogonality_deg", 0.0));
    if (sec.has("encoder_offset_deg")) {
      RIG_ASSIGN(auto e,
                 three_angles(sec.child("encoder_offset_deg"), {"inner", "middle", "outer"}));
      g.encoder_offset_deg = {e[0], e[1], e[2]};
    }
    if (sec.has("fixture_error_deg")) {
      RIG_ASSIGN(auto f,
                 three_angles(sec.child("fixture_error_deg"), {"roll", "pitch", "heading"}));
      g.fixture_error = {f[0], f[1], f[2]};
    }
  }
  c.geometry.axes = c.axes;
  return c;
}

}  // namespace rig::sim
