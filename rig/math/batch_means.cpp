#include "rig/math/batch_means.hpp"

namespace rig::math {

void BatchMeans::add(const Eigen::Vector3d& value) {
  ++count_;
  partial_ += value;
  if (++in_partial_ < size_) return;
  sums_[full_++] = partial_;
  partial_.setZero();
  in_partial_ = 0;
  if (full_ < kMaxBatches) return;
  for (std::size_t i = 0; i < kMinBatches; ++i)
    sums_[i] = sums_[2 * i] + sums_[2 * i + 1];
  full_ = kMinBatches;
  size_ *= 2;
}

std::optional<Eigen::Matrix3d> BatchMeans::mean_covariance() const {
  if (full_ < kMinBatches) return std::nullopt;
  const double b = static_cast<double>(size_);
  Eigen::Vector3d grand = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < full_; ++i)
    grand += sums_[i] / b;
  grand /= static_cast<double>(full_);
  Eigen::Matrix3d spread = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < full_; ++i) {
    const Eigen::Vector3d d = sums_[i] / b - grand;
    spread += d * d.transpose();
  }
  const Eigen::Matrix3d batch_cov = spread / static_cast<double>(full_ - 1);
  return batch_cov * (b / static_cast<double>(count_));
}

std::optional<Eigen::Vector3d> BatchMeans::standard_error() const {
  auto cov = mean_covariance();
  if (!cov) return std::nullopt;
  return Eigen::Vector3d(cov->diagonal().cwiseMax(0.0).cwiseSqrt());
}

}  // namespace rig::math
