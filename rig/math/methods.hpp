#pragma once
// The misalignment methods of docs/methods.md §3 and their sensor-limited uncertainty (§6).
//
// Every method returns a MethodResult in the CANONICAL sign, m = Euler321(C_box^b) (the small
// rotation taking the sensor frame onto the housing frame; compensate with
// C_box^N = C_b^N * C_box^b, see compensation.hpp), plus the method's raw value and a 1-sigma
// uncertainty per axis. An axis the method cannot observe is absent (std::nullopt).
//
// Raw values: method 1 measures m itself (raw == canonical). The reversal methods (2, 3, 4)
// read the sensor's rotation relative to the housing, Euler321(C_b^box), which is -m to first
// order: canonical = -raw. The neglected second-order terms are about |m|^2/2 rad (2e-4 deg for
// 0.1 deg angles, 9e-3 deg at the 1 deg limit) plus products of m with the plate tilt.
//
// Uncertainty model (1-sigma; the sensor spec's bias values are taken as 1-sigma per axis):
//   per reading (one INS self-alignment, then one capture averaged):
//     level_bias    = accel_bias / g                                   (100 ug -> 0.0057 deg)
//     level_noise   = sqrt((attitude_noise/sqrt(N))^2 + (accel_noise/sqrt(alignment_s) / g)^2)
//     heading_bias  = sqrt((gyro_bias/(W_ie cos lat))^2 + (accel_bias tan(lat)/g)^2)
//                                                                       (0.01 deg/h -> 0.047 deg)
//     heading_noise = sqrt((attitude_noise/sqrt(N))^2 + (ARW/sqrt(alignment_s) / (W_ie cos lat))^2)
//     with N = sample_rate_hz * capture_s, W_ie = 15.041 deg/h.
//   method 1 (one reading): the INS attitude error phi (nav frame; level, level, heading) enters
//     1:1, rotated into the housing axes: cov(m) = C_N^box diag(l, l, h) C_box^N with
//     l = level_bias^2 + level_noise^2, h = heading_bias^2 + heading_noise^2, plus the table's
//     pose knowledge (survey, axis errors, fixture) table_pose_sigma^2 on every axis: it enters
//     1:1 and is the rig's, not the INS's (0 unless configured).
//   method 2 (two readings, turn about the vertical): the accelerometer bias is fixed in the
//     sensor axes and so is the tilt error it causes, exactly like the misalignment: it does NOT
//     cancel in (a+b)/2. roll, pitch: sqrt(level_bias^2 + level_noise^2/2). The plate tilt
//     (a-b)/2 is bias-free: level_noise/sqrt(2).
//   method 3 (standing, turn about the vertical): the sensor-y accelerometer bias tilts the y
//     elevation the same way in both readings: yaw: sqrt(level_bias^2 + level_noise^2/2).
//   method 4 (roll 180 about the housing x axis), by what the rig knows of the INS's alignments
//     (Method4Readings):
//     - not known, or two alignments (an INS that aligns again before the second reading; the
//       default, conservative): the x accelerometer bias gives the same pitch error in both
//       readings and cancels in (a-b)/2: pitch: level_noise/sqrt(2). The heading error comes
//       from the east gyro (and east accelerometer) bias; rolling about x flips the bias
//       components across x, so the part of the heading bias due to them does not cancel, the
//       part along x does: yaw: sqrt(heading_bias^2 (1 - (x.E)^2) + heading_noise^2/2), with
//       x.E = sin(heading) cos(pitch) of the first reading.
//     - one alignment (a navigating INS aligns once per power-on and keeps the attitude error
//       it fixed then, level and heading in the nav frame, through the moves): that error is
//       common to both readings and cancels in (a-b)/2. What remains is each reading's
//       averaging noise n = attitude_noise/sqrt(N) and the drift between the readings over
//       dt = seconds_apart (hours), per axis d^2 = (gyro_bias dt)^2 + ARW^2 dt, of which half
//       enters (a-b)/2: pitch = yaw = sqrt(n^2/2 + d^2/4) (0.002 deg at 100 Hz over 3 s, 0.01
//       deg/h, 0.002 deg/sqrt(h), 50 s apart: 0.00016 deg).
//     The pitch and yaw terms are mixed by the first reading's roll, as the values are.
//   table pose (methods 2, 3, 4): a reversal cancels the base survey, but not what turns with
//     the housing. Methods 2 and 3 turn with the outer axis: the middle and inner axes' encoder
//     zeros and non-orthogonality and the mount turn along, so table_pose_sigma^2 is added to
//     every axis, as for method 1. Method 4 turns with the inner axis: only the mount (fixture,
//     inner encoder zero) rides along, table_mount_sigma^2 (SensorSpec::table_mount_deg()).
//   second order (method 2): the canonical angles are those of C_box^b, the reversal reads
//     C_b^box; their roll and pitch differ by products with the yaw it does not observe (rad *
//     deg): roll by -pitch*yaw, pitch by +roll*yaw (0.014 deg for two 0.9 deg angles). The yaw
//     is taken as uniform inside +-unobserved_limit_deg (the rig's misalignment limit, default
//     1 deg): 1-sigma |other axis, rad| * limit / sqrt(3) is added. Method 4 has no such term
//     (rotating by the first reading's roll r removes it, to 2e-4 deg at the limit), nor has
//     method 3 (pitch*yaw*small, below 2e-4 deg).
//
// Worked example:
//
//   using namespace rig::math;
//   SensorSpec spec;                                    // defaults below
//   MethodResult r = method1_rate_table(dcm_from_euler({180, 0, 0}),
//                                       dcm_from_euler({179.9, 0.05, 359.98}), spec);
//   // r.misalignment_deg: roll 0.09998, pitch 0.05003, yaw -0.01991 (SciPy agrees, see tests)
//   MethodResult l = method2_level_reversal({0.12, -0.05, 10}, {0.08, -0.01, 190}, spec);
//   // l.raw_deg.roll == 0.10, l.misalignment_deg.roll == -0.10, l.misalignment_deg.yaw absent,
//   // l.extra: plate_tilt_roll_deg = 0.02, plate_tilt_pitch_deg = -0.02
#include <Eigen/Geometry>
#include <optional>
#include <string>
#include <vector>

#include "rig/base/result.hpp"
#include "rig/math/attitude.hpp"

namespace rig::math {

inline constexpr double kGravity = 9.80665;                ///< m/s^2 (1 g for the bias terms)
inline constexpr double kEarthRateDegPerHour = 15.041067;  ///< Omega_ie

/// What limits the accuracy: the INS's sensors and the capture. Units in the names; the same
/// names are the keys of a sensor spec file and of a configuration's `sensor` section
/// (rig/config/sensor_spec.hpp reads them).
struct SensorSpec {
  double accel_bias_ug = 100;         ///< accelerometer bias, micro-g, 1-sigma per axis
  double gyro_bias_dph = 0.01;        ///< gyro bias, deg/h, 1-sigma per axis
  double accel_noise_ug_rthz = 50;    ///< accelerometer white noise, micro-g/sqrt(Hz)
  double gyro_arw_deg_rthr = 0.002;   ///< gyro angle random walk, deg/sqrt(h)
  double attitude_noise_deg = 0.002;  ///< per-sample noise of the INS's attitude output
  double latitude_deg = 35;
  double sample_rate_hz = 100;  ///< attitude output rate
  double capture_s = 10;        ///< averaging time of one capture
  double alignment_s = 300;     ///< the INS's self-alignment time (noise averaging)
  /// 1-sigma of the table's knowledge of the housing pose (base survey, axis non-orthogonality,
  /// encoder zero, fixture), per axis. Not a sensor property, but it bounds every method that
  /// trusts the table's pose (method 1, the multi-pose estimate). 0 = a perfect table.
  double table_pose_sigma_deg = 0;
  /// The part of table_pose_sigma_deg that rides with the housing in every pose: the mount
  /// (fixture angles) and the inner axis' encoder zero, 1-sigma per axis. No pose set averages
  /// it and no reversal cancels it. Unset: all of table_pose_sigma_deg (the conservative
  /// reading); never more than it (table_mount_deg() clamps).
  std::optional<double> table_mount_sigma_deg{};
  // For the calibration of the inertial sensors themselves (docs/methods.md §8, imu_fit.hpp):
  double table_rate_accuracy_ppm = 0;  ///< the table's mean rate over whole revolutions
  double time_base_ppm = 0;            ///< the INS's time stamps against the table's time base
  double gravity_mps2 = 0;             ///< the local g as measured; 0: WGS-84 normal gravity
  double gravity_sigma_ppm = 0;        ///< how well the local g is known

  /// table_mount_sigma_deg, or table_pose_sigma_deg when unset, at most table_pose_sigma_deg.
  double table_mount_deg() const;
  /// The rest of the pose error, which changes from pose to pose (encoder zeros of the outer
  /// axes, non-orthogonality, base survey): sqrt(table_pose^2 - table_mount^2).
  double table_per_pose_deg() const;
};

/// The per-reading terms of the model above, degrees (1-sigma).
struct ReadingUncertainty {
  double level_bias_deg = 0, level_noise_deg = 0, heading_bias_deg = 0, heading_noise_deg = 0;
  /// The capture's own part of the noise terms: attitude_noise / sqrt(N).
  double averaging_noise_deg = 0;
  double level_deg() const;    ///< root-sum-square of the level terms
  double heading_deg() const;  ///< root-sum-square of the heading terms
};
///   reading_uncertainty(SensorSpec{}).level_bias_deg == 0.00573, .heading_bias_deg ~ 0.0467
ReadingUncertainty reading_uncertainty(const SensorSpec& spec);

/// Per-axis values, degrees; absent = not observable by that method.
struct AxisValues {
  std::optional<double> roll, pitch, yaw;
};

/// A named by-product of a method (plate tilt, carrier attitude), with its 1-sigma.
struct ExtraValue {
  std::string name;  ///< e.g. "plate_tilt_roll_deg"
  double value_deg = 0;
  double uncertainty_deg = 0;
};

struct MethodResult {
  std::string method;           ///< "rate-table", "level-reversal", "standing-reversal", ...
  AxisValues misalignment_deg;  ///< canonical m = Euler321(C_box^b)
  AxisValues raw_deg;           ///< the method's own reading (see above)
  AxisValues uncertainty_deg;   ///< 1-sigma, present exactly where misalignment_deg is
  std::vector<ExtraValue> extra;
};

/// Method 1: the housing at a known pose C_box^N (table kinematics), the INS reporting C_b^N.
/// m = Euler321((C_b^N)^T C_box^N); all three axes.
///   method1_rate_table(dcm_from_euler({180, 0, 0}), dcm_from_euler({180, 0, 0})) -> m = 0
MethodResult method1_rate_table(const Eigen::Matrix3d& c_box_n_pose,
                                const Eigen::Matrix3d& c_b_n_measured, const SensorSpec& spec = {});

/// Method 2: level, read, turned 180 deg about the vertical, read again (Euler of C_b^N).
/// raw = ((roll_a + roll_b)/2, (pitch_a + pitch_b)/2) (roll averaged on the circle), canonical
/// = -raw, yaw absent. extra: plate_tilt_roll_deg, plate_tilt_pitch_deg = (x_a - x_b)/2, the
/// plate's tilt seen in the housing axes of the first reading. `unobserved_limit_deg`: the
/// bound of the yaw it cannot see, for its second-order term (above).
MethodResult method2_level_reversal(const Euler& before, const Euler& after,
                                    const SensorSpec& spec = {}, double unobserved_limit_deg = 1.0);

/// Method 3: standing with x vertical (x_up = true: on its rear face, pitch = +90), read
/// (quaternion of C_b^N), turned 180 deg about the vertical, read again.
/// elev = asin(-C_b^N(2,1)) (sensor y above the horizontal); yaw_e = (elev_a + elev_b)/2 with
/// x up, -(elev_a + elev_b)/2 with x down; raw yaw = -yaw_e; roll and pitch absent.
/// extra: plate_tilt_deg = (elev_a - elev_b)/2 (x up; negated for x down).
MethodResult method3_standing_reversal(const Eigen::Quaterniond& before,
                                       const Eigen::Quaterniond& after, bool x_up = true,
                                       const SensorSpec& spec = {});

/// What method 4 knows about where its two readings come from.
struct Method4Readings {
  /// Both readings come from one alignment of the INS, which navigated through the roll between
  /// them (the rig counted no realignment, power cycle or gap in the samples). false: not known,
  /// the INS may have aligned again in between.
  bool same_alignment = false;
  /// Between the two readings' mid times (their drift), with same_alignment.
  double seconds_apart = 0;
};

/// Method 4: on a roll axis along the housing x, read, rolled 180 deg, read again (Euler).
/// P = (pitch_a - pitch_b)/2, H = wrap(heading_a - heading_b)/2 * cos(carrier pitch); with the
/// first reading at roll ~ 0: raw pitch = P, raw yaw = H (docs/methods.md §3). In general the
/// housing roll of the first reading, r = roll_a, rotates them: raw pitch = P cos r + H sin r, raw
/// yaw = -P sin r + H cos r (so starting at roll 180 and rolling to 0 gives the same result as the
/// other way round). canonical = -raw, roll absent. extra: carrier_pitch_deg = (pitch_a +
/// pitch_b)/2, carrier_heading_deg (circular mean of the headings).
/// `readings` says whether the INS aligned once for both readings (see the model above); the
/// default, not known, takes the conservative model of an INS that aligns again in between.
///   method4_roll_reversal(a, b, spec, {.same_alignment = true, .seconds_apart = 45})
MethodResult method4_roll_reversal(const Euler& before, const Euler& after,
                                   const SensorSpec& spec = {},
                                   const Method4Readings& readings = {});

/// Which 180-degree turn a reversal pair should show.
enum class ReversalAxis {
  vertical,   ///< methods 2 and 3: C_after = Rz(180)_nav * C_before
  housing_x,  ///< method 4: C_after = C_before * Rx(180)_body
};

/// How far a pair of readings is from the ideal reversal, degrees: the rotation angle between
/// the observed relative rotation and the ideal half turn (0 for a perfect pair; a plate tilt t
/// or a misalignment m adds about 2t or 2m).
///   check_reversal(ReversalAxis::vertical, dcm_from_euler({0, 0, 10}),
///                  dcm_from_euler({0, 0, 187})).deviation_deg == 3.0
struct ReversalCheck {
  double deviation_deg = 0;
  std::string description;  ///< e.g. "readings are 177.000 deg apart about the vertical ..."
};
ReversalCheck check_reversal(ReversalAxis axis, const Eigen::Matrix3d& c_b_n_before,
                             const Eigen::Matrix3d& c_b_n_after);

/// A reversal about the vertical by hand (methods 2 and 3 on a fixture), from its two readings
/// (C_b^N): how far the turn was from a half turn, e (the turn was 180 +- e), and how far the
/// axis it turned about, the fixture's normal, is from the vertical, t. Both come from the
/// rotation between the readings, after * before^T: its angle is 180 - e, its axis the normal
/// (the INS's own misalignment and bias ride along and do not enter). A turn of 180 + e leaves
/// sin(e/2) of the tilt in the reversal's mean (docs/methods.md, "A turn of 184 deg instead of
/// 180"): `leak_deg`, at most |t| sin(e/2). Unlike check_reversal's deviation, e does not count
/// the tilt.
///   auto plate = dcm_from_euler({0.1, 0, 30});       // a plate tilted by 0.1 deg in roll
///   auto t = vertical_turn(plate * dcm_from_euler({0, 0, 0}),
///                          plate * dcm_from_euler({0, 0, 184}));
///   // t.turn_error_deg == 4, t.axis_tilt_deg == 0.1, t.leak_deg() == 0.1 * sin(2 deg)
struct VerticalTurn {
  double turn_error_deg = 0;
  double axis_tilt_deg = 0;
  double leak_deg() const;
};
VerticalTurn vertical_turn(const Eigen::Matrix3d& c_b_n_before, const Eigen::Matrix3d& c_b_n_after);

/// Thresholds for the CLI and the procedures: warn beyond warn_deg, refuse beyond refuse_deg.
enum class ReversalVerdict { ok, warn, refuse };
ReversalVerdict classify_reversal(const ReversalCheck& check, double warn_deg = 2.0,
                                  double refuse_deg = 10.0);

/// Angle between the housing x axis implied by a reading and the vertical (degrees, 0 = x
/// exactly up or down), for checking that a standing-reversal reading really stands:
///   x_off_vertical_deg(dcm_from_euler({0, 88, 0})) == 2.0
double x_off_vertical_deg(const Eigen::Matrix3d& c_b_n);

/// The rig's misalignment limit: Errc::out_of_range naming the first axis whose |value| is
/// above limit_deg ("pitch misalignment 1.300 deg exceeds the limit of 1 deg: a mounting
/// fault, not a misalignment to compensate").
rig::Result<void> check_misalignment_limit(const AxisValues& m, double limit_deg = 1.0);

}  // namespace rig::math
