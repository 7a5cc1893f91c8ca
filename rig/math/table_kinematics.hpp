#pragma once
// Rate-table kinematics: from axis angles to the housing's attitude C_box^N, and back.
//
// The model (docs/methods.md §1, frames N, base, table, box):
//
//   C_box^N = C_base^N * A_outer * A_middle * A_inner * C_box^table
//   C_base^N = Rz(base_azimuth) * Ry(base_tilt_pitch) * Rx(base_tilt_roll)
//
// with true axis angle = reported angle + encoder offset, and the axis rotations
//
//   A_outer  = Rz(outer)                                   outer axis: z (down) of the base
//   A_middle = Rx(e_mo) * Ry(middle) * Rx(e_mo)^T           middle axis: y of the outer gimbal,
//                                                            tilted by e_mo about that gimbal's x
//   A_inner  = Rz(e_im) * Rx(inner)  * Rz(e_im)^T           inner axis: x of the middle gimbal,
//                                                            turned by e_im about its z
//
// e_im = inner_middle_nonorthogonality_deg, e_mo = middle_outer_nonorthogonality_deg. Each is
// the amount by which the angle between the two axes differs from 90 deg (the inner axis leans
// toward the middle axis' +y, the middle axis toward the outer axis' +z). The conjugation form
// means a non-orthogonality is invisible at zero axis angles: at (0, 0, 0) the platform frame
// is the outer gimbal frame, whatever the errors. A_inner is applied in the middle gimbal's
// frame, A_middle in the outer gimbal's frame, so the errors ride with their gimbals.
// C_box^table = dcm_from_euler(fixture_error).
//
// A 2-axis table (axes = 2) has only the inner and outer axes: A_middle = I whatever the
// reported middle angle, its offset and e_mo (e_im then describes the inner axis against the
// outer gimbal).
//
// With every error and the survey at zero, the pose (roll, pitch, heading) = (r, p, h) is
// reached with inner = r, middle = p, outer = h - base_azimuth (the gimbal order is the 3-2-1
// Euler order).
//
// Worked example:
//
//   rig::math::TableGeometry g;                 // 3 axes, perfect survey, no errors
//   Eigen::Matrix3d c = rig::math::housing_attitude(g, {180, 0, 0});   // diag(1, -1, -1)
//   auto axes = rig::math::axes_for_housing_attitude(g, rig::math::dcm_from_euler({0, 90, 0}));
//   // axes->inner_deg == 0, axes->middle_deg == 90, axes->outer_deg == 0 (standing, x up)
#include <Eigen/Geometry>

#include "rig/base/result.hpp"
#include "rig/math/attitude.hpp"

namespace rig::math {

/// Axis angles in degrees, as the table reports or is commanded them.
struct AxisAngles {
  double inner_deg = 0, middle_deg = 0, outer_deg = 0;
};

struct TableGeometry {
  int axes = 3;                    ///< 3 or 2 (2-axis: inner and outer only, middle fixed at 0)
  double base_azimuth_deg = 0;     ///< azimuth of the outer axis' zero (survey)
  double base_tilt_roll_deg = 0;   ///< base level tilt (survey), about base x
  double base_tilt_pitch_deg = 0;  ///< about base y
  // Error terms the simulator uses as truth (zero in a rig's nominal model):
  AxisAngles encoder_offset_deg{};               ///< true axis angle = reported angle + offset
  double inner_middle_nonorthogonality_deg = 0;  ///< e_im in the model above
  double middle_outer_nonorthogonality_deg = 0;  ///< e_mo in the model above
  Euler fixture_error{};                         ///< C_box^table as Euler (box = table up to this)
};

/// C_base^N = Rz(az) Ry(tilt_p) Rx(tilt_r).
Eigen::Matrix3d base_attitude(const TableGeometry& g);

/// C_box^N of the housing when the table reports `reported`. All errors in `g` are applied.
///   TableGeometry g; g.base_azimuth_deg = 10;
///   euler_from_dcm(housing_attitude(g, {0, 0, 20})) == {0, 0, 30}
Eigen::Matrix3d housing_attitude(const TableGeometry& g, const AxisAngles& reported);
/// Same, as a canonical quaternion.
Eigen::Quaterniond housing_quaternion(const TableGeometry& g, const AxisAngles& reported);

/// The reported axis angles that put the housing at c_box_n: the exact inverse of
/// housing_attitude (closed form using the survey, the encoder offsets and the fixture error,
/// then, if a non-orthogonality is set, a few Gauss-Newton steps on the full model).
///
/// Choice of solution (every attitude has two gimbal solutions, plus a family at gimbal lock):
/// - true middle angle in [-90, 90] (so the roll = 180 pose is inner = 180, middle = 0,
///   outer = 0, not inner = 0, middle = 180, outer = 180);
/// - reported inner in (-180, 180], reported middle in [-90, 90] (up to its offset), reported
///   outer in [0, 360);
/// - at gimbal lock (standing poses, true middle = +-90) reported inner = 0 and the outer axis
///   takes the rotation about the vertical: pitch = +90 -> middle = 90, inner = 0,
///   outer = heading - base azimuth.
/// 2-axis table: the pose must need |middle| <= two_axis_tolerance_deg (default 0.1 deg, which
/// admits the survey's level errors but not a pitched pose), otherwise Errc::out_of_range:
///   "pose needs the middle axis at 90.000 deg; a 2-axis table cannot reach it (tolerance 0.1)".
///   The angles returned then reach the pose up to that middle-axis residual.
rig::Result<AxisAngles> axes_for_housing_attitude(const TableGeometry& g,
                                                  const Eigen::Matrix3d& c_box_n);
rig::Result<AxisAngles> axes_for_housing_attitude(const TableGeometry& g,
                                                  const Eigen::Matrix3d& c_box_n,
                                                  double two_axis_tolerance_deg);

/// The direction of one table axis (0 inner, 1 middle, 2 outer) at the reported angles `at`,
/// in the housing's axes (`box`) and in N (`n`), unit vectors signed so that a positive rate of
/// that axis turns the housing right-handed about them: from housing_attitude at `at` and at the
/// axis turned a little further (every error in `g` applied). What a rate run turns about.
///   auto d = rotation_axis({}, {0, 0, 0}, 2);   // the outer axis, level pose: d.n == d.box
struct RotationAxis {
  Eigen::Vector3d box = Eigen::Vector3d::UnitZ();
  Eigen::Vector3d n = Eigen::Vector3d::UnitZ();
};
RotationAxis rotation_axis(const TableGeometry& g, const AxisAngles& at, int axis);

}  // namespace rig::math
