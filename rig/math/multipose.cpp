#include "rig/math/multipose.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

#include "rig/math/table_kinematics.hpp"

namespace rig::math {
namespace {

using Vector8 = Eigen::Matrix<double, 8, 1>;

Eigen::Matrix3d exp_so3(const Eigen::Vector3d& rv) {
  return quaternion_from_rotation_vector(rv).toRotationMatrix();
}

double sq(double v) {
  return v * v;
}

Eigen::Matrix3d tilt_dcm(const Vector8& x) {
  return exp_so3(Eigen::Vector3d(x(6), x(7), 0));
}

// Tangent basis of a unit vector.
void tangent_basis(const Eigen::Vector3d& z, Eigen::Vector3d& e1, Eigen::Vector3d& e2) {
  const Eigen::Vector3d seed =
      std::abs(z.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  e1 = z.cross(seed).normalized();
  e2 = z.cross(e1);
}

struct Row {
  std::size_t pose;
  int kind;  // 0, 1: level components; 2: heading
  double sigma_rad;
};

struct Problem {
  const std::vector<PoseObservation>& poses;
  std::vector<Eigen::Vector3d> down, e1, e2;
  std::vector<Row> rows;

  // Observed minus predicted, divided by sigma, for every row.
  Eigen::VectorXd residuals(const Vector8& x) const {
    Eigen::VectorXd out(static_cast<Eigen::Index>(rows.size()));
    const Eigen::Matrix3d c_box_b = exp_so3(x.head<3>());
    const Eigen::Matrix3d tilt = tilt_dcm(x);
    const Eigen::Vector3d bias = x.segment<3>(3);
    std::size_t last_pose = rows.size();
    Eigen::Vector3d d = Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < rows.size(); ++i) {
      const Row& row = rows[i];
      const PoseObservation& p = poses[row.pose];
      const Eigen::Matrix3d c_box_n = tilt * p.c_box_n;
      double value = 0;
      if (row.kind == 2) {
        const Eigen::Matrix3d predicted = c_box_n * c_box_b.transpose();
        value = rotation_vector(quaternion_from_dcm(p.c_b_n_measured * predicted.transpose())).z();
      } else {
        if (last_pose != row.pose) {
          const Eigen::Vector3d u = c_box_b * (c_box_n.transpose() * Eigen::Vector3d::UnitZ());
          d = down[row.pose] - (u - bias).normalized();
          last_pose = row.pose;
        }
        value = row.kind == 0 ? e1[row.pose].dot(d) : e2[row.pose].dot(d);
      }
      out(static_cast<Eigen::Index>(i)) = value / row.sigma_rad;
    }
    return out;
  }

  // r = (observed - predicted)/sigma; H = d(predicted/sigma)/dx, so r(x + dx) ~ r - H dx.
  void linearise(const Vector8& x, const std::vector<int>& params, Eigen::MatrixXd& h,
                 Eigen::VectorXd& r) const {
    h.resize(static_cast<Eigen::Index>(rows.size()), static_cast<Eigen::Index>(params.size()));
    r = residuals(x);
    const double step = 1e-7;
    for (std::size_t j = 0; j < params.size(); ++j) {
      Vector8 plus = x, minus = x;
      plus(params[j]) += step;
      minus(params[j]) -= step;
      h.col(static_cast<Eigen::Index>(j)) = -(residuals(plus) - residuals(minus)) / (2 * step);
    }
  }
};

// Checks the options and every pose, and gives each pose its rows: two level components, and the
// heading when the pose has a heading sigma.
rig::Result<void> build_rows(Problem& problem, const MultiPoseOptions& options) {
  const auto& poses = problem.poses;
  if (poses.size() < 2)
    return rig::Error(rig::Errc::invalid_argument,
                      "multi-pose needs at least 2 poses, got " + std::to_string(poses.size()));
  if (!(options.level_sigma_deg > 0) || !std::isfinite(options.level_sigma_deg))
    return rig::Error(rig::Errc::invalid_argument, "level sigma must be > 0 deg");
  if (!(options.common_rotation_sigma_deg >= 0) ||
      !std::isfinite(options.common_rotation_sigma_deg))
    return rig::Error(rig::Errc::invalid_argument, "common rotation sigma must be >= 0 deg");
  for (std::size_t k = 0; k < poses.size(); ++k) {
    const PoseObservation& p = poses[k];
    const std::string which = "pose " + std::to_string(k);
    if (!p.c_box_n.allFinite() || !p.c_b_n_measured.allFinite() ||
        (p.down_b && !p.down_b->allFinite()))
      return rig::Error(rig::Errc::invalid_argument, which + " has NaN or infinite values");
    Eigen::Vector3d down = p.c_b_n_measured.transpose() * Eigen::Vector3d::UnitZ();
    if (p.down_b) {
      if (p.down_b->norm() < 1e-9)
        return rig::Error(rig::Errc::invalid_argument, which + ": down_b has zero length");
      down = p.down_b->normalized();
    }
    Eigen::Vector3d e1, e2;
    tangent_basis(down, e1, e2);
    problem.down.push_back(down);
    problem.e1.push_back(e1);
    problem.e2.push_back(e2);
    const double level = deg_to_rad(options.level_sigma_deg);
    problem.rows.push_back({k, 0, level});
    problem.rows.push_back({k, 1, level});
    if (p.heading_sigma_deg) {
      if (!(*p.heading_sigma_deg > 0) || !std::isfinite(*p.heading_sigma_deg))
        return rig::Error(rig::Errc::invalid_argument, which + ": heading sigma must be > 0 deg");
      if (p.down_b)
        return rig::Error(rig::Errc::invalid_argument,
                          which + ": a heading needs a measured attitude, not only down_b");
      problem.rows.push_back({k, 2, deg_to_rad(*p.heading_sigma_deg)});
    }
  }
  return rig::ok();
}

// Which of the `estimated` parameters the poses cannot observe, at the starting point: no
// information at all, or a share of a near-null direction of the normalised information matrix.
std::vector<bool> unobservable_at_start(const Problem& problem, const std::vector<int>& estimated,
                                        double threshold) {
  Eigen::MatrixXd h;
  Eigen::VectorXd r;
  problem.linearise(Vector8::Zero(), estimated, h, r);
  const Eigen::MatrixXd info = h.transpose() * h;
  std::vector<bool> unobservable(estimated.size(), false);
  Eigen::VectorXd scale(static_cast<Eigen::Index>(estimated.size()));
  for (Eigen::Index j = 0; j < scale.size(); ++j) {
    scale(j) = info(j, j) > 0 ? 1 / std::sqrt(info(j, j)) : 0.0;
    if (info(j, j) <= 0) unobservable[static_cast<std::size_t>(j)] = true;
  }
  const Eigen::MatrixXd normalised = scale.asDiagonal() * info * scale.asDiagonal();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(normalised);
  for (Eigen::Index e = 0; e < eig.eigenvalues().size(); ++e) {
    if (eig.eigenvalues()(e) >= threshold) continue;
    for (Eigen::Index j = 0; j < scale.size(); ++j)
      if (std::abs(eig.eigenvectors()(j, e)) > 0.05 && scale(j) > 0)
        unobservable[static_cast<std::size_t>(j)] = true;
  }
  return unobservable;
}

// Gauss-Newton on the `free` parameters of x; the number of iterations it took.
int solve(const Problem& problem, const std::vector<int>& free, int max_iterations, Vector8& x) {
  Eigen::MatrixXd h;
  Eigen::VectorXd r;
  int iteration = 0;
  for (; iteration < max_iterations && !free.empty(); ++iteration) {
    problem.linearise(x, free, h, r);
    const Eigen::MatrixXd n = h.transpose() * h;
    const Eigen::VectorXd dx = n.ldlt().solve(h.transpose() * r);
    for (std::size_t j = 0; j < free.size(); ++j)
      x(free[j]) += dx(static_cast<Eigen::Index>(j));
    if (dx.cwiseAbs().maxCoeff() < 1e-10) {
      ++iteration;
      break;
    }
  }
  return iteration;
}

// The covariance of the free parameters (plus the common rotation's on the angles) and the fit's
// residual figures, at the solution x.
void fill_fit(const Problem& problem, const std::vector<int>& free, const Vector8& x,
              const MultiPoseOptions& options, MultiPoseResult& result) {
  Eigen::MatrixXd h;
  Eigen::VectorXd r;
  problem.linearise(x, free, h, r);
  const std::size_t n_rows = problem.rows.size();
  result.residuals = n_rows;
  if (!free.empty()) {
    const Eigen::MatrixXd cov_free = (h.transpose() * h).inverse();
    for (std::size_t a = 0; a < free.size(); ++a)
      for (std::size_t b = 0; b < free.size(); ++b)
        result.covariance(free[a], free[b]) =
            cov_free(static_cast<Eigen::Index>(a), static_cast<Eigen::Index>(b));
    for (int axis : free)
      if (axis < 3)
        result.covariance(axis, axis) += sq(deg_to_rad(options.common_rotation_sigma_deg));
  }
  double sum_sq_deg = 0;
  for (std::size_t i = 0; i < n_rows; ++i)
    sum_sq_deg +=
        std::pow(rad_to_deg(r(static_cast<Eigen::Index>(i)) * problem.rows[i].sigma_rad), 2);
  result.rms_residual_deg = std::sqrt(sum_sq_deg / static_cast<double>(n_rows));
  const double dof = static_cast<double>(n_rows) - static_cast<double>(free.size());
  result.sigma0 = dof > 0 ? std::sqrt(r.squaredNorm() / dof) : 0.0;
}

// The free parameters of x, with their sigmas, in the result's and the method's units.
void fill_parameters(const std::vector<int>& free, const Vector8& x, MultiPoseResult& result) {
  auto is_free = [&](int p) { return std::find(free.begin(), free.end(), p) != free.end(); };
  auto sigma = [&](int p) { return std::sqrt(result.covariance(p, p)); };
  const Euler m = euler_from_dcm(exp_so3(x.head<3>()));
  const double m_deg[3] = {m.roll_deg, m.pitch_deg, wrap_180(m.heading_deg)};
  std::optional<double>* axes_m[3] = {&result.method.misalignment_deg.roll,
                                      &result.method.misalignment_deg.pitch,
                                      &result.method.misalignment_deg.yaw};
  std::optional<double>* axes_u[3] = {&result.method.uncertainty_deg.roll,
                                      &result.method.uncertainty_deg.pitch,
                                      &result.method.uncertainty_deg.yaw};
  result.method.method = "multi-pose";
  for (int a = 0; a < 3; ++a) {
    if (!is_free(a)) continue;
    *axes_m[a] = m_deg[a];
    *axes_u[a] = rad_to_deg(sigma(a));
  }
  result.method.raw_deg = result.method.misalignment_deg;
  for (int a = 0; a < 3; ++a) {
    if (!is_free(3 + a)) continue;
    result.accel_bias_ug[a] = x(3 + a) * 1e6;
    result.accel_bias_sigma_ug[a] = sigma(3 + a) * 1e6;
    result.method.extra.push_back(
        {std::string("accel_bias_") + "xyz"[a] + "_ug", x(3 + a) * 1e6, sigma(3 + a) * 1e6});
  }
  for (int a = 0; a < 2; ++a) {
    if (!is_free(6 + a)) continue;
    result.base_tilt_deg[a] = rad_to_deg(x(6 + a));
    result.base_tilt_sigma_deg[a] = rad_to_deg(sigma(6 + a));
    result.method.extra.push_back({a == 0 ? "base_tilt_north_deg" : "base_tilt_east_deg",
                                   rad_to_deg(x(6 + a)), rad_to_deg(sigma(6 + a))});
  }
}

}  // namespace

const std::array<std::string, 8>& multipose_parameter_names() {
  static const std::array<std::string, 8> names = {
      "roll",         "pitch",           "yaw",           "accel_bias_x", "accel_bias_y",
      "accel_bias_z", "base_tilt_north", "base_tilt_east"};
  return names;
}

rig::Result<MultiPoseResult> estimate_multipose(const std::vector<PoseObservation>& poses,
                                                const MultiPoseOptions& options) {
  Problem problem{poses, {}, {}, {}, {}};
  if (auto built = build_rows(problem, options); !built) return built.error();

  std::vector<int> estimated = {0, 1, 2};
  if (options.estimate_accel_bias) estimated.insert(estimated.end(), {3, 4, 5});
  if (options.estimate_base_tilt) estimated.insert(estimated.end(), {6, 7});
  const std::vector<bool> unobservable =
      unobservable_at_start(problem, estimated, options.unobservable_threshold);
  std::vector<int> free;
  MultiPoseResult result;
  for (std::size_t j = 0; j < estimated.size(); ++j) {
    if (unobservable[j])
      result.unobservable.push_back(multipose_parameter_names()[estimated[j]]);
    else
      free.push_back(estimated[j]);
  }

  Vector8 x = Vector8::Zero();
  result.iterations = solve(problem, free, options.max_iterations, x);
  fill_fit(problem, free, x, options, result);
  fill_parameters(free, x, result);
  return result;
}

}  // namespace rig::math
