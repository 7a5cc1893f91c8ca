#pragma once
// The simulated INS's attitude error model (docs/methods.md §6), as pure functions.
//
// Convention for the attitude error: phi = (phi_N, phi_E, phi_D), radians, resolved in N, is the
// small rotation that takes the true sensor attitude onto the reported one:
//
//     C_b^N_reported = Exp(phi) * C_b^N_true        (Exp(phi) ~ I + [phi x])
//
// so phi_D > 0 means the reported heading is larger (more clockwise) than the truth, and
// phi_E > 0 means the reported pitch is larger when the sensor points north.
//
// Level (self-levelling on the sensed specific force, bias included; follows the current pose):
//     df^N = C_b^N * accel_bias^b,   phi_N = -df_E / g,   phi_E = df_N / g
//   e.g. sensor level pointing north, accel bias +100 micro-g on x: reported pitch = +0.0057 deg.
//
// Heading (gyrocompassing at the end of alignment, pose at that moment):
//     b_gE = (C_b^N * gyro_bias^b)_E,   phi_D = -b_gE / (Omega_ie * cos(lat))
//                                             [+ (df_E / g) * tan(lat)  with the east-accel term]
//   Sign: the gyrocompass takes the direction of the measured horizontal earth rate for north; an
//   east gyro bias tilts that direction east by b_gE / (Omega_ie cos lat), so the reported
//   heading is LOW by that angle. E.g. +0.01 deg/h east bias at 35 deg latitude: the reported
//   heading is 0.0465 deg below the truth (phi_D = -0.0465 deg). The east-accel term comes from
//   the level error phi_N letting the vertical earth rate leak into the computed east axis.
#include <Eigen/Geometry>

namespace rig::sim::ins_model {

inline constexpr double gravity = 9.80665;          ///< m/s^2
inline constexpr double earth_rate = 7.2921150e-5;  ///< Omega_ie, rad/s (15.041 deg/h)
inline constexpr double micro_g = gravity * 1e-6;   ///< m/s^2 per micro-g
inline constexpr double deg_per_hour = 3.14159265358979323846 / 180.0 / 3600.0;  ///< rad/s

/// (phi_N, phi_E, 0) for the sensor attitude `c_b_n` and accelerometer bias (m/s^2, body axes).
Eigen::Vector3d level_error(const Eigen::Matrix3d& c_b_n, const Eigen::Vector3d& accel_bias);

/// phi_D (rad) from gyrocompassing at attitude `c_b_n` with gyro bias (rad/s, body axes).
/// `latitude_deg` is clamped to +-89 deg (gyrocompassing does not work at the poles).
double gyrocompass_heading_error(const Eigen::Matrix3d& c_b_n, const Eigen::Vector3d& gyro_bias,
                                 const Eigen::Vector3d& accel_bias, double latitude_deg,
                                 bool east_accel_term);

/// Exp(phi) * c_b_n: the reported attitude for error phi (rad, N axes).
Eigen::Matrix3d apply_error(const Eigen::Vector3d& phi, const Eigen::Matrix3d& c_b_n);

/// C_box^b from the canonical misalignment (roll, pitch, yaw in degrees): Rz*Ry*Rx.
Eigen::Matrix3d c_box_b(const Eigen::Vector3d& misalignment_deg);

}  // namespace rig::sim::ins_model
