#include "rig/math/attitude.hpp"

#include <cmath>

namespace rig::math {

Eigen::Matrix3d rot_x(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Eigen::Matrix3d m;
  m << 1, 0, 0, 0, c, -s, 0, s, c;
  return m;
}

Eigen::Matrix3d rot_y(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Eigen::Matrix3d m;
  m << c, 0, s, 0, 1, 0, -s, 0, c;
  return m;
}

Eigen::Matrix3d rot_z(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Eigen::Matrix3d m;
  m << c, -s, 0, s, c, 0, 0, 0, 1;
  return m;
}

double wrap_180(double deg) {
  double w = std::fmod(deg, 360.0);  // (-360, 360)
  if (w > 180.0) w -= 360.0;
  if (w <= -180.0) w += 360.0;
  return w;
}

double wrap_360(double deg) {
  double w = std::fmod(deg, 360.0);
  if (w < 0) w += 360.0;
  if (w >= 360.0) w -= 360.0;  // -1e-17 + 360 rounds to 360
  return w;
}

double angle_difference(double a_deg, double b_deg) {
  return wrap_180(a_deg - b_deg);
}

Eigen::Matrix3d dcm_from_euler(const Euler& e) {
  return rot_z(deg_to_rad(e.heading_deg)) * rot_y(deg_to_rad(e.pitch_deg)) *
         rot_x(deg_to_rad(e.roll_deg));
}

Euler euler_from_dcm(const Eigen::Matrix3d& c) {
  const double horizontal = std::hypot(c(0, 0), c(1, 0));  // cos(pitch)
  Euler e;
  e.pitch_deg = rad_to_deg(std::atan2(-c(2, 0), horizontal));
  if (horizontal < 2e-9) {
    // Gimbal lock: only heading -+ roll is defined. Put all of it into heading (roll = 0):
    // with roll = 0, C = Rz(h) Ry(p), whose first column of the y row and second row give h.
    e.pitch_deg = c(2, 0) < 0 ? 90.0 : -90.0;
    e.roll_deg = 0.0;
    e.heading_deg = wrap_360(rad_to_deg(std::atan2(-c(0, 1), c(1, 1))));
    return e;
  }
  e.roll_deg = wrap_180(rad_to_deg(std::atan2(c(2, 1), c(2, 2))));
  e.heading_deg = wrap_360(rad_to_deg(std::atan2(c(1, 0), c(0, 0))));
  return e;
}

Eigen::Quaterniond canonical(const Eigen::Quaterniond& q) {
  Eigen::Quaterniond n = q.normalized();
  if (n.w() < 0) n.coeffs() = -n.coeffs();
  return n;
}

Eigen::Quaterniond quaternion_from_dcm(const Eigen::Matrix3d& c) {
  return canonical(Eigen::Quaterniond(c));
}

Eigen::Quaterniond quaternion_from_euler(const Euler& e) {
  const Eigen::Quaterniond q =
      Eigen::AngleAxisd(deg_to_rad(e.heading_deg), Eigen::Vector3d::UnitZ()) *
      Eigen::AngleAxisd(deg_to_rad(e.pitch_deg), Eigen::Vector3d::UnitY()) *
      Eigen::AngleAxisd(deg_to_rad(e.roll_deg), Eigen::Vector3d::UnitX());
  return canonical(q);
}

Euler euler_from_quaternion(const Eigen::Quaterniond& q) {
  return euler_from_dcm(q.normalized().toRotationMatrix());
}

Eigen::Vector3d rotation_vector(const Eigen::Quaterniond& q) {
  const Eigen::Quaterniond c = canonical(q);
  const double s = c.vec().norm();
  if (s < 1e-300) return Eigen::Vector3d::Zero();
  const double angle = 2.0 * std::atan2(s, c.w());  // [0, pi]
  return c.vec() * (angle / s);
}

Eigen::Quaterniond quaternion_from_rotation_vector(const Eigen::Vector3d& rv) {
  const double angle = rv.norm();
  if (angle < 1e-300) return Eigen::Quaterniond::Identity();
  return canonical(Eigen::Quaterniond(Eigen::AngleAxisd(angle, rv / angle)));
}

double rotation_angle_deg(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  const Eigen::Quaterniond d = canonical(a.normalized().conjugate() * b.normalized());
  return rad_to_deg(2.0 * std::atan2(d.vec().norm(), d.w()));
}

double rotation_angle_deg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return rotation_angle_deg(quaternion_from_dcm(a), quaternion_from_dcm(b));
}

Eigen::Matrix3d skew(const Eigen::Vector3d& a) {
  Eigen::Matrix3d m;
  m << 0, -a.z(), a.y(), a.z(), 0, -a.x(), -a.y(), a.x(), 0;
  return m;
}

}  // namespace rig::math
