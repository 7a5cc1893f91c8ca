#pragma once
// Means of the raw IMU stream over a window (docs/methods.md §8): what a static position or a
// whole-revolution run of the calibration averages.
//
// The INS streams running totals of angle and velocity (docs/icd.md §B, raw IMU set): the mean
// angular rate over a window is the difference of the angle totals of its last and first sample
// over the difference of their times, whatever samples were lost in between. A break in the
// stream (a gap too long to unwrap the totals, a reboot) starts a new segment; the window's mean
// is then the sum of the segments' increments over the sum of their durations.
//
// The standard error of the mean comes from batch means (batch_means.hpp) of the per-interval
// rates (increment / interval), which holds for correlated noise too (the totals' quantisation
// carries its remainder from sample to sample, so neighbouring increments are anti-correlated).
// The standard deviation of those per-interval rates (Welford's update) says how noisy one
// sample was: at 200 Hz it is the ARW or VRW times sqrt(200 Hz), plus the quantisation.
//
// Worked example:
//
//   rig::math::ImuWindow w;
//   for (const auto& s : samples)   // time (s), totals (rad, m/s), sensor axes
//     w.add(s.time_s, s.angle_rad, s.velocity_mps, s.continuous);
//   if (auto m = w.mean()) {
//     m->angular_rate;          // rad/s
//     m->angular_rate_sigma;    // nullopt below 16 intervals
//     m->angular_rate_std;      // of the per-interval rates; nullopt below 2 intervals
//   }
#include <Eigen/Core>
#include <cstddef>
#include <optional>

#include "rig/math/batch_means.hpp"

namespace rig::math {

struct ImuMean {
  Eigen::Vector3d angular_rate = Eigen::Vector3d::Zero();    ///< rad/s
  Eigen::Vector3d specific_force = Eigen::Vector3d::Zero();  ///< m/s^2
  std::optional<Eigen::Vector3d> angular_rate_sigma;         ///< standard error of the mean
  std::optional<Eigen::Vector3d> specific_force_sigma;
  /// Standard deviation of the per-interval rates and forces (one sample's noise).
  std::optional<Eigen::Vector3d> angular_rate_std;
  std::optional<Eigen::Vector3d> specific_force_std;
  double duration_s = 0;      ///< covered by increments
  std::size_t intervals = 0;  ///< increments averaged
};

class ImuWindow {
 public:
  /// One sample. `continuous` = it follows the previous sample without a break; the first sample
  /// of a window and every sample after a break start a segment. A sample not later than the
  /// previous one in its segment is ignored.
  void add(double time_s, const Eigen::Vector3d& angle_rad, const Eigen::Vector3d& velocity_mps,
           bool continuous = true);
  /// Null until some segment has two samples.
  std::optional<ImuMean> mean() const;
  std::size_t segments() const { return segments_; }
  /// The time the increments cover so far (what mean()->duration_s will say), s.
  double duration_s() const { return time_sum_; }

 private:
  bool have_last_ = false;
  double last_time_ = 0;
  Eigen::Vector3d last_angle_ = Eigen::Vector3d::Zero(), last_velocity_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d angle_sum_ = Eigen::Vector3d::Zero(), velocity_sum_ = Eigen::Vector3d::Zero();
  double time_sum_ = 0;
  std::size_t intervals_ = 0, segments_ = 0;
  BatchMeans rates_, forces_;
  // Welford: running mean and sum of squared deviations of the per-interval values.
  Eigen::Vector3d rate_mean_ = Eigen::Vector3d::Zero(), rate_m2_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d force_mean_ = Eigen::Vector3d::Zero(), force_m2_ = Eigen::Vector3d::Zero();
};

}  // namespace rig::math
