#pragma once
// The system calibration of the INS's inertial sensors on the rate table (docs/methods.md §8):
// the multi-position test (IEEE Std 1293's multi-position method for the accelerometers, with the
// gyro bias from Earth rate), the rate-transfer test (IEEE Std 952's rate tests for the gyros),
// their combination into one calibration, and predictions of their uncertainty from a design.
// Model, units and sign conventions: imu_model.hpp. Results, budgets and the least squares:
// imu_fit.hpp. No I/O: the means come from the raw IMU stream (imu_window.hpp).
//
// Multi-position (estimate_multiposition). Per static position k, with the housing pose
// C_k = C_box^N from the table's kinematics and the base tilt tau = (tau_N, tau_E, 0) as in
// multipose.hpp (true pose exp([tau x]) C_k):
//     accelerometers:  f_k = b_a + K_a^box C_k^T exp([tau x])^T (0, 0, -g)
//     gyros:           w_k = b_g + K_g^box C_k^T exp([tau x])^T earth_rate_ned(lat)
// K_a^box (nine entries, free) is the accelerometer matrix against the housing; it is split
// exactly as K_a^box = L C_box^b, L lower triangular (L = I + diag(s) + N with N's yx, zx, zy:
// the accelerometers' scale factor and non-orthogonality, imu_model.hpp) and C_box^b a rotation
// (the housing misalignment as the accelerometers see it, canonical Euler321, like methods.md
// §2). Unknowns: b_a (3), K_a^box (9), tau (2, optional), b_g (3). The gyro matrix K_g^box is
// taken as known (from a rate test, default I): Earth rate (15 deg/h) is too small to measure
// it (a 20-position, 30 min test would give it to about 400 ppm); gyro g-sensitivity is not
// estimated either, and cancels out of b_g in a design of opposite positions (sum of C_k^T g = 0),
// as K_g^box's error does. Observations: 3 + 3 per position, weighted by their standard errors.
// The table's pose error P (ImuTestSpec::table_position_sigma_deg) enters in one of two ways:
//   - positions with their axis angles (StaticPosition::axes, the angles the table reported):
//     C_k = housing_attitude(table + g, axes_k) (table_kinematics.hpp), and the fit estimates the
//     table's geometry terms g = the middle axis' encoder zero, the inner-middle and the
//     middle-outer non-orthogonality, each with the prior 0 +- P (what P is made of, besides the
//     base tilt, estimated freely, and the mount, which rides with the housing). These are
//     systematic: the middle axis' zero tilts every level pose alike, which looks like an x
//     accelerometer bias to positions that do not know it (budget line "table geometry"). With
//     P = 0 the table is taken as perfect: the terms stay 0.
//   - positions with their pose only (c_box_n): P as an independent error of each position,
//     rotating gravity by P about the two axes across it ("table position").
// Gauss-Newton from K = I, b = 0, tau = 0, g = 0 (the model is bilinear in K and the rotations;
// 3-4 iterations).
//
// Rate transfer (estimate_rate_transfer). Per run r, the table turns at rate w_r (signed, about
// the unit axis u_r, fixed in the housing) for a whole number of revolutions; the mean gyro
// output over them is
//     w_r = b_g(o) + x_r + diag(s) x_r + a .* |x_r| + N x_r,     x_r = (w_r + e_r) u_r
// with e_r = earth_rate_ned(lat) . u_r^N, the Earth rate along the axis: over whole revolutions
// the Earth rate across the axis, and the gravity across it (and so the table's tilt and a
// g-sensitivity), turn once per revolution in the housing axes and average to zero. b_g(o) is one
// bias per orientation o (a g-sensitivity gives each orientation its own). Unknowns: K_g^box
// (nine entries: s and N against the housing), a (3, optional), b_g(o) (3 per orientation).
// Each housing axis must be turned about, in both directions, at two rates or more (to tell a
// from b_g); runs that are not whole revolutions (|w| T / 360 off an integer by more than
// `revolution_tolerance`) are refused.
//
// The rotation axis u_r: the nominal one (axis_box), with P as the error of its direction per
// orientation ("table axis"); or, for runs with the orientation's axis angles (RateRun::axes, the
// outer axis turning), the axis follows from the multi-position's table geometry when the two
// are combined (the rate fit alone then leaves the axis' uncertainty to the combination).
//
// combine_calibration: gyro and accelerometer errors in sensor axes: K_g = K_g^box (C_box^b)^T
// with C_box^b from the multi-position test (the table mount cancels: both tests see it alike)
// and, for runs with axis angles, K_g^box = K_est U_nominal U_true^+ with the true axes U_true
// from the estimated table geometry; the gyro bias from the multi-position test. Its covariance
// combines both (independent) tests.
//
// Parameter names and units (ImuFit::parameters, in this order):
//   multi-position: accel_bias_x/y/z (ug), accel_sf_x/y/z (ppm), accel_nonorth_yx/zx/zy (urad),
//     misalignment_roll/pitch/yaw (deg), base_tilt_north/east (deg, when estimated),
//     table_middle_zero, table_inner_middle_nonorth, table_middle_outer_nonorth (deg, with axis
//     angles), gyro_bias_x/y/z (deg/h);
//   rate transfer: gyro_sf_x/y/z (ppm), gyro_asym_x/y/z (ppm, when estimated),
//     gyro_box_xy/xz/yx/yz/zx/zy (urad, against the housing), gyro_sensor_sf_x/y/z (ppm: each
//     gyro's own scale factor, the norm of its row of K_g^box less 1, which the housing
//     misalignment does not change; its sigma linearised at the solution),
//     gyro_bias_o<k>_x/y/z (deg/h);
//   combined: the multi-position's accelerometer and misalignment terms, gyro_bias_x/y/z,
//     gyro_sf_x/y/z, gyro_asym_x/y/z, gyro_misalignment_xy/xz/yx/yz/zx/zy (urad, sensor axes).
//
// Worked example:
//
//   using namespace rig::math;
//   MultiPositionOptions mp;
//   mp.spec = imu_test_spec(sensor_spec);
//   auto positions = standard_multiposition_design(40);          // 18 poses, 40 s each
//   auto predicted = predict_multiposition(positions, mp);        // sigma without data
//   // predicted->parameter("accel_sf_x")->sigma: 3.2 (ppm, 50 ug/rt(Hz) over 40 s) ...
//   std::vector<StaticPosition> measured = ...;                    // means of the raw stream
//   auto r = estimate_multiposition(measured, mp);
//   if (!r) return r.error();            // e.g. "... cannot tell these apart: accel_bias_x, ..."
//   r->accel.scale_factor, r->fit.parameter("accel_nonorth_yx")->value, r->fit.residuals ...
#include <Eigen/Geometry>
#include <optional>
#include <string>
#include <vector>

#include "rig/base/result.hpp"
#include "rig/math/attitude.hpp"
#include "rig/math/imu_fit.hpp"
#include "rig/math/imu_model.hpp"
#include "rig/math/table_kinematics.hpp"

namespace rig::math {

// ---- multi-position ----------------------------------------------------------------------------

struct StaticPosition {
  std::string name;
  Eigen::Matrix3d c_box_n = Eigen::Matrix3d::Identity();           ///< nominal housing pose
  Eigen::Vector3d specific_force = Eigen::Vector3d::Zero();        ///< mean, m/s^2, sensor axes
  Eigen::Vector3d specific_force_sigma = Eigen::Vector3d::Zero();  ///< its standard error
  Eigen::Vector3d angular_rate = Eigen::Vector3d::Zero();          ///< mean, rad/s
  Eigen::Vector3d angular_rate_sigma = Eigen::Vector3d::Zero();
  /// The table's reported axis angles there: then the pose is housing_attitude(table, axes)
  /// (c_box_n is not used) and the table's geometry terms are estimated (see above).
  std::optional<AxisAngles> axes;
};

struct MultiPositionOptions {
  ImuTestSpec spec;
  /// The rig's nominal model of the table (its survey; errors zero), for positions with axes.
  TableGeometry table{};
  bool estimate_base_tilt = true;
  /// With axis angles on every position: estimate the table's geometry terms (else P is taken
  /// as independent per position).
  bool estimate_table_geometry = true;
  /// K_g^box taken as known: from a rate test (RateTransferResult::gyro_matrix_box), else the
  /// housing misalignment the accelerometers give, C_box^b (the gyros' own K_g taken as I).
  std::optional<Eigen::Matrix3d> gyro_matrix_box;
  /// 1-sigma of each entry of gyro_matrix_box (about 1e-4 for an uncalibrated gyro triad).
  double gyro_matrix_sigma = 0;
  int max_iterations = 10;
  double unobservable_threshold = 1e-9;
};

struct MultiPositionResult {
  ImuFit fit;
  TriadErrors accel;  ///< SI, sensor axes; misalignment yx, zx, zy only
  Eigen::Matrix3d accel_matrix_box = Eigen::Matrix3d::Identity();  ///< K_a^box
  Eigen::Matrix3d c_box_b = Eigen::Matrix3d::Identity();
  Eigen::Vector2d base_tilt_rad = Eigen::Vector2d::Zero();
  /// The table's geometry terms as estimated (zero without axis angles): middle_deg of
  /// encoder_offset_deg and the two non-orthogonalities, on top of options.table.
  TableGeometry table{};
  bool table_estimated = false;
  Eigen::Vector3d gyro_bias = Eigen::Vector3d::Zero();  ///< rad/s
  int iterations = 0;
};

/// Errc::invalid_argument: non-finite inputs, a standard error <= 0, fewer than 2 positions;
/// Errc::unobservable: the positions cannot observe every parameter (the message names them and
/// says what to add).
Result<MultiPositionResult> estimate_multiposition(const std::vector<StaticPosition>& positions,
                                                   const MultiPositionOptions& options);

// ---- rate transfer -----------------------------------------------------------------------------

struct RateRun {
  std::string name;
  Eigen::Vector3d axis_box = Eigen::Vector3d::UnitZ();  ///< rotation axis, housing axes (unit)
  Eigen::Vector3d axis_n = Eigen::Vector3d::UnitZ();    ///< the same axis in N (NED, unit)
  double rate_dps = 0;    ///< the table's rate about axis_box (right-handed), signed
  double duration_s = 0;  ///< of the averaging window: whole revolutions
  Eigen::Vector3d angular_rate = Eigen::Vector3d::Zero();  ///< mean gyro output, rad/s
  Eigen::Vector3d angular_rate_sigma = Eigen::Vector3d::Zero();
  int orientation = 0;  ///< runs of one orientation share their axis and a bias
  /// The orientation's axis angles, the outer axis turning (see above); nullopt: axis_box with
  /// the table's pose error P on its direction.
  std::optional<AxisAngles> axes;
};

struct RateTransferOptions {
  ImuTestSpec spec;
  bool estimate_asymmetry = true;
  /// A rate check: K_g^box's columns and the asymmetries of the housing axes no run turns about
  /// are neither estimated nor reported (they stay nominal), nor is a sensor scale factor whose
  /// row is not whole. Runs that all turn about housing z give gyro_sf_z, gyro_box_xz,
  /// gyro_box_yz, gyro_asym_z (two rates or more) and the orientation's bias.
  bool turned_axes_only = false;
  double revolution_tolerance = 0.01;  ///< revolutions
  double unobservable_threshold = 1e-9;
};

struct RateTransferResult {
  ImuFit fit;
  Eigen::Matrix3d gyro_matrix_box = Eigen::Matrix3d::Identity();  ///< K_g^box
  Eigen::Vector3d scale_asymmetry = Eigen::Vector3d::Zero();
  std::vector<int> orientations;                     ///< the orientation ids, in parameter order
  std::vector<Eigen::Vector3d> bias_by_orientation;  ///< rad/s
  /// Per orientation: its nominal axis and, when the runs gave them, its axis angles.
  std::vector<Eigen::Vector3d> orientation_axis_box;
  std::vector<std::optional<AxisAngles>> orientation_axes;
};

/// Errc::invalid_argument: a run not of whole revolutions, a zero rate, an axis that is not a
/// unit vector, non-finite inputs; Errc::unobservable: a design that cannot observe every
/// parameter ("no run turns about housing y: ...").
Result<RateTransferResult> estimate_rate_transfer(const std::vector<RateRun>& runs,
                                                  const RateTransferOptions& options);

// ---- both ---------------------------------------------------------------------------------------

struct ImuCalibration {
  ImuErrors errors;  ///< SI, sensor axes: what the INS is to compensate
  Eigen::Matrix3d c_box_b = Eigen::Matrix3d::Identity();
  ImuFit fit;  ///< the combined parameters (see above); residuals of both tests
};

/// The calibration from one multi-position and one rate-transfer result.
ImuCalibration combine_calibration(const MultiPositionResult& multiposition,
                                   const RateTransferResult& rate_transfer);

// ---- design and prediction ---------------------------------------------------------------------

/// A planned position: the nominal pose and how long the means are taken.
struct PositionPlan {
  std::string name;
  Euler pose;  ///< housing pose (roll, pitch, heading), deg
  double dwell_s = 30;
};
/// A planned run: an orientation of the housing, the table axis that turns and how.
struct RatePlan {
  std::string name;
  Euler pose;  ///< housing pose at the start (roll, pitch, heading), deg
  Eigen::Vector3d axis_box = Eigen::Vector3d::UnitZ();
  Eigen::Vector3d axis_n = Eigen::Vector3d::UnitZ();
  double rate_dps = 10;
  int revolutions = 1;
  int orientation = 0;
  std::optional<AxisAngles> axes;  ///< of the orientation (standard_rate_design fills them)
};

/// The 18 positions of docs/methods.md §8: gravity along -z, +z, -x, +x, -y, +y of the housing
/// (z down, z up, x down, x up, y down, y up), each at headings 0, 120 and 240 deg, in the order
/// that needs the least table motion from the level pose on the default table (order_positions).
std::vector<PositionPlan> standard_multiposition_design(double dwell_s = 40);
/// The rate runs of docs/methods.md §8: the outer (vertical) axis turning with the housing's z,
/// y and x down in turn, at each of `rates_dps` in both directions, each for `revolutions[i]`
/// whole revolutions (default 15/30/60 deg/s for 1/2/4 revolutions: 24 s each).
std::vector<RatePlan> standard_rate_design(const std::vector<double>& rates_dps = {15, 30, 60},
                                           const std::vector<int>& revolutions = {1, 2, 4});

/// Predicted 1-sigma of every parameter of a design, without data: the estimators' covariance
/// for an ideal sensor whose means have the spec's noise (VRW / sqrt(dwell), ARW / sqrt(T)).
/// Same errors as the estimators for a design that cannot observe everything.
Result<ImuFit> predict_multiposition(const std::vector<PositionPlan>& design,
                                     const MultiPositionOptions& options);
Result<ImuFit> predict_rate_transfer(const std::vector<RatePlan>& design,
                                     const RateTransferOptions& options);
/// Both, combined as combine_calibration does.
Result<ImuFit> predict_calibration(const std::vector<PositionPlan>& positions,
                                   const MultiPositionOptions& multiposition,
                                   const std::vector<RatePlan>& runs,
                                   const RateTransferOptions& rate_transfer);

/// Ideal (error-free) means of a design, with the spec's standard errors: what an ideal sensor
/// on a perfect table would give, with the axis angles of each pose on `table` (its survey), as
/// a table reports them. The predictions use them; tests add errors to them.
std::vector<StaticPosition> ideal_positions(const std::vector<PositionPlan>& design,
                                            const ImuTestSpec& spec,
                                            const TableGeometry& table = {});
std::vector<RateRun> ideal_runs(const std::vector<RatePlan>& design, const ImuTestSpec& spec);
/// A run of `plan` with its design's fields (name, axes, rate, orientation, axis angles) and the
/// duration of its revolutions; the means are the caller's to fill.
RateRun rate_run(const RatePlan& plan);

/// How long the table takes from one set of axis angles to another: each axis its own trapezoid
/// (max rate, max acceleration), all at once; an unlimited axis the shorter way round.
struct AxisMotion {
  double max_rate_dps = 60;
  double max_accel_dps2 = 60;
  bool unlimited = true;
};
double move_time_s(const AxisAngles& from, const AxisAngles& to,
                   const std::array<AxisMotion, 3>& axes);

/// The order of `poses` (indices into it) that needs the least move time from `start`: nearest
/// neighbour, then 2-opt until no exchange shortens it. Deterministic.
std::vector<std::size_t> order_positions(const std::vector<AxisAngles>& poses,
                                         const AxisAngles& start,
                                         const std::array<AxisMotion, 3>& axes);

}  // namespace rig::math
