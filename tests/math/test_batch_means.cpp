// Batch means against the standard error of the mean of AR(1) series, where it is known exactly:
// x_t = phi x_{t-1} + e_t, Var(x) = s^2 / (1 - phi^2), and the mean of n values has
//   Var = Var(x) / n * [(1 + phi) / (1 - phi) - 2 phi (1 - phi^n) / (n (1 - phi)^2)].
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "rig/math/attitude.hpp"
#include "rig/math/batch_means.hpp"
#include "rig/math/capture_stats.hpp"

namespace rm = rig::math;

namespace {

double true_standard_error(double phi, double s, std::size_t n) {
  const double var = s * s / (1 - phi * phi);
  const double nn = static_cast<double>(n);
  const double factor =
      (1 + phi) / (1 - phi) - 2 * phi * (1 - std::pow(phi, nn)) / (nn * (1 - phi) * (1 - phi));
  return std::sqrt(var / nn * factor);
}

// Three independent AR(1) series (one coefficient per axis), started in their stationary state.
struct Ar1 {
  Eigen::Vector3d phi, s, x;
  std::mt19937_64 rng;
  std::normal_distribution<double> unit{0, 1};
  Ar1(Eigen::Vector3d phi_, Eigen::Vector3d s_, std::uint64_t seed) : phi(phi_), s(s_), rng(seed) {
    for (int k = 0; k < 3; ++k)
      x[k] = s[k] / std::sqrt(1 - phi[k] * phi[k]) * unit(rng);
  }
  Eigen::Vector3d next() {
    for (int k = 0; k < 3; ++k)
      x[k] = phi[k] * x[k] + s[k] * unit(rng);
    return x;
  }
};

}  // namespace

TEST(BatchMeans, KeepsSixteenToThirtyOneBatchesOfAPowerOfTwo) {
  rm::BatchMeans bm;
  for (int i = 0; i < 15; ++i)
    bm.add(Eigen::Vector3d::Constant(i));
  EXPECT_FALSE(bm.standard_error());  // 15 batches of 1: too few
  bm.add(Eigen::Vector3d::Zero());
  EXPECT_TRUE(bm.standard_error());
  for (std::size_t n = 17; n <= 3000; ++n) {
    bm.add(Eigen::Vector3d::Zero());
    ASSERT_GE(bm.batches(), 16u) << n;
    ASSERT_LE(bm.batches(), 31u) << n;
    ASSERT_EQ(bm.batches(), n / bm.batch_size()) << n;
  }
  EXPECT_EQ(bm.count(), 3000u);
  EXPECT_EQ(bm.batch_size(), 128u);
  EXPECT_EQ(bm.batches(), 23u);
}

TEST(BatchMeans, ConstantSeriesHasNoError) {
  rm::BatchMeans bm;
  for (int i = 0; i < 1000; ++i)
    bm.add({1e-5, -2e-5, 3e-5});
  ASSERT_TRUE(bm.standard_error());
  EXPECT_NEAR(bm.standard_error()->norm(), 0, 1e-18);
}

TEST(BatchMeans, WhiteNoiseGivesSigmaOverRootN) {
  Ar1 series({0, 0, 0}, {1, 2, 3}, 7);
  rm::BatchMeans bm;
  const std::size_t n = 4000;
  double se2[3] = {0, 0, 0};
  const int runs = 100;
  for (int run = 0; run < runs; ++run) {
    bm = rm::BatchMeans();
    for (std::size_t i = 0; i < n; ++i)
      bm.add(series.next());
    for (int k = 0; k < 3; ++k)
      se2[k] += std::pow((*bm.standard_error())[k], 2);
  }
  for (int k = 0; k < 3; ++k)
    EXPECT_NEAR(std::sqrt(se2[k] / runs) / (series.s[k] / std::sqrt(double(n))), 1, 0.08) << k;
}

// The case the estimator exists for: strongly correlated samples, where sigma / sqrt(n) is wrong
// by a factor of six and batch means is within 10 % of the true standard error (RMS over 120
// seeded runs; the spread of a single run's estimate is about 17 %, from its 16-31 batches).
TEST(BatchMeans, CorrelatedSeriesAr1MatchesTheTrueStandardError) {
  const Eigen::Vector3d phi(0.95, 0.8, 0.5), s(1e-5, 2e-5, 4e-5);
  const std::size_t n = 16384;
  const int runs = 120;
  Ar1 series(phi, s, 20261219);
  Eigen::Vector3d sum_se2 = Eigen::Vector3d::Zero(), sum_naive2 = Eigen::Vector3d::Zero();
  Eigen::Vector3d sum_mean2 = Eigen::Vector3d::Zero();
  for (int run = 0; run < runs; ++run) {
    rm::BatchMeans bm;
    Eigen::Vector3d sum = Eigen::Vector3d::Zero(), sum2 = Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < n; ++i) {
      const Eigen::Vector3d x = series.next();
      bm.add(x);
      sum += x;
      sum2 += x.cwiseProduct(x);
    }
    const Eigen::Vector3d mean = sum / double(n);
    const Eigen::Vector3d var = sum2 / double(n) - mean.cwiseProduct(mean);
    sum_naive2 += var / double(n);  // (sigma / sqrt(n))^2
    sum_se2 += bm.standard_error()->cwiseAbs2();
    sum_mean2 += mean.cwiseAbs2();  // the true mean is 0
  }
  for (int k = 0; k < 3; ++k) {
    const double truth = true_standard_error(phi[k], s[k], n);
    const double batch = std::sqrt(sum_se2[k] / runs), naive = std::sqrt(sum_naive2[k] / runs);
    const double observed = std::sqrt(sum_mean2[k] / runs);  // how far the means really scatter
    EXPECT_NEAR(observed / truth, 1, 0.2) << "axis " << k;   // the formula is the truth
    EXPECT_NEAR(batch / truth, 1, 0.10) << "axis " << k;
    const double naive_ratio = std::sqrt((1 - phi[k]) / (1 + phi[k]));
    EXPECT_NEAR(naive / truth, naive_ratio, 0.02) << "axis " << k;
  }
  // phi = 0.95: the naive estimate claims a mean six times more precise than it is.
  EXPECT_LT(std::sqrt(sum_naive2[0] / runs), 0.2 * true_standard_error(phi[0], s[0], n));
}

// Through a capture: AR(1) attitude noise about heading 359.999 (samples on both sides of the
// wrap), streaming and exact statistics give the same standard error of the mean, and it is the
// AR(1) one, not std / sqrt(n).
TEST(BatchMeans, CaptureMeanSigmaAcrossTheHeadingWrap) {
  const Eigen::Vector3d phi(0.9, 0.9, 0.95), s(2e-6, 2e-6, 1e-5);  // rad
  const std::size_t n = 8000;
  const int runs = 30;
  Ar1 series(phi, s, 42);
  const Eigen::Quaterniond truth = rm::quaternion_from_euler({0.5, -0.2, 359.999});
  Eigen::Vector3d sum_se2 = Eigen::Vector3d::Zero();
  for (int run = 0; run < runs; ++run) {
    rm::CaptureAccumulator acc;
    std::vector<Eigen::Quaterniond> samples;
    for (std::size_t i = 0; i < n; ++i) {
      Eigen::Quaterniond q = truth * rm::quaternion_from_rotation_vector(series.next());
      if (i % 2) q.coeffs() = -q.coeffs();
      samples.push_back(q);
      ASSERT_TRUE(acc.add(q));
    }
    auto streamed = acc.finish();
    auto exact = rm::summarize(samples);
    ASSERT_TRUE(streamed && exact);
    ASSERT_TRUE(streamed->mean_sigma_deg && exact->mean_sigma_deg);
    EXPECT_LT((*streamed->mean_sigma_deg - *exact->mean_sigma_deg).norm(),
              1e-5 * exact->mean_sigma_deg->norm());
    // Naive sigma / sqrt(n) on the heading axis: about 3x too small at phi = 0.9 .. 0.95.
    EXPECT_LT(exact->std_deg.z() / std::sqrt(double(n)), 0.5 * exact->mean_sigma_deg->z());
    sum_se2 += exact->mean_sigma_deg->cwiseAbs2();
  }
  for (int k = 0; k < 3; ++k)
    EXPECT_NEAR(std::sqrt(sum_se2[k] / runs) / rm::rad_to_deg(true_standard_error(phi[k], s[k], n)),
                1, 0.12)
        << "axis " << k;
}

TEST(BatchMeans, FewSamplesGiveNoMeanSigma) {
  std::vector<Eigen::Quaterniond> samples(10, rm::quaternion_from_euler({1, 2, 3}));
  auto stats = rm::summarize(samples);
  ASSERT_TRUE(stats);
  EXPECT_FALSE(stats->mean_sigma_deg);
}
