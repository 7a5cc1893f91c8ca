#pragma once
// The seam between the procedure engine and the rig: every physical action a procedure step can
// take, as blocking calls with deadlines. The daemon implements it (`rig::daemon::DaemonRigOps`)
// on top of the safety supervisor, the devices and the session; the engine never touches a
// driver. Every call returns within its timeout, or early with `Errc::aborted` when the run is
// aborted (operator abort, SIGTERM) or with the supervisor's reason when it stopped the table.
//
// Threading: the engine runs a procedure on its own thread and calls these from there; the
// implementation forwards to the daemon's event loop and Modbus workers and waits.
//
// Worked example (what the engine does for `move` + `settle` + `capture`):
//
//   auto moved = ops.move_pose({.roll_deg = 180, .pitch_deg = 0, .heading_deg = 0}, {});
//   if (!moved) return step_failed(moved.error());
//   auto settled = ops.settle({.spread_deg = 0.005, .window = 2s, .timeout = 60s});
//   auto capture = ops.capture({.name = "roll180", .duration = 10s});
//   // capture->mean is C_out^N averaged on SO(3); capture->pose is the housing pose C_box^N
//   // the table kinematics give for the axes during the capture.
#include <Eigen/Geometry>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "drivers/ins/ins_types.hpp"
#include "drivers/table/axes.hpp"
#include "rig/base/result.hpp"
#include "rig/math/attitude.hpp"
#include "rig/math/table_kinematics.hpp"

namespace rig::procedure {

using Seconds = std::chrono::duration<double>;

struct MoveOptions {
  std::optional<double> speed_dps;   ///< default: the rig config's move speed
  std::optional<double> accel_dps2;  ///< default: the rig config's move acceleration
  Seconds timeout{120};              ///< until every axis is in position
};

enum class InsCondition { booted, operational, aligned };

struct SettleOptions {
  double spread_deg = 0.005;  ///< max angular deviation from the window's mean
  Seconds window{2};          ///< the INS must stay within spread for this long
  Seconds timeout{60};
  Seconds stale_after{0.5};   ///< no sample for this long (or a lost INS) fails the settle
  Seconds frozen_after{0.5};  ///< identical attitude values for this long fail it (0 = off)
};

struct SettleResult {
  Seconds took{0};
  double spread_deg = 0;
  /// The SO(3) mean of C_out^N over the window that settled (unset when not known): where the
  /// INS is now, for a station on a manual fixture to check that the housing was turned.
  std::optional<Eigen::Quaterniond> mean;
};

/// A capture while one table axis turns at a constant rate: the rate-transfer test's run
/// (docs/methods.md §8). Through the supervisor (the one path to motion) the axis spins up at
/// `accel_dps2` (unset: the rig's move acceleration), the run waits until the table reports the
/// rate (state rate, within 0.1 %), then `settle` longer, and averages the raw IMU stream over
/// exactly `revolutions` * 360 / |rate_dps| seconds (whole revolutions: the Earth rate and
/// gravity across the axis cancel); then the axis brakes and holds. Only a continuous axis may
/// turn (the validator refuses a limited one, the supervisor too), within its rate limit.
///   capture: {name: z_p30, imu: true, rotate: {axis: outer, rate_dps: 30, revolutions: 2}}
struct CaptureRotation {
  table::Axis axis = table::Axis::outer;
  double rate_dps = 0;  ///< signed: right-handed about the axis' positive direction
  int revolutions = 1;
  std::optional<double> accel_dps2;
  Seconds settle{1};
  /// The averaging window: revolutions * 360 / |rate_dps|.
  Seconds window() const {
    return Seconds(rate_dps != 0 ? revolutions * 360.0 / std::abs(rate_dps) : 0.0);
  }
};

/// A capture lasts `duration`; with `until_sigma_deg` it ends as soon as the standard error of
/// its mean (batch means, rig/math/batch_means.hpp) is at most that on every axis, but not
/// before `min_duration`, and `duration` is then the longest it may take (max_s: it ends there
/// with the sigma it reached, and the engine fails the step).
struct CaptureOptions {
  std::string name;  ///< unique within the run; names the capture file in the session
  Seconds duration{10};
  std::optional<double> until_sigma_deg{};  ///< end once the mean is this precise (1 sigma)
  Seconds min_duration{0};                  ///< with until_sigma_deg: never end before this
  double max_lost_fraction = 0.01;  ///< samples lost (counter gaps, dropped) beyond this fails
  Seconds stale_after{0.5};         ///< no sample for this long fails the capture
  Seconds frozen_after{0.5};        ///< identical attitude values for this long fail it (0 = off)
  bool require_aligned = true;
  /// Also average the raw IMU stream (docs/icd.md §B) over the window: the daemon switches the
  /// stream on (0x1804/5 = 5 ms) if it is not already flowing, and the capture fails when it
  /// stays silent for stale_after or loses more than max_lost_fraction of its samples.
  bool imu = false;
  /// Set: the capture is a run at a constant rate (CaptureRotation); `duration` is its window.
  std::optional<CaptureRotation> rotate{};
};

/// The raw IMU stream averaged over a capture (rig/math/imu_window.hpp): the mean of the
/// sensors' outputs in sensor axes, SI units, from the running totals of the INS's own samples.
struct ImuCaptureResult {
  Eigen::Vector3d angular_rate = Eigen::Vector3d::Zero();    ///< mean, rad/s
  Eigen::Vector3d specific_force = Eigen::Vector3d::Zero();  ///< mean, m/s^2
  /// Standard deviation of the per-sample rates and forces (one sample's noise).
  Eigen::Vector3d angular_rate_std = Eigen::Vector3d::Zero();
  Eigen::Vector3d specific_force_std = Eigen::Vector3d::Zero();
  /// Standard errors of the means (batch means); what an estimator weighs them by.
  Eigen::Vector3d angular_rate_sigma = Eigen::Vector3d::Zero();
  Eigen::Vector3d specific_force_sigma = Eigen::Vector3d::Zero();
  std::size_t samples = 0;   ///< intervals averaged (sample to sample increments)
  std::size_t lost = 0;      ///< raw samples lost meanwhile (counter gaps, dropped)
  double duration_s = 0;     ///< the INS's time the increments cover
  double temperature_c = 0;  ///< mean of the samples' temperatures
  /// Every sample had the INS's gyro / accelerometer calibration applied (status bits 0 and 1).
  bool gyro_calibrated = false, accel_calibrated = false;
};

struct CaptureResult {
  std::string name;
  Eigen::Quaterniond mean;           ///< SO(3) mean of C_out^N
  double spread_deg = 0;             ///< max angular deviation from the mean
  Eigen::Vector3d std_deg{0, 0, 0};  ///< per-axis std deviation
  /// Standard error of the mean per axis (roll, pitch, yaw body axes; batch means); unset when
  /// the capture had too few samples (16) to estimate it.
  std::optional<Eigen::Vector3d> mean_sigma_deg;
  std::size_t samples = 0;
  std::size_t lost = 0;
  bool compensated = false;  ///< every sample had compensation active
  /// Table axes (reported) during the capture; unset on a rig without a table (table: none).
  std::optional<math::AxisAngles> axes;
  /// Housing pose C_box^N: from the nominal kinematics, the fixture's pose on a fixture
  /// (the engine sets it), identity on a rig without a table outside a fixture (unknown).
  Eigen::Matrix3d pose;
  std::chrono::system_clock::time_point started, finished;
  /// Times of the first and last sample averaged (what `rigctl replay` selects from can.log);
  /// unset (epoch) when not known.
  std::chrono::system_clock::time_point first_sample{}, last_sample{};
  /// Which alignment of the INS every sample came from: the daemon counts them (a new one each
  /// time aligned samples start again after unaligned ones, a power cycle or a gap); 0 = not
  /// known (sessions recorded before it was kept). Two captures with the same nonzero id saw
  /// one attitude error of the INS (method 4 relies on it).
  std::uint64_t alignment = 0;
  /// The manual fixture the housing stood on ("" = the table): the engine sets it for a
  /// station's capture on a fixture, and the methods then take the fixture's terms, not the
  /// table's (RunOptions::fixtures).
  std::string fixture;
  /// With CaptureOptions::imu: the raw IMU means over the same window.
  std::optional<ImuCaptureResult> imu;
  /// A capture at a constant rate: the rotation it was taken at (`axes` are the angles where
  /// the window opened; the turning axis' own angle says nothing).
  std::optional<CaptureRotation> rotation{};
};

/// What a `prompt` step asks the operator (procedure.hpp PromptStep, with where it is).
struct PromptRequest {
  std::string step;          ///< "main/3", where the prompt is in the run
  std::string name;          ///< the step's name ("turn-180", or "prompt")
  std::string text;          ///< what to do
  std::string picture;       ///< the picture's name as the procedure gives it ("" = none)
  std::string picture_path;  ///< its canonical file beside the procedure
  Seconds timeout{600};
  /// A station on a manual fixture's prompt: the fixture and the housing's pose asked for on it
  /// ("" and unset for a plain prompt), what a front end or a scripted operator acts on.
  std::string fixture;
  std::optional<math::Euler> pose;
};

/// How the operator answered a prompt. `by` is the client as the control API knows it
/// ("uid 1000 pid 4242", or the token's name), `via` the listener ("unix", "web").
struct PromptAnswer {
  std::string prompt_id;
  bool confirmed = false;  ///< false: the operator aborted the run
  std::string note;
  std::string by, via;
  std::chrono::system_clock::time_point opened{}, answered{};
};

/// Progress for `rigctl watch` and the control API's progress stream.
struct Progress {
  std::string step;     ///< "main/3 capture roll180"
  double fraction = 0;  ///< 0..1 within the step, when known
  std::string message;
};

class RigOps {
 public:
  virtual ~RigOps() = default;

  /// The table geometry (survey) and soft limits the rig runs with: used by the validator
  /// before anything moves, and by the engine for poses.
  virtual const math::TableGeometry& table_geometry() const = 0;

  virtual Result<void> set_ins_power(bool on) = 0;
  /// Switches the table's drives on or off (a `drives` step). Moves never do it themselves.
  virtual Result<void> set_drives(bool on) = 0;
  virtual Result<void> wait_ins(InsCondition condition, Seconds timeout) = 0;
  /// Moves the housing to a pose (through the table kinematics) and waits until in position.
  virtual Result<void> move_pose(const math::Euler& pose, const MoveOptions& options) = 0;
  virtual Result<void> move_axes(const math::AxisAngles& axes, const MoveOptions& options) = 0;
  virtual Result<SettleResult> settle(const SettleOptions& options) = 0;
  virtual Result<CaptureResult> capture(const CaptureOptions& options) = 0;
  /// Shows the prompt to the operator and waits for the answer, at most `request.timeout`: the
  /// answer (confirmed or not), or Errc::timeout "prompt 'turn-180' at main/3 was not answered
  /// within 600 s", or Errc::aborted when the run was aborted or stopped meanwhile. The table
  /// holds where it is; the supervisor keeps watching it.
  ///   auto a = ops.prompt({.step = "main/3", .name = "turn-180", .text = "Turn it 180 deg"});
  ///   if (a && !a->confirmed) return abort_run("the operator aborted at " + a->prompt_id);
  virtual Result<PromptAnswer> prompt(const PromptRequest& request) = 0;
  /// Controlled stop of the table, then hold. Used by teardown; safe to call at any time.
  virtual Result<void> stop_table() = 0;

  virtual Result<ins::Identity> ins_identity() = 0;
  virtual Result<ins::ParameterSet> read_pending() = 0;
  virtual Result<ins::ParameterSet> read_active() = 0;
  virtual Result<std::uint32_t> read_stored_crc() = 0;
  virtual Result<void> write_misalignment(const ins::ParameterSet& set) = 0;
  /// A declared parameter block (ins_types.hpp parameter_blocks()): its pending (active =
  /// false) or active set, a write of its pending set (range-checked by the driver first), and
  /// its stored CRC. Only upload_parameter_set writes.
  virtual Result<ins::BlockValues> read_block(const ins::ParameterBlock& block, bool active) = 0;
  virtual Result<void> write_block(const ins::ParameterBlock& block,
                                   const ins::BlockValues& values) = 0;
  virtual Result<std::uint32_t> read_block_crc(const ins::ParameterBlock& block) = 0;
  virtual Result<void> store_parameters() = 0;
  /// Power off, wait `off_time`, power on, wait for boot-up.
  virtual Result<void> power_cycle(Seconds off_time, Seconds boot_timeout) = 0;

  /// True once the run was asked to abort; long steps check it.
  virtual bool abort_requested() const = 0;
  virtual void report_progress(const Progress& progress) = 0;

  /// While one of these lives, an abort does not cut calls short (they still end within their
  /// deadlines): the upload holds one from its first write to its last read, so that an
  /// operator abort or SIGTERM never leaves the INS's memory in a state the record does not
  /// describe.
  ///   { RigOps::Uninterruptible whole(ops); ops.write_misalignment(set); ops.store_parameters(); }
  class Uninterruptible {
   public:
    explicit Uninterruptible(RigOps& ops) : ops_(ops) { ++ops_.uninterruptible_; }
    ~Uninterruptible() { --ops_.uninterruptible_; }
    Uninterruptible(const Uninterruptible&) = delete;
    Uninterruptible& operator=(const Uninterruptible&) = delete;

   private:
    RigOps& ops_;
  };
  bool interruptible() const { return uninterruptible_ == 0; }

 private:
  int uninterruptible_ = 0;  ///< touched only by the thread that calls the operations
};

}  // namespace rig::procedure
