#include "sim/ins/sim_ins.hpp"

#include <boost/asio/dispatch.hpp>
#include <boost/asio/post.hpp>
#include <cmath>
#include <functional>
#include <optional>

#include "drivers/ins/calibration_blocks.hpp"
#include "rig/math/attitude.hpp"
#include "sim/ins/error_model.hpp"

namespace rig::sim {

namespace asio = boost::asio;
using namespace rig::ins::canopen;
using Clock = std::chrono::steady_clock;

namespace {

constexpr std::uint32_t save_signature = 0x65766173;  // "save"
constexpr std::uint32_t load_signature = 0x64616F6C;  // "load"

struct Meta {
  std::uint8_t size;
  bool writable;
};

const std::vector<rig::ins::ParameterBlock>& blocks() {
  return rig::ins::parameter_blocks();
}

// Position of the block whose pending or active object is `index`, or -1.
int block_of(std::uint16_t index) {
  for (std::size_t b = 0; b < blocks().size(); ++b)
    if (blocks()[b].pending_index == index || blocks()[b].active_index == index) return int(b);
  return -1;
}

// The object dictionary of docs/icd.md §B: the entry's type size and access, or the abort code.
std::variant<Meta, std::uint32_t> lookup(std::uint16_t index, std::uint8_t sub) {
  auto only = [&](std::initializer_list<std::uint8_t> subs,
                  Meta meta) -> std::variant<Meta, std::uint32_t> {
    for (auto s : subs)
      if (s == sub) return meta;
    return abort_code::no_such_sub_index;
  };
  switch (index) {
    case 0x1000:
      return only({0}, {4, false});
    case 0x1001:
      return only({0}, {1, false});
    case 0x1010:
      return only({1}, {4, true});
    case 0x1011:
      return only({1}, {4, true});
    case 0x1017:
      return only({0}, {2, true});
    case 0x1018:
      return only({1, 2, 3, 4}, {4, false});
    case 0x1800:
    case 0x1804:
      return only({5}, {2, true});
    case 0x2200:
      return only({1}, {4, true});
  }
  if (const int b = block_of(index); b >= 0) {
    const auto& block = blocks()[std::size_t(b)];
    const bool pending = index == block.pending_index;
    if (sub >= 1 && sub <= block.fields.size()) return Meta{4, pending};
    if (sub == block.enable_sub) return Meta{1, pending};
    if (sub == block.crc_sub && pending) return Meta{4, false};
    return abort_code::no_such_sub_index;
  }
  return abort_code::no_such_object;
}

// The block key of position b and its raw status bits.
constexpr std::uint8_t kApplied[] = {0, rig::ins::raw_status_bit::gyro_calibration_applied,
                                     rig::ins::raw_status_bit::accel_calibration_applied};
constexpr std::uint8_t kFailed[] = {0, rig::ins::raw_status_bit::gyro_calibration_error,
                                    rig::ins::raw_status_bit::accel_calibration_error};

// Adds `increment` counts to a running total, carrying the fraction below a count.
void accumulate(std::int64_t& total, double& remainder, double increment) {
  remainder += increment;
  const double whole = std::floor(remainder);
  total += static_cast<std::int64_t>(whole);
  remainder -= whole;
}

using Next = std::optional<Clock::time_point>;

/// One period after `at`, or one period from now when the loop fell behind.
Clock::time_point after(Clock::time_point at, std::chrono::milliseconds period) {
  auto next = at + period;
  return next < Clock::now() ? Clock::now() + period : next;
}

/// A periodic timer loop: its timer, the generation it was started in, and its step.
struct Periodic {
  asio::steady_timer& timer;
  const std::uint64_t& generation;
  std::uint64_t started;
  std::weak_ptr<int> alive;
  std::function<Next(Clock::time_point)> step;
};

void arm(std::shared_ptr<Periodic> loop, Clock::time_point at) {
  loop->timer.expires_at(at);
  loop->timer.async_wait([loop, at](const boost::system::error_code& ec) mutable {
    if (ec || loop->alive.expired() || loop->generation != loop->started) return;
    if (auto next = loop->step(at)) arm(std::move(loop), *next);
  });
}

/// Runs `step(at)` on `timer` at `first` and then at each instant it returns (nullopt stops),
/// while the simulator lives (`alive`) and `generation` stays what it is now (a restart bumps it).
void every(asio::steady_timer& timer, const std::uint64_t& generation, std::weak_ptr<int> alive,
           Clock::time_point first, std::function<Next(Clock::time_point)> step) {
  arm(std::make_shared<Periodic>(
          Periodic{timer, generation, generation, std::move(alive), std::move(step)}),
      first);
}

}  // namespace

SimulatedIns::SimulatedIns(asio::any_io_executor executor, can::CanBus& bus,
                           const HousingMotion& motion, const InsPowerLine& power,
                           SimInsConfig config)
    : executor_(executor),
      bus_(bus),
      motion_(motion),
      power_(power),
      config_(std::move(config)),
      tick_timer_(executor),
      heartbeat_timer_(executor),
      stream_timer_(executor),
      raw_timer_(executor) {
  heartbeat_ms_ = config_.heartbeat_ms;
  period_ms_ = config_.period_ms;
  raw_period_ms_ = config_.raw_period_ms;
  latitude_ = to_micro_deg(config_.latitude_deg);
  for (std::size_t b = 0; b < kBlocks; ++b)
    pending_[b] = active_[b] = rig::ins::default_values(blocks()[b]);
  set_sensor_truth();  // the biases are drawn at each power-on
  update_truth();
}

SimulatedIns::~SimulatedIns() {
  stop();
}

void SimulatedIns::start() {
  if (started_) return;
  started_ = true;
  listener_ = bus_.add_listener([this](const can::Frame& f, can::TimePoint, can::Direction d) {
    if (d == can::Direction::rx) on_frame(f);
  });
  if (!bus_.is_open()) bus_.open([](Result<void>) {});
  asio::post(executor_, [this, alive = std::weak_ptr<int>(alive_)] {
    if (!alive.expired()) tick();
  });
}

void SimulatedIns::stop() {
  if (!started_) return;
  started_ = false;
  if (listener_) bus_.remove_listener(*listener_);
  listener_.reset();
  tick_timer_.cancel();
  power_off();
  powered_ = false;
  update_truth();
}

// ---- the node's life ----

void SimulatedIns::schedule_tick() {
  tick_timer_.expires_after(config_.tick);
  tick_timer_.async_wait(
      [this, alive = std::weak_ptr<int>(alive_)](const boost::system::error_code& ec) {
        if (ec || alive.expired() || !started_) return;
        tick();
      });
}

void SimulatedIns::tick() {
  if (!started_) return;
  const bool powered = power_.ins_powered();
  if (powered && !powered_) {
    powered_ = true;
    power_on();
  } else if (!powered && powered_) {
    powered_ = false;
    power_off();
  }
  const auto now = Clock::now();
  if (phase_ == Phase::booting && now >= boot_at_) boot();
  if (phase_ == Phase::running) {
    if (!aligned_) {
      if (motion_.housing_moving()) {
        align_start_ = now;
      } else if (now - align_start_ >= config_.align_time) {
        aligned_ = true;
        aligned_at_ = now;
        const Eigen::Matrix3d c_b_n =
            motion_.true_housing_attitude().toRotationMatrix() * true_c_box_b().transpose();
        heading_error_rad_ = ins_model::gyrocompass_heading_error(
            c_b_n, gyro_residual(c_b_n), accel_residual(c_b_n), from_micro_deg(latitude_),
            config_.heading_accel_term);
      }
    }
    const bool fault = sensor_fault_.load();
    if (fault != sensor_fault_seen_) {
      sensor_fault_seen_ = fault;
      send_emcy(fault ? emcy_sensor_fault : emcy_no_error);
    }
  }
  update_truth();
  schedule_tick();
}

void SimulatedIns::power_on() {
  ++power_on_count_;
  rng_.seed(config_.seed + power_on_count_);
  std::normal_distribution<double> unit(0.0, 1.0);
  for (int i = 0; i < 3; ++i)
    accel_bias_[i] = (config_.accel_bias_ug[i] + config_.accel_bias_repeatability_ug * unit(rng_)) *
                     ins_model::micro_g;
  for (int i = 0; i < 3; ++i)
    gyro_bias_[i] = (config_.gyro_bias_dph[i] + config_.gyro_bias_repeatability_dph * unit(rng_)) *
                    ins_model::deg_per_hour;
  set_sensor_truth();
  raw_rng_.seed((config_.seed + power_on_count_) ^ 0x5241574D5F494D55ull);  // "RAWM_IMU"
  phase_ = Phase::booting;
  boot_at_ = Clock::now() + config_.boot_delay;
}

void SimulatedIns::set_sensor_truth() {
  gyro_truth_ = {};
  gyro_truth_.bias = gyro_bias_;
  gyro_truth_.scale_factor = config_.gyro_scale_factor_ppm * 1e-6;
  gyro_truth_.scale_asymmetry = config_.gyro_scale_asymmetry_ppm * 1e-6;
  for (std::size_t t = 0; t < 6; ++t) {
    const auto [i, j] = rig::math::kMisalignmentTerms[t];
    gyro_truth_.misalignment(i, j) = config_.gyro_misalignment_urad[t] * 1e-6;
  }
  g_sensitivity_ =
      config_.gyro_g_sensitivity_dph_per_g * ins_model::deg_per_hour / rig::math::kStandardGravity;
  accel_truth_ = {};
  accel_truth_.bias = accel_bias_;
  accel_truth_.scale_factor = config_.accel_scale_factor_ppm * 1e-6;
  accel_truth_.misalignment(1, 0) = config_.accel_nonorthogonality_urad[0] * 1e-6;
  accel_truth_.misalignment(2, 0) = config_.accel_nonorthogonality_urad[1] * 1e-6;
  accel_truth_.misalignment(2, 1) = config_.accel_nonorthogonality_urad[2] * 1e-6;
}

void SimulatedIns::stop_streams() {
  ++heartbeat_generation_;
  ++stream_generation_;
  ++raw_generation_;
  heartbeat_timer_.cancel();
  stream_timer_.cancel();
  raw_timer_.cancel();
}

void SimulatedIns::power_off() {
  phase_ = Phase::off;
  stop_streams();
  for (std::size_t b = 0; b < kBlocks; ++b)
    pending_[b] = active_[b] = rig::ins::default_values(blocks()[b]);
  aligned_ = false;
  last_sample_.reset();
  nmt_ = NmtState::pre_operational;
}

void SimulatedIns::begin_reboot() {
  if (phase_ == Phase::off) return;
  phase_ = Phase::booting;
  boot_at_ = Clock::now() + config_.boot_delay;
  stop_streams();
  aligned_ = false;
}

void SimulatedIns::boot() {
  const NvMemory nv = load_nv();
  bool any_error = false;
  for (std::size_t b = 0; b < kBlocks; ++b) {
    const auto& block = blocks()[b];
    const bool good = nv.readable[b] && rig::ins::block_crc(nv.sets[b]) == nv.crcs[b] &&
                      !rig::ins::range_problem(block, nv.sets[b]);
    block_error_[b] = !good;
    active_[b] = good ? nv.sets[b] : rig::ins::default_values(block);
    pending_[b] = active_[b];
    any_error = any_error || !good;
  }
  latitude_ = nv.readable[0] ? nv.latitude : to_micro_deg(config_.latitude_deg);
  heartbeat_ms_ = config_.heartbeat_ms;
  period_ms_ = config_.period_ms;
  raw_period_ms_ = config_.raw_period_ms;
  nmt_ = NmtState::pre_operational;
  phase_ = Phase::running;
  counter_ = 0;
  aligned_ = false;
  align_start_ = Clock::now();
  last_sample_.reset();
  raw_ = {};
  raw_.boot = Clock::now();
  send(encode_boot_up(config_.node_id));
  for (std::size_t b = 0; b < kBlocks; ++b)
    if (block_error_[b]) send_emcy(blocks()[b].crc_emcy);
  (void)any_error;
  sensor_fault_seen_ = sensor_fault_.load();
  if (sensor_fault_seen_) send_emcy(emcy_sensor_fault);
  start_heartbeat();
  start_stream();
  start_raw_stream();
}

void SimulatedIns::reset_communication() {
  heartbeat_ms_ = config_.heartbeat_ms;
  period_ms_ = config_.period_ms;
  raw_period_ms_ = config_.raw_period_ms;
  nmt_ = NmtState::pre_operational;
  send(encode_boot_up(config_.node_id));
  start_heartbeat();
  start_stream();
  start_raw_stream();
}

void SimulatedIns::start_heartbeat() {
  ++heartbeat_generation_;
  heartbeat_timer_.cancel();
  if (heartbeat_ms_ == 0) return;
  const auto first = Clock::now() + std::chrono::milliseconds(heartbeat_ms_);
  every(heartbeat_timer_, heartbeat_generation_, alive_, first,
        [this](Clock::time_point at) -> Next {
          if (phase_ != Phase::running) return std::nullopt;
          send(encode_heartbeat(config_.node_id, nmt_));
          return after(at, std::chrono::milliseconds(heartbeat_ms_));
        });
}

void SimulatedIns::start_stream() {
  ++stream_generation_;
  stream_timer_.cancel();
  const auto first = Clock::now() + std::chrono::milliseconds(period_ms_);
  every(stream_timer_, stream_generation_, alive_, first, [this](Clock::time_point at) -> Next {
    if (phase_ != Phase::running) return std::nullopt;
    if (nmt_ == NmtState::operational && !stream_stopped_.load()) send_sample();
    return after(at, std::chrono::milliseconds(period_ms_));
  });
}

void SimulatedIns::start_raw_stream() {
  ++raw_generation_;
  raw_timer_.cancel();
  raw_.have_previous = false;
  if (raw_period_ms_ == 0) return;
  // Samples on a grid of whole periods since the boot, as an IMU's sample clock.
  const auto period = std::chrono::milliseconds(raw_period_ms_);
  const auto first = raw_.boot + ((Clock::now() - raw_.boot) / period + 1) * period;
  every(raw_timer_, raw_generation_, alive_, first, [this](Clock::time_point at) -> Next {
    if (phase_ != Phase::running || raw_period_ms_ == 0) return std::nullopt;
    if (nmt_ == NmtState::operational && !stream_stopped_.load())
      send_raw_sample(at);
    else
      raw_.have_previous = false;  // the totals hold still while nothing is sent
    // The sample clock keeps its grid; instants the simulation fell behind are skipped.
    const auto period = std::chrono::milliseconds(raw_period_ms_);
    auto next = at + period;
    while (next < Clock::now())
      next += period;
    return next;
  });
}

std::uint8_t SimulatedIns::status_bits(bool moving) const {
  std::uint8_t s = aligned_ ? rig::ins::status_bit::aligned : rig::ins::status_bit::aligning;
  if (block_applied(0)) s |= rig::ins::status_bit::compensation_active;
  if (moving) s |= rig::ins::status_bit::motion_detected;
  if (sensor_fault_.load()) s |= rig::ins::status_bit::sensor_fault;
  for (bool e : block_error_)
    if (e) s |= rig::ins::status_bit::stored_parameter_error;
  return s;
}

std::uint8_t SimulatedIns::raw_status_bits() const {
  std::uint8_t s = 0;
  for (std::size_t b = 1; b < kBlocks; ++b) {
    if (block_applied(b)) s |= kApplied[b];
    if (block_error_[b]) s |= kFailed[b];
  }
  if (sensor_fault_.load()) s |= rig::ins::raw_status_bit::sensor_fault;
  return s;
}

std::uint8_t SimulatedIns::error_register() const {
  bool error = sensor_fault_.load();
  for (bool e : block_error_)
    error = error || e;
  return error ? 0x01 : 0x00;
}

bool SimulatedIns::block_applied(std::size_t block) const {
  return active_[block].enabled && !block_error_[block];
}

rig::math::TriadErrors SimulatedIns::applied(std::size_t block) const {
  if (!block_applied(block)) return {};
  return rig::ins::triad_from_block(blocks()[block], active_[block]);
}

Eigen::Matrix3d SimulatedIns::true_c_box_b() const {
  return ins_model::c_box_b(config_.misalignment_deg);
}

Eigen::Vector3d SimulatedIns::accel_residual(const Eigen::Matrix3d& c_b_n) const {
  const Eigen::Vector3d f =
      c_b_n.transpose() * Eigen::Vector3d(0, 0, -rig::math::normal_gravity(config_.latitude_deg));
  return applied(2).compensate(accel_truth_.output(f)) - f;
}

Eigen::Vector3d SimulatedIns::gyro_residual(const Eigen::Matrix3d& c_b_n) const {
  const Eigen::Vector3d w = c_b_n.transpose() * rig::math::earth_rate_ned(config_.latitude_deg);
  const Eigen::Vector3d f =
      c_b_n.transpose() * Eigen::Vector3d(0, 0, -rig::math::normal_gravity(config_.latitude_deg));
  return applied(1).compensate(gyro_truth_.output(w) + g_sensitivity_ * f) - w;
}

void SimulatedIns::send_sample() {
  WireSample w;
  if (frozen_.load() && last_sample_) {
    w = *last_sample_;
    w.counter = counter_;
  } else {
    const bool moving = motion_.housing_moving();
    const Eigen::Matrix3d c_box_b = true_c_box_b();
    const Eigen::Matrix3d c_b_n =
        motion_.true_housing_attitude().normalized().toRotationMatrix() * c_box_b.transpose();
    last_accel_residual_ = accel_residual(c_b_n);
    last_gyro_residual_ = gyro_residual(c_b_n);
    Eigen::Vector3d phi = ins_model::level_error(c_b_n, last_accel_residual_);
    if (aligned_) {
      const double hours = std::chrono::duration<double>(Clock::now() - aligned_at_).count() / 3600;
      phi.z() =
          heading_error_rad_ + config_.heading_drift_dph * hours * 3.14159265358979323846 / 180;
    } else {
      phi.z() = ins_model::gyrocompass_heading_error(
          c_b_n, last_gyro_residual_, last_accel_residual_, from_micro_deg(latitude_),
          config_.heading_accel_term);
    }
    last_phi_ = phi;
    Eigen::Vector3d noisy = phi;
    constexpr double d2r = 3.14159265358979323846 / 180;
    std::normal_distribution<double> unit(0.0, 1.0);
    if (config_.level_noise_deg > 0) {
      noisy.x() += config_.level_noise_deg * d2r * unit(rng_);
      noisy.y() += config_.level_noise_deg * d2r * unit(rng_);
    }
    if (config_.heading_noise_deg > 0) noisy.z() += config_.heading_noise_deg * d2r * unit(rng_);
    Eigen::Matrix3d out = ins_model::apply_error(noisy, c_b_n);
    if (block_applied(0))
      out = out * ins_model::c_box_b({from_micro_deg(active_[0].values[0]),
                                      from_micro_deg(active_[0].values[1]),
                                      from_micro_deg(active_[0].values[2])});
    w = make_wire_sample(Eigen::Quaterniond(out), status_bits(moving), counter_);
  }
  last_sample_ = w;
  for (const auto& f : encode_sample(config_.node_id, w))
    send(f);
  ++counter_;
}

void SimulatedIns::send_raw_sample(Clock::time_point at) {
  // The sample's instant is `at`, a whole number of periods since the boot (whole microseconds,
  // what the set carries): the truth is taken back from the moment the table is read to it
  // along the housing's rate, so the increments integrate over exactly the intervals a receiver
  // computes from the time stamps.
  const auto since_boot = std::chrono::duration_cast<std::chrono::microseconds>(at - raw_.boot);
  const auto now = raw_.boot + since_boot;
  const double g = rig::math::normal_gravity(config_.latitude_deg);
  const Eigen::Matrix3d c_box_b = true_c_box_b();
  const HousingState state = motion_.true_housing_state();
  const Eigen::Vector3d rate_box = state.rate;
  const double late = std::chrono::duration<double>(state.time - now).count();
  const Eigen::Matrix3d c_box_n =
      state.attitude.normalized().toRotationMatrix() *
      rig::math::quaternion_from_rotation_vector(-rate_box * late).toRotationMatrix();
  const Eigen::Matrix3d c_b_n = c_box_n * c_box_b.transpose();
  const Eigen::Vector3d rate_b = c_box_b * rate_box;
  const Eigen::Vector3d earth_n = rig::math::earth_rate_ned(config_.latitude_deg);
  // The true specific force at the IMU: gravity, and the lever arm's acceleration on the table.
  const double dt =
      raw_.have_previous ? std::chrono::duration<double>(now - raw_.previous_time).count() : 0.0;
  const Eigen::Vector3d r = config_.lever_arm_m;
  const Eigen::Vector3d rate_dot =
      dt > 0 ? Eigen::Vector3d((rate_box - raw_.previous_rate_box) / dt) : Eigen::Vector3d::Zero();
  const Eigen::Vector3d lever_box = rate_dot.cross(r) + rate_box.cross(rate_box.cross(r));
  const Eigen::Vector3d force = c_b_n.transpose() * Eigen::Vector3d(0, 0, -g) + c_box_b * lever_box;
  if (raw_.have_previous && dt <= 0) return;  // the same microsecond: nothing to send
  if (raw_.have_previous) {
    // The true increments over the interval: the body's turn (from the two attitudes, or the
    // mean rate for a turn above 1 rad), the Earth rate, the specific force (trapezoids).
    const Eigen::Vector3d mean_rate = 0.5 * (raw_.previous_rate_b + rate_b);
    Eigen::Vector3d turn = mean_rate * dt;
    if (turn.norm() < 1.0)
      turn = rig::math::rotation_vector(
          rig::math::quaternion_from_dcm(raw_.previous_c_b_n.transpose() * c_b_n));
    const Eigen::Vector3d earth =
        0.5 * (raw_.previous_c_b_n.transpose() + c_b_n.transpose()) * earth_n * dt;
    const Eigen::Vector3d dv = 0.5 * (raw_.previous_force + force) * dt;
    std::normal_distribution<double> unit(0.0, 1.0);
    Eigen::Vector3d dtheta = gyro_truth_.output_increment(turn + earth, dt) + g_sensitivity_ * dv;
    Eigen::Vector3d dvel = accel_truth_.output_increment(dv, dt);
    const double arw = config_.gyro_arw_deg_rthr * 3.14159265358979323846 / 180 / 60;  // rad/rt(s)
    const double vrw = config_.accel_vrw_ug_rthz * 1e-6 * rig::math::kStandardGravity;
    if (arw > 0)
      for (int i = 0; i < 3; ++i)
        dtheta[i] += arw * std::sqrt(dt) * unit(raw_rng_);
    if (vrw > 0)
      for (int i = 0; i < 3; ++i)
        dvel[i] += vrw * std::sqrt(dt) * unit(raw_rng_);
    if (block_applied(1)) dtheta = applied(1).compensate_increment(dtheta, dt);
    if (block_applied(2)) dvel = applied(2).compensate_increment(dvel, dt);
    for (int i = 0; i < 3; ++i) {
      accumulate(raw_.angle[std::size_t(i)], raw_.angle_remainder[std::size_t(i)],
                 dtheta[i] / rig::ins::raw_angle_rad_per_count);
      accumulate(raw_.velocity[std::size_t(i)], raw_.velocity_remainder[std::size_t(i)],
                 dvel[i] / rig::ins::raw_velocity_mps_per_count);
    }
  }
  raw_.have_previous = true;
  raw_.previous_time = now;
  raw_.previous_c_b_n = c_b_n;
  raw_.previous_rate_b = rate_b;
  raw_.previous_rate_box = rate_box;
  raw_.previous_force = force;

  WireRawImu w;
  w.time_us = static_cast<std::uint32_t>(since_boot.count());
  w.counter = raw_.counter++;
  w.status = raw_status_bits();
  w.temperature = static_cast<std::int16_t>(
      std::lround(config_.temperature_c / rig::ins::raw_temperature_c_per_count));
  for (std::size_t i = 0; i < 3; ++i) {
    w.angle[i] = static_cast<std::uint32_t>(raw_.angle[i]);
    w.velocity[i] = static_cast<std::uint32_t>(raw_.velocity[i]);
  }
  for (const auto& f : encode_raw_imu(config_.node_id, w))
    send(f);
  ++raw_samples_;
}

void SimulatedIns::send(const can::Frame& frame) {
  if (bus_.is_open()) bus_.send(frame);
}

void SimulatedIns::send_emcy(std::uint16_t code) {
  send(encode_emcy(config_.node_id, code, error_register()));
}

// ---- frames in ----

void SimulatedIns::on_frame(const can::Frame& frame) {
  if (phase_ != Phase::running || frame.extended || frame.error || frame.remote) return;
  if (frame.id == nmt_id)
    on_nmt(frame);
  else if (frame.id == sdo_request_base + config_.node_id && nmt_ != NmtState::stopped)
    on_sdo(frame);
}

void SimulatedIns::on_nmt(const can::Frame& frame) {
  auto m = decode_nmt(frame);
  if (!m || (m->node != 0 && m->node != config_.node_id)) return;
  switch (m->command) {
    case rig::ins::NmtCommand::start:
      nmt_ = NmtState::operational;
      break;
    case rig::ins::NmtCommand::stop:
      nmt_ = NmtState::stopped;
      break;
    case rig::ins::NmtCommand::pre_operational:
      nmt_ = NmtState::pre_operational;
      break;
    case rig::ins::NmtCommand::reset_node:
      begin_reboot();
      break;
    case rig::ins::NmtCommand::reset_communication:
      reset_communication();
      break;
  }
  update_truth();
}

void SimulatedIns::on_sdo(const can::Frame& frame) {
  const std::uint8_t node = config_.node_id;
  auto req = decode_sdo_request(node, frame);
  if (!req) {
    if (auto abort = sdo_abort_for_bad_request(node, frame)) send(*abort);
    return;
  }
  if (req->kind == SdoRequest::Kind::abort) return;
  const std::uint16_t answer_index =
      wrong_index_.load() ? static_cast<std::uint16_t>(req->index + 1) : req->index;
  if (req->kind == SdoRequest::Kind::upload) {
    auto r = od_read(req->index, req->sub);
    if (auto* code = std::get_if<std::uint32_t>(&r)) {
      send(encode_sdo_abort(node, answer_index, req->sub, *code, SdoChannel::response));
      return;
    }
    const auto& v = std::get<OdValue>(r);
    send(encode_sdo_upload_response(node, answer_index, req->sub, v.value, v.size));
    return;
  }
  if (block_of(req->index) >= 0 &&
      req->index == blocks()[std::size_t(block_of(req->index))].pending_index &&
      reboot_at_next_upload_.exchange(false)) {
    begin_reboot();
    update_truth();
    return;
  }
  const std::uint32_t code = od_write(req->index, req->sub, req->value, req->size);
  if (code)
    send(encode_sdo_abort(node, answer_index, req->sub, code, SdoChannel::response));
  else
    send(encode_sdo_download_response(node, answer_index, req->sub));
  update_truth();
}

// ---- object dictionary ----

std::variant<SimulatedIns::OdValue, std::uint32_t> SimulatedIns::od_read(std::uint16_t index,
                                                                         std::uint8_t sub) const {
  auto meta = lookup(index, sub);
  if (auto* code = std::get_if<std::uint32_t>(&meta)) return *code;
  const std::uint8_t size = std::get<Meta>(meta).size;
  auto value = [&](std::uint32_t v) -> std::variant<OdValue, std::uint32_t> {
    return OdValue{v, size};
  };
  switch (index) {
    case 0x1000:
      return value(0);
    case 0x1001:
      return value(error_register());
    case 0x1010:
    case 0x1011:
      return value(1);
    case 0x1017:
      return value(heartbeat_ms_);
    case 0x1018: {
      const auto& id = config_.identity;
      const std::uint32_t v[] = {id.vendor_id, id.product_code, id.revision, id.serial};
      return value(v[sub - 1]);
    }
    case 0x1800:
      return value(period_ms_);
    case 0x1804:
      return value(raw_period_ms_);
    case 0x2200:
      return value(static_cast<std::uint32_t>(latitude_));
  }
  const int b = block_of(index);
  if (b < 0) return abort_code::no_such_object;
  const auto& block = blocks()[std::size_t(b)];
  if (index == block.pending_index && sub == block.crc_sub) {
    const NvMemory nv = load_nv();
    return value(nv.readable[std::size_t(b)] ? rig::ins::block_crc(nv.sets[std::size_t(b)]) : 0);
  }
  const auto& set =
      index == block.pending_index ? pending_[std::size_t(b)] : active_[std::size_t(b)];
  if (sub == block.enable_sub) return value(set.enabled ? 1 : 0);
  return value(static_cast<std::uint32_t>(set.values[sub - 1u]));
}

std::uint32_t SimulatedIns::od_write(std::uint16_t index, std::uint8_t sub, std::uint32_t value,
                                     std::uint8_t size) {
  auto meta = lookup(index, sub);
  if (auto* code = std::get_if<std::uint32_t>(&meta)) return *code;
  const Meta m = std::get<Meta>(meta);
  if (!m.writable) return abort_code::write_read_only;
  if (size != m.size) return abort_code::length_mismatch;
  const auto as_i32 = static_cast<std::int32_t>(value);
  switch (index) {
    case 0x1010:
      if (value != save_signature) return abort_code::cannot_store;
      return store();
    case 0x1011:
      if (value != load_signature) return abort_code::cannot_store;
      return restore_defaults();
    case 0x1017:
      heartbeat_ms_ = static_cast<std::uint16_t>(value);
      start_heartbeat();
      return 0;
    case 0x1800:
      if (value < 1 || value > 1000) return abort_code::value_out_of_range;
      period_ms_ = static_cast<std::uint16_t>(value);
      start_stream();
      return 0;
    case 0x1804:
      if (value > 1000) return abort_code::value_out_of_range;
      raw_period_ms_ = static_cast<std::uint16_t>(value);
      start_raw_stream();
      return 0;
    case 0x2200:
      if (as_i32 < -90'000'000 || as_i32 > 90'000'000) return abort_code::value_out_of_range;
      latitude_ = as_i32;
      return 0;
  }
  const int b = block_of(index);
  if (b < 0) return abort_code::no_such_object;
  const auto& block = blocks()[std::size_t(b)];
  auto& set = pending_[std::size_t(b)];
  if (sub == block.enable_sub) {
    if (value > 1) return abort_code::value_out_of_range;
    set.enabled = value == 1;
    return 0;
  }
  const auto& field = block.fields[sub - 1u];
  if (as_i32 < field.min || as_i32 > field.max) return abort_code::value_out_of_range;
  set.values[sub - 1u] = as_i32;
  return 0;
}

// ---- truth and faults ----

void SimulatedIns::update_truth() {
  std::lock_guard lock(truth_mutex_);
  truth_.misalignment_deg = config_.misalignment_deg;
  truth_.accel_bias_ug = accel_bias_ / ins_model::micro_g;
  truth_.gyro_bias_dph = gyro_bias_ / ins_model::deg_per_hour;
  truth_.power_on_count = power_on_count_;
  truth_.powered = powered_;
  truth_.booted = phase_ == Phase::running;
  truth_.aligned = aligned_;
  truth_.nmt_state = phase_ == Phase::running ? static_cast<std::uint8_t>(nmt_) : 0;
  truth_.attitude_error_deg = last_phi_ * 180.0 / 3.14159265358979323846;
  truth_.heading_error_at_alignment_deg = heading_error_rad_ * 180.0 / 3.14159265358979323846;
  truth_.stored_set_valid = true;
  for (std::size_t b = 0; b < kBlocks; ++b) {
    truth_.stored_block_valid[b] = !block_error_[b];
    truth_.stored_set_valid = truth_.stored_set_valid && !block_error_[b];
  }
  truth_.gyro = gyro_truth_;
  truth_.accel = accel_truth_;
  truth_.gyro_g_sensitivity = g_sensitivity_;
  truth_.gyro_arw_deg_rthr = config_.gyro_arw_deg_rthr;
  truth_.accel_vrw_ug_rthz = config_.accel_vrw_ug_rthz;
  truth_.gyro_calibration_applied = block_applied(1);
  truth_.accel_calibration_applied = block_applied(2);
  truth_.gyro_applied = applied(1);
  truth_.accel_applied = applied(2);
  truth_.accel_residual_ug = last_accel_residual_ / ins_model::micro_g;
  truth_.gyro_residual_dph = last_gyro_residual_ / ins_model::deg_per_hour;
  truth_.gravity_mps2 = rig::math::normal_gravity(config_.latitude_deg);
  truth_.latitude_deg = config_.latitude_deg;
  truth_.raw_period_ms = raw_period_ms_;
  truth_.raw_samples = raw_samples_;
}

SimInsTruth SimulatedIns::truth() const {
  std::lock_guard lock(truth_mutex_);
  return truth_;
}

void SimulatedIns::reboot() {
  asio::dispatch(executor_, [this, alive = std::weak_ptr<int>(alive_)] {
    if (alive.expired()) return;
    begin_reboot();
    update_truth();
  });
}

bool SimulatedIns::corrupt_stored_set(const std::string& key) {
  const auto* block = rig::ins::parameter_block(key);
  if (!block) return false;
  const std::size_t b = static_cast<std::size_t>(block - blocks().data());
  asio::dispatch(executor_, [this, b, alive = std::weak_ptr<int>(alive_)] {
    if (alive.expired()) return;
    NvMemory nv = load_nv();
    nv.sets[b].values[0] ^= 1;
    nv.readable[b] = true;
    save_nv(nv);
  });
  return true;
}

void SimulatedIns::clear_faults() {
  stream_stopped_ = false;
  fail_next_store_ = false;
  reboot_at_next_upload_ = false;
  frozen_ = false;
  wrong_index_ = false;
  sensor_fault_ = false;
}

SimInsFaults SimulatedIns::faults() const {
  return {stream_stopped_.load(), fail_next_store_.load(), reboot_at_next_upload_.load(),
          frozen_.load(),         wrong_index_.load(),     sensor_fault_.load()};
}

}  // namespace rig::sim
