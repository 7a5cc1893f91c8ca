#include "rig/math/capture_stats.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <string>

#include "rig/math/attitude.hpp"

namespace rig::math {
namespace {

bool usable(const Eigen::Quaterniond& q) {
  const double n = q.norm();
  return std::isfinite(n) && n > 1e-12;
}

Eigen::Vector4d as_vector(const Eigen::Quaterniond& q) {
  const Eigen::Quaterniond n = q.normalized();
  return {n.w(), n.x(), n.y(), n.z()};
}

Eigen::Quaterniond eigen_mean(const Eigen::Matrix4d& m) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> solver(m);
  const Eigen::Vector4d v = solver.eigenvectors().col(3);  // eigenvalues ascend
  return canonical(Eigen::Quaterniond(v(0), v(1), v(2), v(3)));
}

const std::array<Eigen::Vector3d, 13>& directions() {
  static const std::array<Eigen::Vector3d, 13> d = [] {
    std::array<Eigen::Vector3d, 13> out;
    const double e = 1 / std::sqrt(2.0), c = 1 / std::sqrt(3.0);
    out = {Eigen::Vector3d(1, 0, 0),
           {0, 1, 0},
           {0, 0, 1},
           {e, e, 0},
           {e, -e, 0},
           {e, 0, e},
           {e, 0, -e},
           {0, e, e},
           {0, e, -e},
           {c, c, c},
           {c, c, -c},
           {c, -c, c},
           {-c, c, c}};
    return out;
  }();
  return d;
}

}  // namespace

rig::Result<CaptureStats> summarize(const std::vector<Eigen::Quaterniond>& samples) {
  if (samples.empty()) return rig::Error(rig::Errc::invalid_argument, "capture has no samples");
  Eigen::Matrix4d m = Eigen::Matrix4d::Zero();
  for (std::size_t i = 0; i < samples.size(); ++i) {
    if (!usable(samples[i]))
      return rig::Error(rig::Errc::invalid_argument,
                        "capture sample " + std::to_string(i) + " has a zero or non-finite norm");
    const Eigen::Vector4d v = as_vector(samples[i]);
    m += v * v.transpose();
  }
  CaptureStats stats;
  stats.mean = eigen_mean(m);
  stats.count = samples.size();
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  Eigen::Matrix3d sum_outer = Eigen::Matrix3d::Zero();
  double max_angle = 0;
  BatchMeans batches;
  for (const auto& q : samples) {
    const Eigen::Vector3d d = rotation_vector(stats.mean.conjugate() * q.normalized());
    batches.add(d);
    sum += d;
    sum_outer += d * d.transpose();
    max_angle = std::max(max_angle, d.norm());
  }
  const double n = static_cast<double>(samples.size());
  const Eigen::Vector3d mean_d = sum / n;
  const Eigen::Matrix3d cov = sum_outer / n - mean_d * mean_d.transpose();
  stats.std_deg = cov.diagonal().cwiseMax(0.0).cwiseSqrt() * kDegPerRad;
  stats.max_deviation_deg = max_angle * kDegPerRad;
  if (auto se = batches.standard_error()) stats.mean_sigma_deg = *se * kDegPerRad;
  return stats;
}

rig::Result<void> CaptureAccumulator::add(const Eigen::Quaterniond& q) {
  if (!usable(q))
    return rig::Error(rig::Errc::invalid_argument, "capture sample " + std::to_string(count_) +
                                                       " has a zero or non-finite norm");
  const Eigen::Quaterniond n = q.normalized();
  const Eigen::Vector4d v = as_vector(n);
  m_ += v * v.transpose();
  ++count_;
  if (referenced_) {
    accumulate(n);
    return rig::ok();
  }
  warmup_.push_back(n);
  if (warmup_.size() == kWarmup) {
    reference_ = eigen_mean(m_);
    referenced_ = true;
    for (const auto& w : warmup_)
      accumulate(w);
    warmup_.clear();
    warmup_.shrink_to_fit();
  }
  return rig::ok();
}

void CaptureAccumulator::accumulate(const Eigen::Quaterniond& n) {
  const Eigen::Vector3d d = rotation_vector(reference_.conjugate() * n);
  const bool first = !seeded_;
  sum_ += d;
  sum_outer_ += d * d.transpose();
  batches_.add(d);
  const auto& dirs = directions();
  for (int k = 0; k < kDirections; ++k) {
    const double p = dirs[k].dot(d);
    if (first || p < low_value_[k]) low_value_[k] = p, low_[k] = d;
    if (first || p > high_value_[k]) high_value_[k] = p, high_[k] = d;
  }
  seeded_ = true;
}

rig::Result<CaptureStats> CaptureAccumulator::finish() const {
  if (count_ == 0) return rig::Error(rig::Errc::invalid_argument, "capture has no samples");
  if (!referenced_) return summarize(warmup_);
  CaptureStats stats;
  stats.mean = eigen_mean(m_);
  stats.count = count_;
  const double n = static_cast<double>(count_);
  const Eigen::Vector3d mean_d = sum_ / n;
  const Eigen::Matrix3d cov_ref = sum_outer_ / n - mean_d * mean_d.transpose();
  // Vectors in the reference's axes -> the mean's axes: v_mean = R(q_mean^-1 q_ref) v_ref.
  const Eigen::Matrix3d r = (stats.mean.conjugate() * reference_).toRotationMatrix();
  const Eigen::Matrix3d cov = r * cov_ref * r.transpose();
  stats.std_deg = cov.diagonal().cwiseMax(0.0).cwiseSqrt() * kDegPerRad;
  if (auto mean_cov = batches_.mean_covariance())
    stats.mean_sigma_deg = Eigen::Vector3d(
        (r * *mean_cov * r.transpose()).diagonal().cwiseMax(0.0).cwiseSqrt() * kDegPerRad);
  double max_angle = 0;
  for (int k = 0; k < kDirections; ++k) {
    for (const auto* d : {&low_[k], &high_[k]}) {
      const Eigen::Quaterniond sample = reference_ * quaternion_from_rotation_vector(*d);
      max_angle = std::max(max_angle, rotation_angle_deg(stats.mean, sample));
    }
  }
  stats.max_deviation_deg = max_angle;
  return stats;
}

}  // namespace rig::math
