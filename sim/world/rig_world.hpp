#pragma once
// What the simulated INS needs to know about the rest of the simulated rig: the true attitude of
// the housing (from the table's true kinematics, errors included), whether it is moving, and
// whether the relay powers the INS. The table simulation implements the first two, the relay
// simulation the third; the INS node only reads them. All methods are thread-safe (the Modbus
// server runs on its own thread, the CAN side on the Asio loop).
//
// Worked example (inside the INS model's step):
//
//   const Eigen::Quaterniond c_box_n = world.true_housing_attitude();   // C_box^N, truth
//   if (world.housing_moving()) restart_alignment();
//   if (!world.ins_powered()) power_off();
#include <Eigen/Geometry>

namespace rig::sim {

class HousingMotion {
 public:
  virtual ~HousingMotion() = default;
  /// True C_box^N now: base survey error, axis errors, encoder offsets and fixture error included.
  virtual Eigen::Quaterniond true_housing_attitude() const = 0;
  /// True angular rate of the housing with respect to N, in housing axes, rad/s.
  virtual Eigen::Vector3d true_housing_rate() const = 0;
  /// Any axis moving (rate above a small threshold).
  virtual bool housing_moving() const = 0;
};

class InsPowerLine {
 public:
  virtual ~InsPowerLine() = default;
  virtual bool ins_powered() const = 0;
};

}  // namespace rig::sim
