#include "sim/ins/error_model.hpp"

#include <algorithm>
#include <cmath>

#include "rig/math/attitude.hpp"

namespace rig::sim::ins_model {

Eigen::Vector3d level_error(const Eigen::Matrix3d& c_b_n, const Eigen::Vector3d& accel_bias) {
  const Eigen::Vector3d df = c_b_n * accel_bias;
  return {-df.y() / gravity, df.x() / gravity, 0.0};
}

double gyrocompass_heading_error(const Eigen::Matrix3d& c_b_n, const Eigen::Vector3d& gyro_bias,
                                 const Eigen::Vector3d& accel_bias, double latitude_deg,
                                 bool east_accel_term) {
  const double lat = math::deg_to_rad(std::clamp(latitude_deg, -89.0, 89.0));
  const double b_ge = (c_b_n * gyro_bias).y();
  double phi_d = -b_ge / (earth_rate * std::cos(lat));
  if (east_accel_term) phi_d += (c_b_n * accel_bias).y() / gravity * std::tan(lat);
  return phi_d;
}

Eigen::Matrix3d apply_error(const Eigen::Vector3d& phi, const Eigen::Matrix3d& c_b_n) {
  return math::quaternion_from_rotation_vector(phi).toRotationMatrix() * c_b_n;
}

Eigen::Matrix3d c_box_b(const Eigen::Vector3d& m) {
  return math::dcm_from_euler({m.x(), m.y(), m.z()});
}

}  // namespace rig::sim::ins_model
