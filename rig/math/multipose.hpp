#pragma once
// Multi-pose least-squares estimation of the misalignment (docs/methods.md §4), together with
// the accelerometer bias and the table's base tilt.
//
// Unknowns (8): m = rotation vector of C_box^b (3; reported as Euler321, canonical sign),
// beta = accelerometer bias / g in sensor axes (3; reported in micro-g), tau = base tilt as a
// rotation vector (tau_N, tau_E, 0) in N (2; true housing pose = exp([tau x]) * nominal pose; for
// base azimuth 0 these are the base_tilt_roll/pitch of table_kinematics.hpp to first order).
//
// Measurement model per static pose k with nominal housing pose C_k = C_box^N (from the table
// kinematics without the unknown tilt):
//   level:   the INS levels on the sensed specific force, bias included, so the measured down
//            direction in sensor axes is z_k = normalize(u_k - beta) with
//            u_k = C_box^b(m) * C_k^T * exp([tau x])^T * e_down; z_k is read from the measured
//            C_b^N (its third row) or given directly (down_b). Two residual components per pose
//            (the tangent plane of z_k), 1-sigma level_sigma_deg each. The bias along gravity
//            changes only |f|, so each pose sees only the bias across gravity: opposite poses
//            separate bias from misalignment.
//   heading: optional per pose: the down component of the rotation vector of
//            C_b^N,measured * (exp([tau x]) C_k C_box^b(m)^T)^T, 1-sigma heading_sigma_deg.
// Gauss-Newton from zero (numerical Jacobian, iterated to convergence; the model is nonlinear
// only at second order), covariance = (H^T W H)^-1 with W = diag(1/sigma^2): a priori, from the
// given sigmas, plus common_rotation_sigma^2 on each misalignment axis (a fixed rotation of the
// housing on the table is indistinguishable from the misalignment and enters it 1:1). `sigma0`
// reports the a posteriori factor sqrt(chi^2 / dof) for checking them.
//
// Observability: the information matrix of the estimated parameters is normalised to unit
// diagonal (D^-1/2 J D^-1/2) and eigen-decomposed. Every eigenvalue below
// `unobservable_threshold` (default 1e-6, i.e. a direction known 1000x worse than the
// parameters are on their own) is a null direction; a parameter with a component above 0.05 in
// any null direction (or with no information at all) is unobservable: it is fixed at 0,
// reported absent and named in `unobservable`, and the rest is solved without it. Examples:
// only level poses without heading -> yaw and bias_z unobservable; only upright poses (no
// opposite pose) -> bias_x/pitch and bias_y/roll cannot be separated, all four unobservable.
//
// Input files of poses (JSON, CSV) are read by rig/config/multipose_input.hpp.
//
// Worked example:
//
//   std::vector<rig::math::PoseObservation> poses;
//   for (auto pose : six_gravity_poses) poses.push_back({pose, ins_reading(pose)});
//   rig::math::MultiPoseOptions options;
//   options.level_sigma_deg = 0.001;
//   auto r = rig::math::estimate_multipose(poses, options);
//   if (!r) return r.error();
//   // r->method.misalignment_deg.yaw: accelerometer-limited yaw, r->method.uncertainty_deg ...
//   // r->accel_bias_ug[2], r->base_tilt_deg[0], r->unobservable == {} for six gravity poses
#include <Eigen/Dense>
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "rig/base/result.hpp"
#include "rig/math/methods.hpp"

namespace rig::math {

struct PoseObservation {
  Eigen::Matrix3d c_box_n = Eigen::Matrix3d::Identity();         ///< nominal housing pose
  Eigen::Matrix3d c_b_n_measured = Eigen::Matrix3d::Identity();  ///< INS attitude C_b^N
  std::optional<Eigen::Vector3d> down_b;    ///< if set: measured down in sensor axes (level)
  std::optional<double> heading_sigma_deg;  ///< if set: use the heading with this 1-sigma
};

struct MultiPoseOptions {
  double level_sigma_deg = 0.001;  ///< 1-sigma of each level component per pose
  /// 1-sigma per axis of a rotation of the housing common to every pose (the fixture, the inner
  /// axis' encoder zero: rotations that ride with the housing). No pose set separates it from
  /// the misalignment, so it is not averaged: its variance is added to the misalignment's.
  double common_rotation_sigma_deg = 0;
  double unobservable_threshold = 1e-6;  ///< see above
  bool estimate_accel_bias = true;       ///< false: bias fixed at 0 (and absent in the result)
  bool estimate_base_tilt = true;        ///< false: the nominal poses are taken as exact
  int max_iterations = 20;
};

struct MultiPoseResult {
  MethodResult method;  ///< method "multi-pose"; raw == canonical; 1-sigma uncertainties
  std::array<std::optional<double>, 3> accel_bias_ug;  ///< sensor x, y, z
  std::array<std::optional<double>, 3> accel_bias_sigma_ug;
  std::array<std::optional<double>, 2> base_tilt_deg;  ///< about north, about east
  std::array<std::optional<double>, 2> base_tilt_sigma_deg;
  std::vector<std::string> unobservable;  ///< e.g. {"yaw", "accel_bias_z"}
  /// Covariance of (m_x, m_y, m_z, beta_x, beta_y, beta_z, tau_N, tau_E), rad^2; rows and
  /// columns of parameters not estimated are zero.
  Eigen::Matrix<double, 8, 8> covariance = Eigen::Matrix<double, 8, 8>::Zero();
  double rms_residual_deg = 0;  ///< over level and heading residual components
  double sigma0 = 0;            ///< sqrt(chi^2 / dof) (0 when dof = 0)
  int iterations = 0;
  std::size_t residuals = 0;  ///< number of scalar residuals
};

/// Names of the 8 parameters, in covariance order: roll, pitch, yaw, accel_bias_x,
/// accel_bias_y, accel_bias_z, base_tilt_north, base_tilt_east.
const std::array<std::string, 8>& multipose_parameter_names();

/// Errc::invalid_argument: fewer than 2 poses, a non-finite input, sigma <= 0.
rig::Result<MultiPoseResult> estimate_multipose(const std::vector<PoseObservation>& poses,
                                                const MultiPoseOptions& options = {});

}  // namespace rig::math
