#include "rig/math/methods.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <utility>

#include "rig/base/number_text.hpp"

namespace rig::math {
namespace {

double circular_mean_deg(double a, double b) {
  return wrap_180(b + angle_difference(a, b) / 2);
}

double sq(double v) {
  return v * v;
}

// 1-sigma of the second-order term value * yaw (rad * deg) that the level reversal neglects, with
// the yaw uniform inside +-limit (header, "second order").
double unobserved_coupling_deg(double value_deg, double limit_deg) {
  return std::abs(deg_to_rad(wrap_180(value_deg))) * limit_deg / std::sqrt(3.0);
}

}  // namespace

double ReadingUncertainty::level_deg() const {
  return std::hypot(level_bias_deg, level_noise_deg);
}
double ReadingUncertainty::heading_deg() const {
  return std::hypot(heading_bias_deg, heading_noise_deg);
}

ReadingUncertainty reading_uncertainty(const SensorSpec& s) {
  const double lat = deg_to_rad(s.latitude_deg);
  const double horizontal_rate_dph = kEarthRateDegPerHour * std::cos(lat);
  const double samples = std::max(1.0, s.sample_rate_hz * s.capture_s);
  const double output_noise = s.attitude_noise_deg / std::sqrt(samples);
  ReadingUncertainty u;
  u.level_bias_deg = rad_to_deg(s.accel_bias_ug * 1e-6);
  const double accel_noise_rad = s.accel_noise_ug_rthz * 1e-6 / std::sqrt(s.alignment_s);
  u.averaging_noise_deg = output_noise;
  u.level_noise_deg = std::hypot(output_noise, rad_to_deg(accel_noise_rad));
  u.heading_bias_deg = std::hypot(rad_to_deg(s.gyro_bias_dph / horizontal_rate_dph),
                                  rad_to_deg(s.accel_bias_ug * 1e-6 * std::tan(lat)));
  // ARW deg/sqrt(h) over the alignment time gives a rate error in deg/h.
  const double rate_noise_dph = s.gyro_arw_deg_rthr / std::sqrt(s.alignment_s / 3600.0);
  u.heading_noise_deg = std::hypot(output_noise, rad_to_deg(rate_noise_dph / horizontal_rate_dph));
  return u;
}

double SensorSpec::table_mount_deg() const {
  return std::min(table_mount_sigma_deg.value_or(table_pose_sigma_deg), table_pose_sigma_deg);
}

double SensorSpec::table_per_pose_deg() const {
  return std::sqrt(std::max(0.0, sq(table_pose_sigma_deg) - sq(table_mount_deg())));
}

MethodResult method1_rate_table(const Eigen::Matrix3d& c_box_n, const Eigen::Matrix3d& c_b_n,
                                const SensorSpec& spec) {
  const Euler m = euler_from_dcm(c_b_n.transpose() * c_box_n);
  MethodResult r;
  r.method = "rate-table";
  r.misalignment_deg = {m.roll_deg, m.pitch_deg, wrap_180(m.heading_deg)};
  r.raw_deg = r.misalignment_deg;
  const ReadingUncertainty u = reading_uncertainty(spec);
  const Eigen::Vector3d nav_var(sq(u.level_deg()), sq(u.level_deg()), sq(u.heading_deg()));
  const Eigen::Matrix3d cov = c_box_n.transpose() * nav_var.asDiagonal() * c_box_n +
                              sq(spec.table_pose_sigma_deg) * Eigen::Matrix3d::Identity();
  r.uncertainty_deg = {std::sqrt(cov(0, 0)), std::sqrt(cov(1, 1)), std::sqrt(cov(2, 2))};
  return r;
}

MethodResult method2_level_reversal(const Euler& a, const Euler& b, const SensorSpec& spec,
                                    double unobserved_limit_deg) {
  const ReadingUncertainty u = reading_uncertainty(spec);
  MethodResult r;
  r.method = "level-reversal";
  const double raw_roll = circular_mean_deg(a.roll_deg, b.roll_deg);
  const double raw_pitch = (a.pitch_deg + b.pitch_deg) / 2;
  r.raw_deg = {raw_roll, raw_pitch, std::nullopt};
  r.misalignment_deg = {-raw_roll, -raw_pitch, std::nullopt};
  const double sigma =
      std::sqrt(sq(u.level_bias_deg) + sq(u.level_noise_deg) / 2 + sq(spec.table_pose_sigma_deg));
  r.uncertainty_deg = {std::hypot(sigma, unobserved_coupling_deg(raw_pitch, unobserved_limit_deg)),
                       std::hypot(sigma, unobserved_coupling_deg(raw_roll, unobserved_limit_deg)),
                       std::nullopt};
  const double tilt_sigma = u.level_noise_deg / std::sqrt(2.0);
  r.extra = {{"plate_tilt_roll_deg", angle_difference(a.roll_deg, b.roll_deg) / 2, tilt_sigma},
             {"plate_tilt_pitch_deg", (a.pitch_deg - b.pitch_deg) / 2, tilt_sigma}};
  return r;
}

MethodResult method3_standing_reversal(const Eigen::Quaterniond& before,
                                       const Eigen::Quaterniond& after, bool x_up,
                                       const SensorSpec& spec) {
  auto elevation = [](const Eigen::Quaterniond& q) {
    const Eigen::Matrix3d c = q.normalized().toRotationMatrix();
    return rad_to_deg(std::asin(std::clamp(-c(2, 1), -1.0, 1.0)));
  };
  const double ea = elevation(before), eb = elevation(after);
  const double sign = x_up ? 1.0 : -1.0;
  const double yaw = sign * (ea + eb) / 2;
  const ReadingUncertainty u = reading_uncertainty(spec);
  MethodResult r;
  r.method = "standing-reversal";
  r.misalignment_deg = {std::nullopt, std::nullopt, yaw};
  r.raw_deg = {std::nullopt, std::nullopt, -yaw};
  r.uncertainty_deg = {
      std::nullopt, std::nullopt,
      std::sqrt(sq(u.level_bias_deg) + sq(u.level_noise_deg) / 2 + sq(spec.table_pose_sigma_deg))};
  r.extra = {{"plate_tilt_deg", sign * (ea - eb) / 2, u.level_noise_deg / std::sqrt(2.0)}};
  return r;
}

MethodResult method4_roll_reversal(const Euler& a, const Euler& b, const SensorSpec& spec,
                                   const Method4Readings& readings) {
  const double carrier_pitch = (a.pitch_deg + b.pitch_deg) / 2;
  const double p = (a.pitch_deg - b.pitch_deg) / 2;
  const double h =
      angle_difference(a.heading_deg, b.heading_deg) / 2 * std::cos(deg_to_rad(carrier_pitch));
  // A roll of 180 + e (by hand: the INS reads both rolls) turns the misalignment's pitch and yaw
  // by e too: (a - b) = R(r_a) (I + R(e)) raw = 2 cos(e/2) R(r_a + e/2) raw. On the table e is 0.
  const double e = deg_to_rad(wrap_180(b.roll_deg - a.roll_deg - 180));
  const double r0 = deg_to_rad(a.roll_deg) + e / 2;
  const double scale = 1 / std::cos(e / 2);
  const double raw_pitch = (p * std::cos(r0) + h * std::sin(r0)) * scale;
  const double raw_yaw = (-p * std::sin(r0) + h * std::cos(r0)) * scale;
  const ReadingUncertainty u = reading_uncertainty(spec);
  const double x_east = std::sin(deg_to_rad(a.heading_deg)) * std::cos(deg_to_rad(a.pitch_deg));
  MethodResult r;
  r.method = "roll-reversal";
  r.raw_deg = {std::nullopt, raw_pitch, raw_yaw};
  r.misalignment_deg = {std::nullopt, -raw_pitch, -raw_yaw};
  double pitch_sigma = u.level_noise_deg / std::sqrt(2.0);
  double yaw_sigma = std::sqrt(sq(u.heading_bias_deg) * std::max(0.0, 1 - sq(x_east)) +
                               sq(u.heading_noise_deg) / 2);
  if (readings.same_alignment && std::isfinite(readings.seconds_apart)) {
    // One alignment: its attitude error is common and cancels; each reading keeps its averaging
    // noise, and the INS drifts between them (half of the difference enters (a-b)/2).
    const double hours = std::abs(readings.seconds_apart) / 3600;
    const double drift_sq = sq(spec.gyro_bias_dph * hours) + sq(spec.gyro_arw_deg_rthr) * hours;
    pitch_sigma = yaw_sigma = std::sqrt(sq(u.averaging_noise_deg) / 2 + drift_sq / 4);
  }
  const double c = std::abs(std::cos(r0)), s = std::abs(std::sin(r0));
  // Rolling about the inner axis cancels everything below it; the mount rides along.
  const double table = spec.table_mount_deg();
  r.uncertainty_deg = {std::nullopt, std::sqrt(sq(c * pitch_sigma) + sq(s * yaw_sigma) + sq(table)),
                       std::sqrt(sq(s * pitch_sigma) + sq(c * yaw_sigma) + sq(table))};
  r.extra = {{"carrier_pitch_deg", carrier_pitch, u.level_deg() / std::sqrt(2.0)},
             {"carrier_heading_deg", wrap_360(circular_mean_deg(a.heading_deg, b.heading_deg)),
              u.heading_deg() / std::sqrt(2.0)}};
  return r;
}

double VerticalTurn::leak_deg() const {
  return axis_tilt_deg * std::sin(deg_to_rad(turn_error_deg) / 2);
}

VerticalTurn vertical_turn(const Eigen::Matrix3d& before, const Eigen::Matrix3d& after) {
  const Eigen::Vector3d rv = rotation_vector(quaternion_from_dcm(after * before.transpose()));
  VerticalTurn t;
  t.turn_error_deg = 180 - rad_to_deg(rv.norm());
  if (rv.norm() > 1e-12)
    t.axis_tilt_deg = rad_to_deg(std::acos(std::min(1.0, std::abs(rv.normalized().z()))));
  return t;
}

ReversalCheck check_reversal(ReversalAxis axis, const Eigen::Matrix3d& before,
                             const Eigen::Matrix3d& after) {
  ReversalCheck check;
  Eigen::Matrix3d relative, ideal;
  if (axis == ReversalAxis::vertical) {
    relative = after * before.transpose();
    ideal = rot_z(kPi);
  } else {
    relative = before.transpose() * after;
    ideal = rot_x(kPi);
  }
  check.deviation_deg = rotation_angle_deg(relative, ideal);
  const Eigen::Vector3d rv = rotation_vector(quaternion_from_dcm(relative));
  const double angle = rad_to_deg(rv.norm());
  const Eigen::Vector3d reference =
      axis == ReversalAxis::vertical ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d::UnitX();
  const double axis_off =
      rv.norm() > 1e-12
          ? rad_to_deg(std::acos(std::min(1.0, std::abs(rv.normalized().dot(reference)))))
          : 90.0;
  const std::string about = axis == ReversalAxis::vertical ? "the vertical" : "the housing x axis";
  check.description = "readings are " + number_text::fixed(angle, 3) + " deg apart about an axis " +
                      number_text::fixed(axis_off, 3) + " deg from " + about + " (" +
                      number_text::fixed(check.deviation_deg, 3) +
                      " deg from a 180 deg turn about " + about + ")";
  return check;
}

ReversalVerdict classify_reversal(const ReversalCheck& check, double warn_deg, double refuse_deg) {
  if (!(check.deviation_deg <= refuse_deg)) return ReversalVerdict::refuse;
  if (check.deviation_deg > warn_deg) return ReversalVerdict::warn;
  return ReversalVerdict::ok;
}

double x_off_vertical_deg(const Eigen::Matrix3d& c) {
  return rad_to_deg(std::atan2(std::hypot(c(0, 0), c(1, 0)), std::abs(c(2, 0))));
}

rig::Result<void> check_misalignment_limit(const AxisValues& m, double limit_deg) {
  const std::pair<const char*, const std::optional<double>*> axes[] = {
      {"roll", &m.roll}, {"pitch", &m.pitch}, {"yaw", &m.yaw}};
  for (const auto& [name, value] : axes) {
    if (!value->has_value()) continue;
    if (!(std::abs(**value) <= limit_deg)) {
      char text[200];
      std::snprintf(text, sizeof text,
                    "%s misalignment %.3f deg exceeds the limit of %g deg: a mounting fault, not "
                    "a misalignment to compensate",
                    name, **value, limit_deg);
      return rig::Error(rig::Errc::out_of_range, text);
    }
  }
  return rig::ok();
}

}  // namespace rig::math
