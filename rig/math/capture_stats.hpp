#pragma once
// Statistics of a capture: the mean attitude of N quaternion samples on SO(3) and its spread.
//
// Mean: the eigenvector quaternion mean (Markley et al. 2007): the unit eigenvector of
// M = sum q_i q_i^T (4x4) with the largest eigenvalue. It ignores the q/-q sign of each sample,
// so captures straddling roll +-180, heading 0/360 or sitting at pitch 90 average correctly
// (roll 179.99 and -179.99 average to 180, never 0).
//
// Spread: each sample's deviation from the mean is the rotation vector of q_mean^-1 * q_i, in
// the mean's body axes, degrees. `std_deg` is the per-axis standard deviation of those vectors
// (population, divided by N), `max_deviation_deg` the largest deviation angle.
//
// Precision of the mean: `mean_sigma_deg` is the per-axis standard error of the mean (1 sigma,
// same axes as std_deg), estimated by batch means (batch_means.hpp) over the deviation vectors in
// sample order, because the INS's samples are correlated and std_deg / sqrt(N) would claim too
// much. Unset with fewer than 16 samples. Deviations are rotation vectors, so a capture across
// heading 0/360 or roll +-180 has no jump in them.
//
// Two ways to get them:
// - summarize(samples): two passes over stored samples; exact.
// - CaptureAccumulator: O(1) memory and O(1) per add(), for 10,000+ samples. It keeps the 4x4
//   sum for the mean, and for the spread the sums of d_i and d_i d_i^T, where d_i is the
//   rotation vector of q_ref^-1 * q_i relative to a REFERENCE attitude q_ref (small and well
//   scaled, unlike raw Euler angles or quaternion components). The reference is the eigen mean
//   of the first 64 samples (kept until then; fewer than 64 samples are summarised exactly), so
//   one odd first sample does not become the reference. finish() corrects the sums to the
//   mean: covariance about the mean = S2/N - dbar dbar^T, rotated from the reference's axes into
//   the mean's axes (and so is the batch-means covariance of the mean, fed the same d_i). This is
//   exact to first order in the spread; the error is of order |spread| * |q_ref - q_mean| (BCH), a
//   few 1e-8 deg for a 0.01 deg capture. max_deviation_deg is evaluated on 26 kept "extreme"
//   samples: for each of 13 directions u (the cube's 3 face, 6 edge and 4 corner directions) the
//   samples with the largest and the smallest u . d_i. Every direction lies within 27.6 deg of one
//   of those 26, so the streaming value is between cos(27.6 deg) = 0.88x and 1x the exact one (for
//   noise clouds it is usually within a few percent). Use summarize() where the exact value
//   matters.
//
// Worked example:
//
//   rig::math::CaptureAccumulator acc;
//   for (const auto& sample : stream) acc.add(sample.q_b_n);
//   auto stats = acc.finish();         // Errc::invalid_argument if no samples were added
//   if (!stats) return stats.error();
//   Euler mean = euler_from_quaternion(stats->mean);   // averaged C_b^N for method 1
//   // stats->std_deg.x() is the roll-axis noise, stats->count the sample count,
//   // stats->mean_sigma_deg->x() how well the roll axis of the mean is known
#include <Eigen/Geometry>
#include <array>
#include <cstddef>
#include <optional>
#include <vector>

#include "rig/base/result.hpp"
#include "rig/math/batch_means.hpp"

namespace rig::math {

struct CaptureStats {
  Eigen::Quaterniond mean = Eigen::Quaterniond::Identity();  ///< canonical (w >= 0)
  double max_deviation_deg = 0;  ///< largest angle between a sample and the mean
  Eigen::Vector3d std_deg = Eigen::Vector3d::Zero();  ///< per body axis (x, y, z) of the mean
  std::size_t count = 0;
  /// Standard error of the mean per body axis (batch means); unset below 16 samples.
  std::optional<Eigen::Vector3d> mean_sigma_deg;
};

/// Exact two-pass statistics. Errc::invalid_argument for an empty vector or a sample with a
/// zero or non-finite norm (the message gives its index). Samples need not be normalised.
///   summarize({quaternion_from_euler({179.99, 0, 0}), quaternion_from_euler({-179.99, 0, 0})})
///   -> mean = roll 180, max_deviation_deg = 0.01, std_deg = (0.01, 0, 0), count = 2,
///      mean_sigma_deg unset (fewer than 16 samples)
rig::Result<CaptureStats> summarize(const std::vector<Eigen::Quaterniond>& samples);

/// Streaming statistics (see above for the method and its accuracy).
class CaptureAccumulator {
 public:
  /// Adds one sample. Returns Errc::invalid_argument (and ignores the sample) if its norm is
  /// zero or not finite.
  rig::Result<void> add(const Eigen::Quaterniond& q);
  std::size_t count() const { return count_; }
  /// The statistics so far; Errc::invalid_argument if nothing was added. May be called again
  /// after more add()s.
  rig::Result<CaptureStats> finish() const;
  void reset() { *this = CaptureAccumulator(); }

 private:
  static constexpr int kDirections = 13;
  static constexpr std::size_t kWarmup = 64;
  void accumulate(const Eigen::Quaterniond& q);
  std::vector<Eigen::Quaterniond> warmup_;  ///< the first kWarmup samples, until the reference
  bool referenced_ = false;
  bool seeded_ = false;  ///< extremes hold a sample
  Eigen::Matrix4d m_ = Eigen::Matrix4d::Zero();
  Eigen::Quaterniond reference_ = Eigen::Quaterniond::Identity();
  Eigen::Vector3d sum_ = Eigen::Vector3d::Zero();
  Eigen::Matrix3d sum_outer_ = Eigen::Matrix3d::Zero();
  std::array<Eigen::Vector3d, kDirections> low_{}, high_{};  ///< extreme d_i per direction
  std::array<double, kDirections> low_value_{}, high_value_{};
  BatchMeans batches_;  ///< of d_i, in the reference's axes
  std::size_t count_ = 0;
};

}  // namespace rig::math
