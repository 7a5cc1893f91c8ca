#include "rig/math/compensation.hpp"

namespace rig::math {

Eigen::Matrix3d compensate(const Eigen::Matrix3d& c_b_n, const Euler& misalignment) {
  return c_b_n * dcm_from_euler(misalignment);
}

Eigen::Quaterniond compensate(const Eigen::Quaterniond& q_b_n, const Euler& misalignment) {
  return canonical(q_b_n.normalized() * quaternion_from_euler(misalignment));
}

Euler compensate(const Euler& measured, const Euler& misalignment) {
  return euler_from_dcm(compensate(dcm_from_euler(measured), misalignment));
}

Eigen::Matrix3d uncompensate(const Eigen::Matrix3d& c_box_n, const Euler& misalignment) {
  return c_box_n * dcm_from_euler(misalignment).transpose();
}

Euler uncompensate(const Euler& compensated, const Euler& misalignment) {
  return euler_from_dcm(uncompensate(dcm_from_euler(compensated), misalignment));
}

}  // namespace rig::math
