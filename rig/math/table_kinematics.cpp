#include "rig/math/table_kinematics.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

namespace rig::math {
namespace {

constexpr double kDefaultTwoAxisToleranceDeg = 0.1;

Eigen::Matrix3d fixture_dcm(const TableGeometry& g) {
  return dcm_from_euler(g.fixture_error);
}

AxisAngles normalised(const AxisAngles& a) {
  return {wrap_180(a.inner_deg), a.middle_deg, wrap_360(a.outer_deg)};
}

// Gauss-Newton on the full model (non-orthogonalities included) from a starting guess.
AxisAngles refine(const TableGeometry& g, const Eigen::Matrix3d& target, AxisAngles start) {
  const Eigen::Quaterniond q_target = quaternion_from_dcm(target);
  const int n = g.axes == 2 ? 2 : 3;
  auto residual = [&](const AxisAngles& a) {
    return rotation_vector(q_target.conjugate() * housing_quaternion(g, a));
  };
  auto with = [&](AxisAngles a, int k, double delta_deg) {
    if (k == 0) a.inner_deg += delta_deg;
    if (k == 1) a.outer_deg += delta_deg;
    if (k == 2) a.middle_deg += delta_deg;
    return a;
  };
  for (int iteration = 0; iteration < 8; ++iteration) {
    const Eigen::Vector3d r = residual(start);
    if (r.norm() < 1e-14) break;
    Eigen::MatrixXd jac(3, n);
    const double h = 1e-6;
    for (int k = 0; k < n; ++k)
      jac.col(k) = (residual(with(start, k, h)) - residual(with(start, k, -h))) / (2 * h);
    const Eigen::VectorXd step = jac.completeOrthogonalDecomposition().solve(-r);
    for (int k = 0; k < n; ++k)
      start = with(start, k, step(k));
  }
  return start;
}

}  // namespace

Eigen::Matrix3d base_attitude(const TableGeometry& g) {
  return dcm_from_euler({g.base_tilt_roll_deg, g.base_tilt_pitch_deg, g.base_azimuth_deg});
}

Eigen::Matrix3d housing_attitude(const TableGeometry& g, const AxisAngles& reported) {
  const double inner = deg_to_rad(reported.inner_deg + g.encoder_offset_deg.inner_deg);
  const double outer = deg_to_rad(reported.outer_deg + g.encoder_offset_deg.outer_deg);
  const Eigen::Matrix3d e_im = rot_z(deg_to_rad(g.inner_middle_nonorthogonality_deg));
  const Eigen::Matrix3d a_inner = e_im * rot_x(inner) * e_im.transpose();
  Eigen::Matrix3d a_middle = Eigen::Matrix3d::Identity();
  if (g.axes != 2) {
    const double middle = deg_to_rad(reported.middle_deg + g.encoder_offset_deg.middle_deg);
    const Eigen::Matrix3d e_mo = rot_x(deg_to_rad(g.middle_outer_nonorthogonality_deg));
    a_middle = e_mo * rot_y(middle) * e_mo.transpose();
  }
  return base_attitude(g) * rot_z(outer) * a_middle * a_inner * fixture_dcm(g);
}

Eigen::Quaterniond housing_quaternion(const TableGeometry& g, const AxisAngles& reported) {
  return quaternion_from_dcm(housing_attitude(g, reported));
}

rig::Result<AxisAngles> axes_for_housing_attitude(const TableGeometry& g,
                                                  const Eigen::Matrix3d& c_box_n) {
  return axes_for_housing_attitude(g, c_box_n, kDefaultTwoAxisToleranceDeg);
}

rig::Result<AxisAngles> axes_for_housing_attitude(const TableGeometry& g,
                                                  const Eigen::Matrix3d& c_box_n,
                                                  double two_axis_tolerance_deg) {
  if (g.axes != 2 && g.axes != 3)
    return rig::Error(rig::Errc::invalid_argument,
                      "table geometry has " + std::to_string(g.axes) + " axes; give 2 or 3");
  if (!c_box_n.allFinite())
    return rig::Error(rig::Errc::invalid_argument, "housing attitude has NaN or infinite terms");
  // Re-orthonormalise so that a slightly noisy matrix still has a clean inverse.
  const Eigen::Matrix3d target = quaternion_from_dcm(c_box_n).toRotationMatrix();
  const Eigen::Matrix3d gimbal = base_attitude(g).transpose() * target * fixture_dcm(g).transpose();
  const Euler e = euler_from_dcm(gimbal);  // (inner, middle, outer) true angles
  const AxisAngles& off = g.encoder_offset_deg;

  AxisAngles reported;
  if (g.axes == 2) {
    if (std::abs(e.pitch_deg) > two_axis_tolerance_deg) {
      char text[160];
      std::snprintf(text, sizeof text,
                    "pose needs the middle axis at %.3f deg; a 2-axis table cannot reach it "
                    "(tolerance %g deg)",
                    e.pitch_deg, two_axis_tolerance_deg);
      return rig::Error(rig::Errc::out_of_range, text);
    }
    reported = {e.roll_deg - off.inner_deg, 0.0, e.heading_deg - off.outer_deg};
  } else {
    double inner_true = e.roll_deg;
    double outer_true = e.heading_deg;
    if (std::abs(e.pitch_deg) == 90.0) {
      // Gimbal lock: euler_from_dcm put the vertical rotation into heading with roll = 0.
      // Choose reported inner = 0 and move the rest to the outer axis.
      inner_true = off.inner_deg;
      outer_true += e.pitch_deg > 0 ? inner_true : -inner_true;
    }
    reported = {inner_true - off.inner_deg, e.pitch_deg - off.middle_deg,
                outer_true - off.outer_deg};
  }
  const bool skewed = g.inner_middle_nonorthogonality_deg != 0 ||
                      (g.axes == 3 && g.middle_outer_nonorthogonality_deg != 0);
  if (skewed) reported = refine(g, target, reported);
  return normalised(reported);
}

RotationAxis rotation_axis(const TableGeometry& g, const AxisAngles& at, int axis) {
  constexpr double kStepDeg = 1e-3;
  AxisAngles turned = at;
  double* angle[3] = {&turned.inner_deg, &turned.middle_deg, &turned.outer_deg};
  *angle[std::clamp(axis, 0, 2)] += kStepDeg;
  const Eigen::Matrix3d c0 = housing_attitude(g, at), c1 = housing_attitude(g, turned);
  // C1 = R_n C0 = C0 R_box: R_n turns about the axis in N, R_box about it in the housing.
  const Eigen::AngleAxisd in_n(Eigen::Matrix3d(c1 * c0.transpose()));
  const Eigen::AngleAxisd in_box(Eigen::Matrix3d(c0.transpose() * c1));
  RotationAxis r;
  r.n = in_n.axis() * (in_n.angle() >= 0 ? 1.0 : -1.0);
  r.box = in_box.axis() * (in_box.angle() >= 0 ? 1.0 : -1.0);
  return r;
}

}  // namespace rig::math
