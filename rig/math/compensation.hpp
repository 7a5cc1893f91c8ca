#pragma once
// Compensation of the INS output with the canonical misalignment (docs/methods.md §2).
//
// m = Euler321(C_box^b). The INS compensates with C_box^N = C_b^N * C_box^b and then reports
// the housing's attitude instead of the sensor's. The inverse recovers the sensor's attitude
// from a compensated one: C_b^N = C_box^N * (C_box^b)^T.
//
// Worked example:
//
//   using namespace rig::math;
//   const Euler m{0.1, -0.05, 0.2};                          // canonical misalignment
//   Euler housing = compensate(Euler{179.9, 0.05, 0.2}, m);   // what the INS reports after
//   Euler sensor = uncompensate(housing, m);                  // back to {179.9, 0.05, 0.2}
//   // The rule that pins the sign: compensate(C_b^N, method1_rate_table(P, C_b^N).m) == P.
#include <Eigen/Geometry>

#include "rig/math/attitude.hpp"

namespace rig::math {

/// C_box^N = C_b^N * C_box^b with C_box^b = dcm_from_euler(misalignment).
Eigen::Matrix3d compensate(const Eigen::Matrix3d& c_b_n, const Euler& misalignment);
Eigen::Quaterniond compensate(const Eigen::Quaterniond& q_b_n, const Euler& misalignment);
/// Euler in, Euler out (ranges as euler_from_dcm; any input range accepted).
Euler compensate(const Euler& measured, const Euler& misalignment);

/// C_b^N = C_box^N * (C_box^b)^T: the inverse of compensate.
Eigen::Matrix3d uncompensate(const Eigen::Matrix3d& c_box_n, const Euler& misalignment);
Euler uncompensate(const Euler& compensated, const Euler& misalignment);

}  // namespace rig::math
