#pragma once
// Attitude representations and conversions (docs/methods.md §1).
//
// Conventions, once for the whole rig:
// - A DCM `C_a^c` takes coordinates in frame a to frame c: v^c = C_a^c v^a.
// - Euler angles are aerospace 3-2-1: C = Rz(heading) * Ry(pitch) * Rx(roll), with the usual
//   right-handed elementary rotations, e.g. Rx(a) = [1 0 0; 0 cos -sin; 0 sin cos].
//   Heading in [0, 360), roll in (-180, 180], pitch in [-90, 90], all in degrees.
// - Quaternions are Hamilton, scalar first (w, x, y, z), unit norm, w >= 0 ("canonical"), and
//   represent the same rotation as the DCM (q * v * q^-1 = C v).
// - Euler angles are an I/O format only; inside, attitudes are quaternions or DCMs.
//
// Worked example:
//
//   using namespace rig::math;
//   Eigen::Matrix3d c = dcm_from_euler({180, 0, 0});       // roll = 180 pose: diag(1, -1, -1)
//   Euler e = euler_from_dcm(c);                          // {180, 0, 0}
//   Eigen::Quaterniond q = quaternion_from_euler({0, 0, 90});  // (0.7071, 0, 0, 0.7071)
//   double d = angle_difference(359.0, 1.0);              // -2.0
//   double a = rotation_angle_deg(q, Eigen::Quaterniond::Identity());  // 90.0
#include <Eigen/Geometry>

namespace rig::math {

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kDegPerRad = 180.0 / kPi;
inline constexpr double kRadPerDeg = kPi / 180.0;

inline constexpr double deg_to_rad(double deg) {
  return deg * kRadPerDeg;
}
inline constexpr double rad_to_deg(double rad) {
  return rad * kDegPerRad;
}

/// Aerospace 3-2-1 Euler angles in degrees: C = Rz(heading) * Ry(pitch) * Rx(roll).
struct Euler {
  double roll_deg = 0;
  double pitch_deg = 0;
  double heading_deg = 0;
};

/// Elementary right-handed rotations (angle in radians). rot_x(pi) = diag(1, -1, -1).
Eigen::Matrix3d rot_x(double rad);
Eigen::Matrix3d rot_y(double rad);
Eigen::Matrix3d rot_z(double rad);

/// Wraps an angle in degrees to (-180, 180]: wrap_180(190) == -170, wrap_180(-180) == 180.
double wrap_180(double deg);
/// Wraps an angle in degrees to [0, 360): wrap_360(-10) == 350, wrap_360(360) == 0.
double wrap_360(double deg);
/// a - b wrapped to (-180, 180]: angle_difference(1, 359) == 2, angle_difference(359, 1) == -2.
double angle_difference(double a_deg, double b_deg);

/// C = Rz(h) Ry(p) Rx(r). Any input range is accepted (headings of -90 or 450 are fine).
///   dcm_from_euler({0, 0, 90}) maps x (north) to y (east): C * (1,0,0) = (0,1,0).
Eigen::Matrix3d dcm_from_euler(const Euler& e);

/// The 3-2-1 angles of a rotation matrix, in the ranges above.
/// At the singularity (pitch within about 1e-7 deg of +-90, where only heading - roll
/// (pitch = +90) or heading + roll (pitch = -90) is defined) roll is set to 0 and heading
/// carries the whole rotation about the vertical:
///   euler_from_dcm(dcm_from_euler({30, 90, 100})) == {0, 90, 70}.
Euler euler_from_dcm(const Eigen::Matrix3d& c);

/// Canonical (unit, w >= 0) quaternion of a rotation matrix (the matrix should be orthonormal;
/// the result is normalised either way).
Eigen::Quaterniond quaternion_from_dcm(const Eigen::Matrix3d& c);
Eigen::Quaterniond quaternion_from_euler(const Euler& e);
Euler euler_from_quaternion(const Eigen::Quaterniond& q);
/// Normalised and with w >= 0 (q and -q are the same rotation):
///   canonical(Quaterniond(-2, 0, 0, 0)) == (1, 0, 0, 0).
Eigen::Quaterniond canonical(const Eigen::Quaterniond& q);

/// Rotation vector (axis * angle, radians, angle in [0, pi]) of a rotation, and back.
///   rotation_vector(quaternion_from_euler({0, 0, 90})) == (0, 0, pi/2).
Eigen::Vector3d rotation_vector(const Eigen::Quaterniond& q);
Eigen::Quaterniond quaternion_from_rotation_vector(const Eigen::Vector3d& rv);

/// Angle of the rotation that takes attitude a onto attitude b, degrees in [0, 180].
/// Precise for tiny angles (uses atan2, not acos):
///   rotation_angle_deg(quaternion_from_euler({179.99, 0, 0}),
///                      quaternion_from_euler({-179.99, 0, 0})) == 0.02.
double rotation_angle_deg(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b);
double rotation_angle_deg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b);

/// Skew-symmetric cross-product matrix: skew(a) * b == a.cross(b).
Eigen::Matrix3d skew(const Eigen::Vector3d& a);

}  // namespace rig::math
