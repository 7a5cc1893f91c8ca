#pragma once
// The standard error of the mean of a correlated series, by batch means.
//
// The INS's attitude samples are not independent: its filter and the table's vibration make
// neighbouring samples alike, so the naive sigma / sqrt(n) claims a mean more precise than it is
// (for an AR(1) series with coefficient phi by a factor sqrt((1 + phi) / (1 - phi)): 6x at
// phi = 0.95). Batch means cuts the series into consecutive batches of b values; when b is much
// longer than the correlation time the batch means are nearly independent, and
//   Var(mean of n values) = b * Var(batch means) / n.
//
// Streaming, O(1) memory and time per add(): the series is kept as at most 32 batch sums. The
// batch size starts at 1; when 32 batches are full, neighbours are merged into 16 batches of
// twice the size. So there are always 16 to 31 full batches (once 16 values arrived), and the
// batch length grows with the series (n/32 .. n/16 values): the estimate holds once the series is
// several hundred correlation times long. The values of the unfinished last batch count in n but
// not in the batch variance. Fewer than 16 full batches give no estimate (nullopt).
//
// Values are vectors (three axes at once; the covariance between them comes with it). Feed small
// well-scaled values, such as the rotation vectors of samples relative to a reference attitude
// (CaptureAccumulator does): that is what keeps heading 359.99 and 0.01 apart by 0.02 deg.
//
// Worked example:
//
//   rig::math::BatchMeans bm;
//   for (const auto& d : deviations_rad) bm.add(d);       // 3000 samples, 30 s at 100 Hz
//   if (auto se = bm.standard_error())                     // per axis, same unit as the values
//     std::cout << *se * kDegPerRad << '\n';               // "1.2e-4 0.9e-4 3.1e-4"
//   // bm.batches() == 23, bm.batch_size() == 128
#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <optional>

namespace rig::math {

class BatchMeans {
 public:
  static constexpr std::size_t kMinBatches = 16;
  static constexpr std::size_t kMaxBatches = 2 * kMinBatches;

  void add(const Eigen::Vector3d& value);
  std::size_t count() const { return count_; }
  /// Values per batch (a power of two).
  std::size_t batch_size() const { return size_; }
  /// Full batches (16..31 once 16 values were added).
  std::size_t batches() const { return full_; }
  /// Covariance of the mean of all count() values; nullopt below kMinBatches full batches.
  std::optional<Eigen::Matrix3d> mean_covariance() const;
  /// Per-axis standard error of the mean: sqrt of mean_covariance()'s diagonal.
  std::optional<Eigen::Vector3d> standard_error() const;

 private:
  std::array<Eigen::Vector3d, kMaxBatches> sums_{};
  Eigen::Vector3d partial_ = Eigen::Vector3d::Zero();
  std::size_t in_partial_ = 0;
  std::size_t full_ = 0;
  std::size_t size_ = 1;
  std::size_t count_ = 0;
};

}  // namespace rig::math
