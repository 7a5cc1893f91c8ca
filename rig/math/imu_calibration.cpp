#include "rig/math/imu_calibration.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>

namespace rig::math {
namespace {

constexpr double kDegPerHourPerRadPerSec = kDegPerRad * 3600.0;
constexpr double kUgPerMps2 = 1e6 / kStandardGravity;
const char* const kAxis[] = {"x", "y", "z"};

Eigen::Matrix3d tilt_dcm(double north, double east) {
  return quaternion_from_rotation_vector(Eigen::Vector3d(north, east, 0)).toRotationMatrix();
}

bool finite(const Eigen::MatrixXd& m) {
  return m.allFinite();
}

// Sources with the same name are one source: their covariances add.
std::vector<ImuErrorSource> merged(const std::vector<ImuErrorSource>& in) {
  std::vector<ImuErrorSource> out;
  for (const auto& s : in) {
    auto it = std::find_if(out.begin(), out.end(), [&](const auto& o) { return o.name == s.name; });
    if (it == out.end())
      out.push_back(s);
    else
      it->covariance += s.covariance;
  }
  return out;
}

// Embeds an n x n block at `offset` of a size x size matrix.
Eigen::MatrixXd embedded(const Eigen::MatrixXd& block, Eigen::Index offset, Eigen::Index size) {
  Eigen::MatrixXd out = Eigen::MatrixXd::Zero(size, size);
  out.block(offset, offset, block.rows(), block.cols()) = block;
  return out;
}

// Exact split K = L C with L lower triangular (positive diagonal) and C a rotation.
void split_lower_rotation(const Eigen::Matrix3d& k, Eigen::Matrix3d& l, Eigen::Matrix3d& c) {
  Eigen::HouseholderQR<Eigen::Matrix3d> qr(k.transpose());
  Eigen::Matrix3d r = qr.matrixQR().triangularView<Eigen::Upper>();
  Eigen::Matrix3d q = qr.householderQ();
  for (int i = 0; i < 3; ++i) {
    if (r(i, i) < 0) {
      r.row(i) *= -1;
      q.col(i) *= -1;
    }
  }
  l = r.transpose();
  c = q.transpose();
}

Eigen::Vector3d euler_deg(const Eigen::Matrix3d& c) {
  const Euler e = euler_from_dcm(c);
  return {e.roll_deg, e.pitch_deg, wrap_180(e.heading_deg)};
}

// The fit's parameters from values, names and units, sigma from the covariance.
void fill_parameters(ImuFit& fit, const std::vector<std::pair<std::string, std::string>>& names,
                     const Eigen::VectorXd& values) {
  fit.parameters.clear();
  for (std::size_t i = 0; i < names.size(); ++i) {
    const auto k = static_cast<Eigen::Index>(i);
    fit.parameters.push_back({names[i].first, names[i].second, values(k),
                              std::sqrt(std::max(0.0, fit.covariance(k, k)))});
  }
}

Eigen::Vector3d normalised(const Eigen::Vector3d& value, const Eigen::Matrix3d& covariance) {
  return value.cwiseQuotient(covariance.diagonal().cwiseSqrt());
}

// ---- multi-position internals ----

// The multi-position unknowns: b (0-2), K (3-11), then tau (2) and the table's geometry (3,
// radians) when estimated.
struct MpLayout {
  bool tilt = true;
  bool table = false;
  Eigen::Index tilt_at() const { return 12; }
  Eigen::Index table_at() const { return tilt ? 14 : 12; }
  Eigen::Index n() const { return table_at() + (table ? 3 : 0); }
};

// The nominal table with the geometry terms of x added.
TableGeometry table_of(const TableGeometry& nominal, const Eigen::VectorXd& x,
                       const MpLayout& layout) {
  TableGeometry t = nominal;
  if (!layout.table) return t;
  const Eigen::Index at = layout.table_at();
  t.encoder_offset_deg.middle_deg += x(at) * kDegPerRad;
  t.inner_middle_nonorthogonality_deg += x(at + 1) * kDegPerRad;
  t.middle_outer_nonorthogonality_deg += x(at + 2) * kDegPerRad;
  return t;
}

// The housing pose of position p for the unknowns x.
Eigen::Matrix3d pose_of(const StaticPosition& p, const TableGeometry& nominal,
                        const Eigen::VectorXd& x, const MpLayout& layout) {
  if (!layout.table) return p.c_box_n;
  return housing_attitude(table_of(nominal, x, layout), *p.axes);
}

Eigen::Matrix3d k_of(const Eigen::VectorXd& x) {
  Eigen::Matrix3d k;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      k(i, j) = x(3 + 3 * i + j);
  return k;
}

Eigen::Matrix3d tilt_of(const Eigen::VectorXd& x, const MpLayout& layout) {
  return layout.tilt ? tilt_dcm(x(layout.tilt_at()), x(layout.tilt_at() + 1))
                     : Eigen::Matrix3d::Identity();
}

std::string missing_hint_multiposition() {
  return "; the positions must put gravity along +x, -x, +y, -y, +z and -z of the housing, at "
         "two headings or more each for the base tilt (docs/methods.md §8)";
}

Result<void> check_positions(const std::vector<StaticPosition>& positions) {
  if (positions.size() < 2)
    return Error(Errc::invalid_argument, fmt::format("the multi-position test needs positions; got "
                                                     "{}",
                                                     positions.size()));
  for (std::size_t k = 0; k < positions.size(); ++k) {
    const auto& p = positions[k];
    const std::string which = p.name.empty() ? fmt::format("position {}", k) : p.name;
    if (!finite(p.c_box_n) || !finite(p.specific_force) || !finite(p.specific_force_sigma) ||
        !finite(p.angular_rate) || !finite(p.angular_rate_sigma))
      return Error(Errc::invalid_argument, which + " has NaN or infinite values");
    if ((p.c_box_n.transpose() * p.c_box_n - Eigen::Matrix3d::Identity()).norm() > 1e-6)
      return Error(Errc::invalid_argument, which + ": its pose is not a rotation matrix");
    if (!(p.specific_force_sigma.minCoeff() > 0) || !(p.angular_rate_sigma.minCoeff() > 0))
      return Error(Errc::invalid_argument,
                   which + ": every mean needs a standard error > 0 (its noise over the dwell)");
  }
  return ok();
}

// The accelerometer fit's unknowns: b_a, K_a^box row by row, the base tilt, the table's terms.
std::vector<std::string> accel_names(const MpLayout& layout) {
  std::vector<std::string> names;
  for (int i = 0; i < 3; ++i)
    names.push_back(std::string("accel_bias_") + kAxis[i]);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      names.push_back(i == j ? std::string("accel_sf_") + kAxis[i]
                             : fmt::format("accel_cross_{}{}", kAxis[i], kAxis[j]));
  if (layout.tilt) names.insert(names.end(), {"base_tilt_north", "base_tilt_east"});
  if (layout.table)
    names.insert(names.end(),
                 {"table_middle_zero", "table_inner_middle_nonorth", "table_middle_outer_nonorth"});
  return names;
}

// The accelerometers' problem linearised at `at`: residuals, Jacobian and sources (the noise,
// the table's pose or geometry with its priors, gravity).
lsq::Problem accel_problem(const std::vector<StaticPosition>& positions,
                           const MultiPositionOptions& options, const MpLayout& layout,
                           const std::vector<std::string>& names, const Eigen::VectorXd& at) {
  const ImuTestSpec& spec = options.spec;
  const Eigen::Vector3d f_n(0, 0, -spec.gravity());
  const double p_rad = deg_to_rad(spec.table_position_sigma_deg);
  const Eigen::Index n = layout.n(), np = 3 * static_cast<Eigen::Index>(positions.size());
  const Eigen::Index m = np + (layout.table ? 3 : 0);
  lsq::Problem p;
  p.names = names;
  p.unobservable_threshold = options.unobservable_threshold;
  p.jacobian = Eigen::MatrixXd::Zero(m, n);
  p.residual.resize(m);
  Eigen::MatrixXd noise = Eigen::MatrixXd::Zero(m, m), table = Eigen::MatrixXd::Zero(m, m);
  Eigen::VectorXd gravity = Eigen::VectorXd::Zero(m);
  const Eigen::Matrix3d k = k_of(at), tilt = tilt_of(at, layout);
  for (std::size_t q = 0; q < positions.size(); ++q) {
    const auto& pos = positions[q];
    const Eigen::Index r0 = 3 * static_cast<Eigen::Index>(q);
    const Eigen::Matrix3d c = pose_of(pos, options.table, at, layout);
    const Eigen::Vector3d f_box = c.transpose() * tilt.transpose() * f_n;
    p.residual.segment<3>(r0) = pos.specific_force - (at.head<3>() + k * f_box);
    p.jacobian.block<3, 3>(r0, 0).setIdentity();
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j)
        p.jacobian(r0 + i, 3 + 3 * i + j) = f_box(j);
    if (layout.tilt)
      p.jacobian.block<3, 2>(r0, layout.tilt_at()) =
          (k * c.transpose() * tilt.transpose() * skew(f_n)).leftCols<2>();
    if (layout.table) {
      for (int t = 0; t < 3; ++t) {
        const double h = 1e-6;
        Eigen::VectorXd plus = at, minus = at;
        plus(layout.table_at() + t) += h;
        minus(layout.table_at() + t) -= h;
        const Eigen::Vector3d d = (pose_of(pos, options.table, plus, layout).transpose() -
                                   pose_of(pos, options.table, minus, layout).transpose()) *
                                  tilt.transpose() * f_n / (2 * h);
        p.jacobian.block<3, 1>(r0, layout.table_at() + t) = k * d;
      }
    } else {
      const Eigen::Matrix3d d = k * skew(f_box);
      table.block<3, 3>(r0, r0) = p_rad * p_rad * d * d.transpose();
    }
    noise.block<3, 3>(r0, r0) = pos.specific_force_sigma.array().square().matrix().asDiagonal();
    gravity.segment<3>(r0) = k * f_box;
  }
  if (layout.table) {
    // The priors: each geometry term observed as 0 +- P.
    for (int t = 0; t < 3; ++t) {
      p.residual(np + t) = -at(layout.table_at() + t);
      p.jacobian(np + t, layout.table_at() + t) = 1;
      table(np + t, np + t) = p_rad * p_rad;
    }
    p.random = {{"noise", noise}, {"table geometry", table}};
  } else {
    p.random = {{"noise", noise}, {"table position", table}};
  }
  p.systematic = {{"gravity", gravity, spec.gravity_sigma_ppm * 1e-6}};
  return p;
}

// The gyros' fit at the accelerometers' solution x: the bias alone, K_g^box known.
struct GyroBiasFit {
  lsq::Problem problem;
  lsq::Solution solution;
  Eigen::MatrixXd sigma;  ///< the residuals' covariance (noise and table position)
};

Result<GyroBiasFit> fit_gyro_bias(const std::vector<StaticPosition>& positions,
                                  const MultiPositionOptions& options, const MpLayout& layout,
                                  const Eigen::VectorXd& x) {
  const Eigen::Vector3d w_n = earth_rate_ned(options.spec.latitude_deg);
  const double p_rad = deg_to_rad(options.spec.table_position_sigma_deg);
  const Eigen::Index np = 3 * static_cast<Eigen::Index>(positions.size());
  // Gyros: the bias, with K_g^box known: the rate test's, else the housing misalignment the
  // accelerometers found (K_g^box = K_g C_box^b with K_g = I: at 1 deg of misalignment the Earth
  // rate turned by it is 0.26 deg/h, 14 sigma of a 40 s position's mean).
  const Eigen::Matrix3d tilt = tilt_of(x, layout);
  Eigen::Matrix3d accel_lower, c_box_b;
  split_lower_rotation(k_of(x), accel_lower, c_box_b);
  const Eigen::Matrix3d k_gyro = options.gyro_matrix_box.value_or(c_box_b);
  lsq::Problem gp;
  gp.names = {"gyro_bias_x", "gyro_bias_y", "gyro_bias_z"};
  gp.jacobian = Eigen::MatrixXd::Zero(np, 3);
  gp.residual.resize(np);
  Eigen::MatrixXd gnoise = Eigen::MatrixXd::Zero(np, np), gtable = Eigen::MatrixXd::Zero(np, np);
  std::vector<Eigen::VectorXd> prior(9, Eigen::VectorXd::Zero(np));
  for (std::size_t q = 0; q < positions.size(); ++q) {
    const auto& pos = positions[q];
    const Eigen::Index r0 = 3 * static_cast<Eigen::Index>(q);
    const Eigen::Vector3d w_box =
        pose_of(pos, options.table, x, layout).transpose() * tilt.transpose() * w_n;
    gp.residual.segment<3>(r0) = pos.angular_rate - k_gyro * w_box;
    gp.jacobian.block<3, 3>(r0, 0).setIdentity();
    gnoise.block<3, 3>(r0, r0) = pos.angular_rate_sigma.array().square().matrix().asDiagonal();
    const Eigen::Matrix3d d = k_gyro * skew(w_box);
    gtable.block<3, 3>(r0, r0) = p_rad * p_rad * d * d.transpose();
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j)
        prior[std::size_t(3 * i + j)](r0 + i) = w_box(j);
  }
  gp.random = {{"noise", gnoise}, {"table position", gtable}};
  for (const auto& v : prior)
    gp.systematic.push_back({"gyro matrix prior", v, options.gyro_matrix_sigma});
  auto gsolved = lsq::solve(gp);
  if (!gsolved)
    return Error(gsolved.error().code(), "multi-position, gyros: " + gsolved.error().message());
  gsolved->sources = merged(gsolved->sources);
  return GyroBiasFit{std::move(gp), std::move(*gsolved), gnoise + gtable};
}

// The reported parameters' names and units, in the order of MultiPositionResult::fit.
std::vector<std::pair<std::string, std::string>> multiposition_labels(const MpLayout& layout) {
  std::vector<std::pair<std::string, std::string>> labels;
  for (int i = 0; i < 3; ++i)
    labels.push_back({std::string("accel_bias_") + kAxis[i], "ug"});
  for (int i = 0; i < 3; ++i)
    labels.push_back({std::string("accel_sf_") + kAxis[i], "ppm"});
  for (const char* t : {"yx", "zx", "zy"})
    labels.push_back({std::string("accel_nonorth_") + t, "urad"});
  for (const char* a : {"roll", "pitch", "yaw"})
    labels.push_back({std::string("misalignment_") + a, "deg"});
  if (layout.tilt) {
    labels.push_back({"base_tilt_north", "deg"});
    labels.push_back({"base_tilt_east", "deg"});
  }
  if (layout.table)
    for (const char* t :
         {"table_middle_zero", "table_inner_middle_nonorth", "table_middle_outer_nonorth"})
      labels.push_back({t, "deg"});
  for (int i = 0; i < 3; ++i)
    labels.push_back({std::string("gyro_bias_") + kAxis[i], "deg/h"});
  return labels;
}

}  // namespace

Result<MultiPositionResult> estimate_multiposition(const std::vector<StaticPosition>& positions,
                                                   const MultiPositionOptions& options) {
  RIG_TRY(check_positions(positions));
  const ImuTestSpec& spec = options.spec;
  const double p_rad = deg_to_rad(spec.table_position_sigma_deg);
  const bool with_axes = std::all_of(positions.begin(), positions.end(),
                                     [](const StaticPosition& p) { return p.axes.has_value(); });
  // P = 0: a perfect table, its geometry terms fixed at 0.
  const MpLayout layout{options.estimate_base_tilt,
                        with_axes && options.estimate_table_geometry && p_rad > 0};
  const Eigen::Index n = layout.n(), np = 3 * static_cast<Eigen::Index>(positions.size());
  const Eigen::Index m = np + (layout.table ? 3 : 0);  // the table's priors: 3 more rows
  const std::vector<std::string> names = accel_names(layout);

  // Accelerometers: Gauss-Newton on (b, K, tau, table).
  Eigen::VectorXd x = Eigen::VectorXd::Zero(n);
  for (int i = 0; i < 3; ++i)
    x(3 + 4 * i) = 1;
  auto build = [&](const Eigen::VectorXd& at) {
    return accel_problem(positions, options, layout, names, at);
  };
  lsq::Problem problem;
  int iteration = 0;
  for (; iteration < std::max(1, options.max_iterations); ++iteration) {
    problem = build(x);
    auto solved = lsq::solve(problem);
    if (!solved)
      return Error(solved.error().code(),
                   "multi-position: " + solved.error().message() + missing_hint_multiposition());
    x += solved->step;
    if (solved->step.cwiseAbs().maxCoeff() < 1e-13) break;
  }
  problem = build(x);
  auto solved = lsq::solve(problem);
  if (!solved) return Error(solved.error().code(), "multi-position: " + solved.error().message());
  const lsq::Solution& accel = *solved;

  RIG_ASSIGN(GyroBiasFit gyro, fit_gyro_bias(positions, options, layout, x));
  const lsq::Problem& gp = gyro.problem;
  const lsq::Solution* gsolved = &gyro.solution;
  const Eigen::Vector3d gyro_bias = gsolved->step;

  // Reported parameters.
  MultiPositionResult result;
  result.iterations = iteration + 1;
  auto reported = [&](const Eigen::VectorXd& v) {
    Eigen::Matrix3d l, c;
    split_lower_rotation(k_of(v), l, c);
    Eigen::VectorXd out(n);
    out.head<3>() = v.head<3>() * kUgPerMps2;
    out.segment<3>(3) = (l.diagonal() - Eigen::Vector3d::Ones()) * 1e6;
    out.segment<3>(6) = Eigen::Vector3d(l(1, 0), l(2, 0), l(2, 1)) * 1e6;
    out.segment<3>(9) = euler_deg(c);
    out.tail(n - 12) = v.tail(n - 12) * kDegPerRad;  // tilt, table geometry
    return out;
  };
  Eigen::VectorXd steps = Eigen::VectorXd::Constant(n, 1e-7);
  steps.head<3>().setConstant(1e-6);
  Eigen::VectorXd values;
  Eigen::MatrixXd cov;
  std::vector<ImuErrorSource> sources;
  lsq::transform(x, steps, reported, accel, values, cov, sources);
  const Eigen::Index na = values.size(), nt = na + 3;
  ImuFit& fit = result.fit;
  fit.covariance = Eigen::MatrixXd::Zero(nt, nt);
  fit.covariance.topLeftCorner(na, na) = cov;
  const double to_dph = kDegPerHourPerRadPerSec;
  fit.covariance.bottomRightCorner<3, 3>() = gsolved->covariance * to_dph * to_dph;
  for (const auto& s : sources)
    fit.sources.push_back({s.name, embedded(s.covariance, 0, nt)});
  for (const auto& s : gsolved->sources)
    fit.sources.push_back({s.name, embedded(s.covariance * to_dph * to_dph, na, nt)});
  const double mount = spec.table_mount_sigma_deg;
  Eigen::MatrixXd mount_cov = Eigen::MatrixXd::Zero(nt, nt);
  for (int a = 0; a < 3; ++a)
    mount_cov(9 + a, 9 + a) = mount * mount;
  fit.covariance += mount_cov;
  fit.sources.push_back({"table mount", mount_cov});
  fit.sources = merged(fit.sources);

  const auto labels = multiposition_labels(layout);
  Eigen::VectorXd all(nt);
  all.head(na) = values;
  all.tail<3>() = gyro_bias * to_dph;
  fill_parameters(fit, labels, all);

  // Residuals, chi^2 (the accelerometers' residual at the solution).
  const Eigen::VectorXd r = problem.residual;
  Eigen::MatrixXd sigma_a = Eigen::MatrixXd::Zero(m, m);
  const Eigen::MatrixXd& sigma_g = gyro.sigma;
  for (const auto& s : problem.random)
    sigma_a += s.covariance;
  const Eigen::VectorXd rg = gp.residual - gp.jacobian * gyro_bias;
  fit.chi2 = r.dot(accel.weight * r) + rg.dot(gsolved->weight * rg);
  fit.dof = static_cast<int>(m + np - n - 3);
  fit.sigma0 = fit.dof > 0 ? std::sqrt(fit.chi2 / fit.dof) : 0;
  fit.condition_number = std::max(accel.condition_number, gsolved->condition_number);
  for (std::size_t q = 0; q < positions.size(); ++q) {
    const Eigen::Index r0 = 3 * static_cast<Eigen::Index>(q);
    const std::string name = positions[q].name.empty() ? fmt::format("p{}", q) : positions[q].name;
    const Eigen::Vector3d ra = r.segment<3>(r0), rgq = rg.segment<3>(r0);
    fit.residuals.push_back({name, "specific_force", "ug", ra * kUgPerMps2,
                             normalised(ra, sigma_a.block<3, 3>(r0, r0))});
    fit.residuals.push_back({name, "angular_rate", "deg/h", rgq * to_dph,
                             normalised(rgq, sigma_g.block<3, 3>(r0, r0))});
  }

  result.accel_matrix_box = k_of(x);
  Eigen::Matrix3d l, c;
  split_lower_rotation(result.accel_matrix_box, l, c);
  result.accel = TriadErrors::from_matrix(l, x.head<3>());
  result.c_box_b = c;
  if (layout.tilt) result.base_tilt_rad = x.segment<2>(layout.tilt_at());
  result.table = table_of(options.table, x, layout);
  result.table_estimated = layout.table;
  result.gyro_bias = gyro_bias;
  return result;
}

// ---- rate transfer ----

namespace {

// The runs' checks; the orientation ids in the order they first appear.
Result<std::vector<int>> check_rate_runs(const std::vector<RateRun>& runs,
                                         const RateTransferOptions& options) {
  if (runs.empty()) return Error(Errc::invalid_argument, "the rate-transfer test needs runs");
  std::vector<int> orientations;
  for (std::size_t k = 0; k < runs.size(); ++k) {
    const auto& r = runs[k];
    const std::string which = r.name.empty() ? fmt::format("run {}", k) : r.name;
    if (!finite(r.axis_box) || !finite(r.axis_n) || !std::isfinite(r.rate_dps) ||
        !std::isfinite(r.duration_s) || !finite(r.angular_rate) || !finite(r.angular_rate_sigma))
      return Error(Errc::invalid_argument, which + " has NaN or infinite values");
    if (std::abs(r.axis_box.norm() - 1) > 1e-6 || std::abs(r.axis_n.norm() - 1) > 1e-6)
      return Error(Errc::invalid_argument, which + ": the rotation axis must be a unit vector");
    if (!(std::abs(r.rate_dps) > 0) || !(r.duration_s > 0))
      return Error(Errc::invalid_argument, which + ": the rate and the duration must not be 0");
    const double revolutions = std::abs(r.rate_dps) * r.duration_s / 360.0;
    if (revolutions < 1 - options.revolution_tolerance ||
        std::abs(revolutions - std::round(revolutions)) > options.revolution_tolerance)
      return Error(Errc::invalid_argument,
                   fmt::format("{}: {:.4f} revolutions ({} deg/s for {} s): average over whole "
                               "revolutions, so that the Earth rate and gravity across the axis "
                               "cancel",
                               which, revolutions, r.rate_dps, r.duration_s));
    if (!(r.angular_rate_sigma.minCoeff() > 0))
      return Error(Errc::invalid_argument, which + ": every mean needs a standard error > 0");
    if (std::find(orientations.begin(), orientations.end(), r.orientation) == orientations.end())
      orientations.push_back(r.orientation);
  }
  return orientations;
}

// The rate test's unknowns: K_g^box row by row (9), the asymmetries (3, when estimated), a bias
// per orientation (3 each).
struct RateLayout {
  bool asym = true;
  Eigen::Index no = 0;
  Eigen::Index na() const { return asym ? 3 : 0; }
  Eigen::Index n() const { return 9 + na() + 3 * no; }
  Eigen::Index bias_at(Eigen::Index o) const { return 9 + na() + 3 * o; }
};

// The housing axes some run turns about (the largest component of its axis).
std::array<bool, 3> turned_axes(const std::vector<RateRun>& runs) {
  std::array<bool, 3> turned{false, false, false};
  for (const auto& r : runs) {
    Eigen::Index j = 0;
    r.axis_box.cwiseAbs().maxCoeff(&j);
    turned[std::size_t(j)] = true;
  }
  return turned;
}

// The unknowns estimated: all of them, or (turned_axes_only) without K's columns and the
// asymmetries of the housing axes no run turns about.
std::vector<Eigen::Index> estimated_columns(const RateLayout& layout,
                                            const std::array<bool, 3>& turned, bool subset) {
  std::vector<Eigen::Index> out;
  for (Eigen::Index c = 0; c < layout.n(); ++c) {
    const bool k_column = c < 9 && !turned[std::size_t(c % 3)];
    const bool asym = c >= 9 && c < 9 + layout.na() && !turned[std::size_t(c - 9)];
    if (!subset || !(k_column || asym)) out.push_back(c);
  }
  return out;
}

std::vector<std::string> rate_names(const RateLayout& layout,
                                    const std::vector<int>& orientations) {
  std::vector<std::string> names;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      names.push_back(i == j ? std::string("gyro_sf_") + kAxis[i]
                             : fmt::format("gyro_box_{}{}", kAxis[i], kAxis[j]));
  if (layout.asym)
    for (int i = 0; i < 3; ++i)
      names.push_back(std::string("gyro_asym_") + kAxis[i]);
  for (int o : orientations)
    for (int i = 0; i < 3; ++i)
      names.push_back(fmt::format("gyro_bias_o{}_{}", o, kAxis[i]));
  return names;
}

// The linear problem at K = I, a = 0, b = 0 over every unknown, with its sources: the noise, the
// table's rate, the time base and, without axis angles, the direction of each orientation's axis.
// A source moves the input; the gyros see it through K_g^box, so its effect on the outputs is
// taken at `k_box` (the solution's): an axis tipped by d towards housing j changes gyro i's output
// by K_ij w d too, which at a housing misalignment of 1 deg (K_ij 0.017) is 0.6 ppm of scale
// factor per 0.002 deg of the axis' direction.
lsq::Problem rate_problem(const std::vector<RateRun>& runs, const std::vector<int>& orientations,
                          const RateLayout& layout, const RateTransferOptions& options,
                          const Eigen::Matrix3d& k_box) {
  const ImuTestSpec& spec = options.spec;
  const Eigen::Vector3d w_n = earth_rate_ned(spec.latitude_deg);
  const Eigen::Index n = layout.n(), m = 3 * static_cast<Eigen::Index>(runs.size());
  auto orientation_index = [&](int o) {
    return static_cast<Eigen::Index>(std::find(orientations.begin(), orientations.end(), o) -
                                     orientations.begin());
  };
  lsq::Problem p;
  p.names = rate_names(layout, orientations);
  p.unobservable_threshold = options.unobservable_threshold;
  p.jacobian = Eigen::MatrixXd::Zero(m, n);
  p.residual.resize(m);
  Eigen::MatrixXd noise = Eigen::MatrixXd::Zero(m, m);
  Eigen::VectorXd rate_scale(m), time_base(m);
  std::map<int, std::array<Eigen::VectorXd, 2>> axis_error;
  for (int o : orientations)
    axis_error[o] = {Eigen::VectorXd::Zero(m), Eigen::VectorXd::Zero(m)};
  for (std::size_t k = 0; k < runs.size(); ++k) {
    const auto& r = runs[k];
    const Eigen::Index r0 = 3 * static_cast<Eigen::Index>(k);
    const double w = deg_to_rad(r.rate_dps) + w_n.dot(r.axis_n);
    const Eigen::Vector3d in = w * r.axis_box;
    p.residual.segment<3>(r0) = r.angular_rate - in;
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j)
        p.jacobian(r0 + i, 3 * i + j) = in(j);
      if (layout.asym) p.jacobian(r0 + i, 9 + i) = std::abs(in(i));
      p.jacobian(r0 + i, layout.bias_at(orientation_index(r.orientation)) + i) = 1;
    }
    noise.block<3, 3>(r0, r0) = r.angular_rate_sigma.array().square().matrix().asDiagonal();
    rate_scale.segment<3>(r0) = k_box * (deg_to_rad(r.rate_dps) * r.axis_box);
    time_base.segment<3>(r0) = -(k_box * in);
    Eigen::Vector3d e1 = r.axis_box
                             .cross(std::abs(r.axis_box.x()) < 0.9 ? Eigen::Vector3d::UnitX()
                                                                   : Eigen::Vector3d::UnitY())
                             .normalized();
    const Eigen::Vector3d e2 = r.axis_box.cross(e1);
    axis_error[r.orientation][0].segment<3>(r0) = k_box * (w * e1);
    axis_error[r.orientation][1].segment<3>(r0) = k_box * (w * e2);
  }
  p.random = {{"noise", noise}};
  p.systematic = {{"table rate", rate_scale, spec.table_rate_accuracy_ppm * 1e-6},
                  {"time base", time_base, spec.time_base_ppm * 1e-6}};
  const bool with_axes =
      std::all_of(runs.begin(), runs.end(), [](const RateRun& r) { return r.axes.has_value(); });
  const double p_rad = deg_to_rad(spec.table_position_sigma_deg);
  if (!with_axes)
    for (const auto& [o, v] : axis_error) {
      p.systematic.push_back({"table axis", v[0], p_rad});
      p.systematic.push_back({"table axis", v[1], p_rad});
    }
  return p;
}

// The reported parameters (ppm, urad, deg/h) as map * x + offset over every unknown: linear but
// for the sensors' scale factors, the rows' norms, linearised at x. With `columns` a subset, a
// parameter that needs an unknown not estimated is left out (a row's norm needs its whole row).
void rate_reported(const Eigen::VectorXd& x, const RateLayout& layout,
                   const std::vector<int>& orientations, const std::vector<Eigen::Index>& columns,
                   std::vector<std::pair<std::string, std::string>>& labels, Eigen::MatrixXd& map,
                   Eigen::VectorXd& offset) {
  const Eigen::Index n = layout.n();
  std::vector<bool> known(std::size_t(n), false);
  for (Eigen::Index c : columns)
    known[std::size_t(c)] = true;
  std::vector<Eigen::VectorXd> rows;
  std::vector<double> offsets;
  auto add = [&](std::string name, std::string unit, const std::vector<Eigen::Index>& uses,
                 Eigen::VectorXd row, double off) {
    for (Eigen::Index c : uses)
      if (!known[std::size_t(c)]) return;
    labels.push_back({std::move(name), std::move(unit)});
    rows.push_back(std::move(row));
    offsets.push_back(off);
  };
  auto unit_row = [&](Eigen::Index c, double scale) {
    Eigen::VectorXd row = Eigen::VectorXd::Zero(n);
    row(c) = scale;
    return row;
  };
  for (int i = 0; i < 3; ++i)
    add(std::string("gyro_sf_") + kAxis[i], "ppm", {4 * i}, unit_row(4 * i, 1e6), -1e6);
  if (layout.asym)
    for (int i = 0; i < 3; ++i)
      add(std::string("gyro_asym_") + kAxis[i], "ppm", {9 + i}, unit_row(9 + i, 1e6), 0);
  for (int t = 0; t < 6; ++t) {
    const auto [i, j] = kMisalignmentTerms[std::size_t(t)];
    add(std::string("gyro_box_") + misalignment_term_name(t), "urad", {3 * i + j},
        unit_row(3 * i + j, 1e6), 0);
  }
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector3d k_row = x.segment<3>(3 * i);
    const double norm = k_row.norm();
    Eigen::VectorXd row = Eigen::VectorXd::Zero(n);
    row.segment<3>(3 * i) = 1e6 * k_row / norm;
    add(std::string("gyro_sensor_sf_") + kAxis[i], "ppm", {3 * i, 3 * i + 1, 3 * i + 2}, row,
        (norm - 1) * 1e6 - row.segment<3>(3 * i).dot(k_row));
  }
  for (Eigen::Index o = 0; o < layout.no; ++o)
    for (int i = 0; i < 3; ++i)
      add(fmt::format("gyro_bias_o{}_{}", orientations[std::size_t(o)], kAxis[i]), "deg/h",
          {layout.bias_at(o) + i}, unit_row(layout.bias_at(o) + i, kDegPerHourPerRadPerSec), 0);
  map.resize(static_cast<Eigen::Index>(rows.size()), n);
  offset.resize(map.rows());
  for (std::size_t r = 0; r < rows.size(); ++r) {
    map.row(static_cast<Eigen::Index>(r)) = rows[r].transpose();
    offset(static_cast<Eigen::Index>(r)) = offsets[r];
  }
}

}  // namespace

Result<RateTransferResult> estimate_rate_transfer(const std::vector<RateRun>& runs,
                                                  const RateTransferOptions& options) {
  RIG_ASSIGN(const std::vector<int> orientations, check_rate_runs(runs, options));
  const RateLayout layout{options.estimate_asymmetry,
                          static_cast<Eigen::Index>(orientations.size())};
  const Eigen::Index n = layout.n(), m = 3 * static_cast<Eigen::Index>(runs.size());
  lsq::Problem full =
      rate_problem(runs, orientations, layout, options, Eigen::Matrix3d::Identity());
  const std::vector<Eigen::Index> columns =
      estimated_columns(layout, turned_axes(runs), options.turned_axes_only);
  // The unknowns estimated: a selection of the problem's columns (all of them by default).
  const auto nk = static_cast<Eigen::Index>(columns.size());
  Eigen::MatrixXd select = Eigen::MatrixXd::Zero(n, nk);
  lsq::Problem p = full;
  p.names.clear();
  for (Eigen::Index c = 0; c < nk; ++c) {
    select(columns[std::size_t(c)], c) = 1;
    p.names.push_back(full.names[std::size_t(columns[std::size_t(c)])]);
  }
  p.jacobian = full.jacobian * select;
  auto solved = lsq::solve(p);
  if (!solved)
    return Error(solved.error().code(),
                 "rate transfer: " + solved.error().message() +
                     "; turn about each housing axis (x, y and z) in both directions, at two "
                     "rates or more when the asymmetry is estimated (docs/methods.md §8)");
  Eigen::VectorXd x = Eigen::VectorXd::Zero(n);
  x(0) = x(4) = x(8) = 1;
  x += select * solved->step;
  // The sources through the solution's K_g^box (the step is the same: they weigh nothing).
  Eigen::Matrix3d k = Eigen::Matrix3d::Identity();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      k(i, j) = x(3 * i + j);
  p.systematic = rate_problem(runs, orientations, layout, options, k).systematic;
  solved = lsq::solve(p);
  if (!solved) return Error(solved.error().code(), "rate transfer: " + solved.error().message());
  solved->sources = merged(solved->sources);

  RateTransferResult result;
  result.orientations = orientations;
  const bool with_axes =
      std::all_of(runs.begin(), runs.end(), [](const RateRun& r) { return r.axes.has_value(); });
  for (int o : orientations) {
    const auto it = std::find_if(runs.begin(), runs.end(),
                                 [&](const RateRun& r) { return r.orientation == o; });
    result.orientation_axis_box.push_back(it->axis_box);
    result.orientation_axes.push_back(with_axes ? it->axes : std::nullopt);
  }
  result.gyro_matrix_box = k;
  if (layout.asym) result.scale_asymmetry = x.segment<3>(9);
  for (Eigen::Index o = 0; o < layout.no; ++o)
    result.bias_by_orientation.push_back(x.segment<3>(layout.bias_at(o)));

  std::vector<std::pair<std::string, std::string>> labels;
  Eigen::MatrixXd map;
  Eigen::VectorXd offset;
  rate_reported(x, layout, orientations, columns, labels, map, offset);
  const Eigen::MatrixXd map_k = map * select;  // over the estimated unknowns
  ImuFit& fit = result.fit;
  fit.covariance = map_k * solved->covariance * map_k.transpose();
  for (const auto& s : solved->sources)
    fit.sources.push_back({s.name, map_k * s.covariance * map_k.transpose()});
  fill_parameters(fit, labels, map * x + offset);

  const Eigen::VectorXd r = p.residual - p.jacobian * solved->step;
  fit.chi2 = r.dot(solved->weight * r);
  fit.dof = static_cast<int>(m - nk);
  fit.sigma0 = fit.dof > 0 ? std::sqrt(fit.chi2 / fit.dof) : 0;
  fit.condition_number = solved->condition_number;
  const Eigen::MatrixXd& noise = p.random.front().covariance;
  for (std::size_t k = 0; k < runs.size(); ++k) {
    const Eigen::Index r0 = 3 * static_cast<Eigen::Index>(k);
    const Eigen::Vector3d v = r.segment<3>(r0);
    fit.residuals.push_back({runs[k].name.empty() ? fmt::format("run{}", k) : runs[k].name,
                             "angular_rate", "deg/h", v * kDegPerHourPerRadPerSec,
                             normalised(v, noise.block<3, 3>(r0, r0))});
  }
  return result;
}

// ---- combination ----

ImuCalibration combine_calibration(const MultiPositionResult& mp, const RateTransferResult& rt) {
  const ImuFit& a = mp.fit;
  const ImuFit& b = rt.fit;
  const Eigen::Index na = static_cast<Eigen::Index>(a.parameters.size());
  const Eigen::Index nb = static_cast<Eigen::Index>(b.parameters.size());
  Eigen::VectorXd v(na + nb);
  for (Eigen::Index i = 0; i < na; ++i)
    v(i) = a.parameters[std::size_t(i)].value;
  for (Eigen::Index i = 0; i < nb; ++i)
    v(na + i) = b.parameters[std::size_t(i)].value;
  const int roll = a.index("misalignment_roll");
  const int sf_x = b.index("gyro_sf_x");
  const int asym_x = b.index("gyro_asym_x");
  const int box_xy = b.index("gyro_box_xy");
  // With the orientations' axis angles and the table's geometry estimated, the true axes follow
  // from the geometry; the nominal table is the estimated one less the estimate.
  const int geometry = a.index("table_middle_zero");
  const bool axes_known = geometry >= 0 && !rt.orientation_axes.empty() &&
                          std::all_of(rt.orientation_axes.begin(), rt.orientation_axes.end(),
                                      [](const auto& x) { return x.has_value(); });
  TableGeometry nominal = mp.table;
  if (geometry >= 0) {
    nominal.encoder_offset_deg.middle_deg -= v(geometry);
    nominal.inner_middle_nonorthogonality_deg -= v(geometry + 1);
    nominal.middle_outer_nonorthogonality_deg -= v(geometry + 2);
  }

  // The gyro matrix in sensor axes, from the values of both fits.
  auto gyro_matrix = [&](const Eigen::VectorXd& u) {
    Eigen::Matrix3d kbox = Eigen::Matrix3d::Identity();
    for (int i = 0; i < 3; ++i)
      kbox(i, i) = 1 + u(na + sf_x + i) * 1e-6;
    for (int t = 0; t < 6; ++t) {
      const auto [i, j] = kMisalignmentTerms[std::size_t(t)];
      kbox(i, j) = u(na + box_xy + t) * 1e-6;
    }
    if (axes_known) {
      // K_est u_nominal = K_true u_true for every orientation (the outer axis, z of the base).
      TableGeometry t = nominal;
      t.encoder_offset_deg.middle_deg += u(geometry);
      t.inner_middle_nonorthogonality_deg += u(geometry + 1);
      t.middle_outer_nonorthogonality_deg += u(geometry + 2);
      const auto no = static_cast<Eigen::Index>(rt.orientation_axes.size());
      Eigen::MatrixXd u_nominal(3, no), u_true(3, no);
      for (Eigen::Index o = 0; o < no; ++o) {
        const AxisAngles& axes = *rt.orientation_axes[std::size_t(o)];
        u_nominal.col(o) = rt.orientation_axis_box[std::size_t(o)];
        u_true.col(o) =
            housing_attitude(t, axes).transpose() * base_attitude(t) * Eigen::Vector3d::UnitZ();
      }
      kbox = kbox * u_nominal * u_true.transpose() * (u_true * u_true.transpose()).inverse();
    }
    const Eigen::Matrix3d c = dcm_from_euler({u(roll), u(roll + 1), u(roll + 2)});  // C_box^b
    return Eigen::Matrix3d(kbox * c.transpose());
  };
  std::vector<std::pair<std::string, std::string>> labels;
  std::vector<Eigen::Index> copied;
  for (Eigen::Index i = 0; i < na; ++i) {
    const auto& p = a.parameters[std::size_t(i)];
    if (p.name.rfind("accel_", 0) == 0 || p.name.rfind("misalignment_", 0) == 0 ||
        p.name.rfind("gyro_bias_", 0) == 0) {
      labels.push_back({p.name, p.unit});
      copied.push_back(i);
    }
  }
  for (int i = 0; i < 3; ++i)
    labels.push_back({std::string("gyro_sf_") + kAxis[i], "ppm"});
  if (asym_x >= 0)
    for (int i = 0; i < 3; ++i) {
      labels.push_back({std::string("gyro_asym_") + kAxis[i], "ppm"});
      copied.push_back(na + asym_x + i);
    }
  for (int t = 0; t < 6; ++t)
    labels.push_back({std::string("gyro_misalignment_") + misalignment_term_name(t), "urad"});
  const std::size_t n_copied_a = copied.size() - (asym_x >= 0 ? 3 : 0);
  auto f = [&](const Eigen::VectorXd& u) {
    Eigen::VectorXd out(static_cast<Eigen::Index>(labels.size()));
    Eigen::Index row = 0;
    for (std::size_t c = 0; c < n_copied_a; ++c)
      out(row++) = u(copied[c]);
    const Eigen::Matrix3d k = gyro_matrix(u);
    for (int i = 0; i < 3; ++i)
      out(row++) = (k(i, i) - 1) * 1e6;
    for (std::size_t c = n_copied_a; c < copied.size(); ++c)
      out(row++) = u(copied[c]);
    for (int t = 0; t < 6; ++t) {
      const auto [i, j] = kMisalignmentTerms[std::size_t(t)];
      out(row++) = k(i, j) * 1e6;
    }
    return out;
  };
  // The mount rides along in both tests and cancels in the gyro matrix: propagate without it,
  // then add it back to the misalignment angles alone.
  lsq::Solution joint;
  joint.covariance = Eigen::MatrixXd::Zero(na + nb, na + nb);
  Eigen::MatrixXd mount = Eigen::MatrixXd::Zero(na + nb, na + nb);
  for (const auto& s : a.sources) {
    if (s.name == "table mount") {
      mount.topLeftCorner(na, na) = s.covariance;
      continue;
    }
    joint.sources.push_back({s.name, embedded(s.covariance, 0, na + nb)});
  }
  for (const auto& s : b.sources)
    joint.sources.push_back({s.name, embedded(s.covariance, na, na + nb)});
  for (const auto& s : joint.sources)
    joint.covariance += s.covariance;
  Eigen::VectorXd steps(na + nb);
  for (Eigen::Index i = 0; i < na + nb; ++i)
    steps(i) = (i >= roll && i < roll + 3) || (geometry >= 0 && i >= geometry && i < geometry + 3)
                   ? 1e-5
                   : 1e-3;
  ImuCalibration out;
  Eigen::VectorXd values;
  std::vector<ImuErrorSource> sources;
  lsq::transform(v, steps, f, joint, values, out.fit.covariance, sources);
  Eigen::MatrixXd mount_out = Eigen::MatrixXd::Zero(values.size(), values.size());
  for (std::size_t c = 0; c < n_copied_a; ++c)
    for (std::size_t d = 0; d < n_copied_a; ++d)
      mount_out(Eigen::Index(c), Eigen::Index(d)) = mount(copied[c], copied[d]);
  out.fit.covariance += mount_out;
  sources.push_back({"table mount", mount_out});
  out.fit.sources = merged(sources);
  fill_parameters(out.fit, labels, values);
  out.fit.residuals = a.residuals;
  out.fit.residuals.insert(out.fit.residuals.end(), b.residuals.begin(), b.residuals.end());
  out.fit.chi2 = a.chi2 + b.chi2;
  out.fit.dof = a.dof + b.dof;
  out.fit.sigma0 = out.fit.dof > 0 ? std::sqrt(out.fit.chi2 / out.fit.dof) : 0;
  out.fit.condition_number = std::max(a.condition_number, b.condition_number);

  out.errors.accel = mp.accel;
  out.c_box_b = mp.c_box_b;
  out.errors.gyro = TriadErrors::from_matrix(gyro_matrix(v), mp.gyro_bias, rt.scale_asymmetry);
  return out;
}

}  // namespace rig::math
