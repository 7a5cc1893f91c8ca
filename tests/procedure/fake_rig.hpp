#pragma once
// A RigOps that models a rig from the math: the table puts the housing at
// housing_attitude(geometry, axes), the INS's sensor frame is off by a configured true
// misalignment m (C_b^N = C_box^N * C_box^b^T, C_box^b = dcm(m)), and when the INS's active set
// is enabled it reports compensate(C_b^N, active). Parameters live in pending / stored / active
// like the real INS: a store copies pending to NV memory, a power cycle loads NV into active.
// Knobs inject the failures the engine must handle. Its clock advances as the plan's model
// (plan.hpp) says a rig's would: each move by the trapezoid of its slowest axis plus
// in_position_s, each settle by its window, each capture by its length (boots and alignments
// take no time); each power on and power cycle starts a new alignment of the INS. Its captures
// therefore carry the times and alignments a run's would.
#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "drivers/ins/calibration_blocks.hpp"
#include "rig/math/compensation.hpp"
#include "rig/math/imu_model.hpp"
#include "rig/math/table_kinematics.hpp"
#include "rig/procedure/plan.hpp"
#include "rig/procedure/rig_ops.hpp"

namespace rig::procedure::testing {

class FakeRig : public RigOps {
 public:
  math::TableGeometry geometry{};
  math::Euler true_misalignment{0.12, -0.05, 0.2};
  math::AxisAngles axes{};
  bool powered = false;
  bool drives = false;
  ins::ParameterSet pending{}, stored{}, active{};
  std::uint32_t stored_crc = ins::expected_crc({});
  std::chrono::system_clock::time_point clock = std::chrono::system_clock::now();
  double move_speed_dps = 60, move_accel_dps2 = 60, in_position_s = 0.1;
  std::uint64_t alignment = 0;  ///< the INS's current one (0 before its first power on)
  /// The sensors' true errors (SI, sensor axes) and the calibration blocks ("gyro", "accel")
  /// pending / stored / active like the misalignment set; an enabled active block compensates
  /// the raw means of a capture with imu (noise-free, the standard errors of a 40 s dwell).
  math::TriadErrors true_gyro, true_accel;
  std::map<std::string, ins::BlockValues> pending_blocks = neutral_blocks(),
                                          stored_blocks = neutral_blocks(),
                                          active_blocks = neutral_blocks();
  bool corrupt_block_crc = false;  ///< every stored block's CRC does not match
  static std::map<std::string, ins::BlockValues> neutral_blocks() {
    return {{"gyro", ins::default_values(*ins::parameter_block("gyro"))},
            {"accel", ins::default_values(*ins::parameter_block("accel"))}};
  }

  // Knobs.
  double corrupt_read_back_deg = 0;   ///< added to pending roll when read back
  double corrupt_active_deg = 0;      ///< added to active roll after a power cycle
  bool corrupt_crc = false;           ///< the stored CRC does not match
  bool fail_store = false;            ///< store answers an SDO abort
  int fail_read = 0;                  ///< this INS parameter read (1, 2, ...; 0: none) times out
  Errc fail_read_as = Errc::timeout;  ///< what the failing read answers
  std::string abort_on_capture;       ///< this capture returns Errc::aborted
  bool abort_flag = false;
  /// Extra sensor rotation (Euler of a right-multiplied DCM) in the named capture only: an INS
  /// reading that disagrees with the others.
  std::map<std::string, math::Euler> capture_offset;
  /// The INS's sample noise (1 sigma per axis) at 100 Hz, and how much its correlation inflates
  /// the standard error of the mean over sigma / sqrt(n) (variance factor): an until-sigma
  /// capture lasts until std * sqrt(factor / n) <= until_sigma_deg, within [min_s, max_s]
  /// (the clock is not waited for: `finished` is `started` + that time).
  Eigen::Vector3d capture_std_deg{0.001, 0.001, 0.002};
  double correlation_factor = 4;

  // What happened.
  std::vector<std::string> calls;
  /// For each write, store and power cycle: whether an abort could have cut it short then.
  std::vector<bool> interruptible_at;
  int stop_table_calls = 0;
  int writes = 0, stores = 0;
  int reads = 0;  ///< INS parameter reads: pending, active, stored CRC, blocks and their CRCs

  const math::TableGeometry& table_geometry() const override { return geometry; }

  void advance(double seconds) {
    clock += std::chrono::duration_cast<std::chrono::system_clock::duration>(Seconds(seconds));
  }
  void move_to(const math::AxisAngles& to, const MoveOptions& o) {
    const double speed = o.speed_dps.value_or(move_speed_dps);
    const double accel = o.accel_dps2.value_or(move_accel_dps2);
    double slowest = 0;
    for (auto [from_deg, to_deg] : {std::pair{axes.inner_deg, to.inner_deg},
                                    {axes.middle_deg, to.middle_deg},
                                    {axes.outer_deg, to.outer_deg}})
      slowest =
          std::max(slowest, move_time_s(axis_travel_deg(from_deg, to_deg, true), speed, accel));
    advance(slowest + in_position_s);
    axes = to;
  }

  Result<void> set_ins_power(bool on) override {
    calls.push_back(on ? "power on" : "power off");
    if (on && !powered) active = stored, active_blocks = stored_blocks, ++alignment;
    powered = on;
    return ok();
  }
  Result<void> wait_ins(InsCondition, Seconds) override {
    calls.push_back("wait_ins");
    if (!powered) return Error(Errc::timeout, "the INS did not boot: it has no power");
    return ok();
  }
  Result<void> set_drives(bool on) override {
    calls.push_back(on ? "drives on" : "drives off");
    drives = on;
    return ok();
  }
  Result<void> move_pose(const math::Euler& pose, const MoveOptions& o) override {
    calls.push_back("move_pose");
    if (!drives) return Error(Errc::unsafe, "drives disabled");
    auto a = math::axes_for_housing_attitude(geometry, math::dcm_from_euler(pose));
    if (!a) return a.error();
    move_to(*a, o);
    return ok();
  }
  Result<void> move_axes(const math::AxisAngles& a, const MoveOptions& o) override {
    calls.push_back("move_axes");
    if (!drives) return Error(Errc::unsafe, "drives disabled");
    move_to(a, o);
    return ok();
  }
  /// The housing's attitude C_box^N while the operator has it on a manual fixture (unset: where
  /// the table holds it), and what the operator's hands do at a prompt before the answer.
  std::optional<Eigen::Matrix3d> fixture_attitude;
  std::function<void(const PromptRequest&)> hands;
  Eigen::Matrix3d housing() const {
    return fixture_attitude ? *fixture_attitude : math::housing_attitude(geometry, axes);
  }
  /// The INS's raw attitude C_b^N now.
  Eigen::Matrix3d sensor_attitude() const {
    return housing() * math::dcm_from_euler(true_misalignment).transpose();
  }
  Result<SettleResult> settle(const SettleOptions& o) override {
    calls.push_back("settle");
    advance(o.window.count());
    return SettleResult{o.window, 0.001, math::quaternion_from_dcm(sensor_attitude())};
  }
  /// The operator: confirms every prompt (after `operator_s` of the clock) unless
  /// `prompt_answers` says otherwise for the prompt's step name ("abort", or "timeout").
  std::map<std::string, std::string> prompt_answers;
  double operator_s = 30;
  std::vector<PromptRequest> prompts_shown;
  Result<PromptAnswer> prompt(const PromptRequest& r) override {
    calls.push_back("prompt " + r.name);
    prompts_shown.push_back(r);
    const auto opened = clock;
    const auto how = prompt_answers.count(r.name) ? prompt_answers.at(r.name) : "confirm";
    if (how == "timeout") {
      advance(r.timeout.count());
      return Error(Errc::timeout, "prompt '" + r.name + "' at " + r.step +
                                      " was not answered within " +
                                      std::to_string(int(r.timeout.count())) + " s");
    }
    if (hands) hands(r);
    advance(operator_s);
    return PromptAnswer{.prompt_id = "p" + std::to_string(prompts_shown.size()),
                        .confirmed = how == "confirm",
                        .note = "by the test",
                        .by = "uid 1000",
                        .via = "unix",
                        .opened = opened,
                        .answered = clock};
  }
  Result<CaptureResult> capture(const CaptureOptions& o) override {
    calls.push_back("capture " + o.name);
    if (o.name == abort_on_capture) {
      abort_flag = true;
      return Error(Errc::aborted, "aborted by the operator (procedure.abort)");
    }
    if (!powered) return Error(Errc::timeout, "no INS samples: the INS has no power");
    const Eigen::Matrix3d c_box_n = housing();
    const Eigen::Matrix3d c_b_n = sensor_attitude();
    Eigen::Matrix3d out = c_b_n;
    if (auto o2 = capture_offset.find(o.name); o2 != capture_offset.end())
      out = out * math::dcm_from_euler(o2->second);
    if (active.enabled)
      out = math::compensate(c_b_n, {active.roll_deg, active.pitch_deg, active.yaw_deg});
    CaptureResult c;
    c.name = o.name;
    c.mean = math::quaternion_from_dcm(out);
    c.spread_deg = 0.002;
    c.std_deg = capture_std_deg;
    double seconds = o.duration.count();
    if (o.until_sigma_deg) {
      const double needed =
          correlation_factor * std::pow(capture_std_deg.maxCoeff() / *o.until_sigma_deg, 2);
      seconds = std::clamp(std::ceil(needed) / 100, o.min_duration.count(), o.duration.count());
    }
    c.samples = static_cast<std::size_t>(std::llround(seconds * 100));
    if (c.samples >= 16)
      c.mean_sigma_deg = capture_std_deg * std::sqrt(correlation_factor / double(c.samples));
    c.compensated = active.enabled;
    c.axes = axes;
    c.pose = c_box_n;
    c.started = clock;
    advance(seconds);
    c.finished = clock;
    c.alignment = alignment;
    c.first_sample = c.started;
    c.last_sample = c.finished;
    if (o.imu) {
      // The sensors' outputs in the sensor frame, compensated by the active blocks if enabled.
      const math::SensorSpec spec{};
      const Eigen::Vector3d f_b =
          c_b_n.transpose() * Eigen::Vector3d(0, 0, -math::normal_gravity(spec.latitude_deg));
      Eigen::Vector3d w_n = math::earth_rate_ned(spec.latitude_deg);
      if (o.rotate)  // a run at a rate about the axis, over whole revolutions
        w_n += o.rotate->rate_dps * (3.14159265358979 / 180) *
               math::rotation_axis({}, axes, static_cast<int>(o.rotate->axis)).n;
      const Eigen::Vector3d w_b = c_b_n.transpose() * w_n;
      ImuCaptureResult m;
      m.specific_force = true_accel.output(f_b);
      m.angular_rate = true_gyro.output(w_b);
      const auto& ab = active_blocks.at("accel");
      const auto& gb = active_blocks.at("gyro");
      if (ab.enabled)
        m.specific_force =
            ins::triad_from_block(*ins::parameter_block("accel"), ab).compensate(m.specific_force);
      if (gb.enabled)
        m.angular_rate =
            ins::triad_from_block(*ins::parameter_block("gyro"), gb).compensate(m.angular_rate);
      m.specific_force_sigma.setConstant(50e-6 * math::kStandardGravity / std::sqrt(40.0));
      m.angular_rate_sigma.setConstant(0.002 * (3.14159265358979 / 180) / 60 / std::sqrt(40.0));
      m.samples = static_cast<std::size_t>(seconds * 200);
      m.duration_s = seconds;
      m.gyro_calibrated = gb.enabled;
      m.accel_calibrated = ab.enabled;
      c.imu = m;
    }
    return c;
  }
  Result<void> stop_table() override {
    calls.push_back("stop_table");
    ++stop_table_calls;
    return ok();
  }
  Result<ins::Identity> ins_identity() override {
    if (!powered) return Error(Errc::timeout, "INS has no power");
    return ins::Identity{0x1234, 0x42, 3, 987654};
  }
  Result<ins::ParameterSet> read_pending() override {
    RIG_TRY(count_read());
    auto p = pending;
    p.roll_deg += corrupt_read_back_deg;
    return p;
  }
  Result<ins::ParameterSet> read_active() override {
    RIG_TRY(count_read());
    return active;
  }
  Result<std::uint32_t> read_stored_crc() override {
    RIG_TRY(count_read());
    return stored_crc;
  }
  Result<void> write_misalignment(const ins::ParameterSet& set) override {
    calls.push_back("write");
    interruptible_at.push_back(interruptible());
    ++writes;
    pending = set;
    return ok();
  }
  Result<void> store_parameters() override {
    calls.push_back("store");
    interruptible_at.push_back(interruptible());
    if (fail_store) return Error(Errc::rejected, "SDO abort 0x08000020: data cannot be stored");
    ++stores;
    stored = pending;
    stored_crc = ins::expected_crc(stored) ^ (corrupt_crc ? 1u : 0u);
    stored_blocks = pending_blocks;
    return ok();
  }
  Result<ins::BlockValues> read_block(const ins::ParameterBlock& block, bool active_set) override {
    RIG_TRY(count_read());
    return (active_set ? active_blocks : pending_blocks).at(block.key);
  }
  Result<void> write_block(const ins::ParameterBlock& block,
                           const ins::BlockValues& values) override {
    calls.push_back("write " + block.key);
    interruptible_at.push_back(interruptible());
    if (auto problem = ins::range_problem(block, values))
      return Error(Errc::out_of_range, *problem);
    ++writes;
    pending_blocks[block.key] = values;
    return ok();
  }
  Result<std::uint32_t> read_block_crc(const ins::ParameterBlock& block) override {
    RIG_TRY(count_read());
    return ins::block_crc(stored_blocks.at(block.key)) ^ (corrupt_block_crc ? 1u : 0u);
  }
  Result<void> power_cycle(Seconds, Seconds) override {
    calls.push_back("power_cycle");
    interruptible_at.push_back(interruptible());
    active = stored;
    active.roll_deg += corrupt_active_deg;
    pending = stored;
    active_blocks = pending_blocks = stored_blocks;
    powered = true;
    ++alignment;
    return ok();
  }
  bool abort_requested() const override { return abort_flag; }
  void report_progress(const Progress&) override {}

 private:
  Result<void> count_read() {
    if (++reads == fail_read) return Error(fail_read_as, "SDO timeout after 500 ms");
    return ok();
  }
};

}  // namespace rig::procedure::testing
