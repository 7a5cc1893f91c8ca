#include "rig/math/multipose.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "rig/base/json_input.hpp"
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
};

std::string fmt_path(const std::string& source, const std::string& path) {
  return source + ": " + path;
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
  if (poses.size() < 2)
    return rig::Error(rig::Errc::invalid_argument,
                      "multi-pose needs at least 2 poses, got " + std::to_string(poses.size()));
  if (!(options.level_sigma_deg > 0) || !std::isfinite(options.level_sigma_deg))
    return rig::Error(rig::Errc::invalid_argument, "level sigma must be > 0 deg");
  if (!(options.common_rotation_sigma_deg >= 0) ||
      !std::isfinite(options.common_rotation_sigma_deg))
    return rig::Error(rig::Errc::invalid_argument, "common rotation sigma must be >= 0 deg");
  Problem problem{poses, {}, {}, {}, {}};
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

  std::vector<int> estimated = {0, 1, 2};
  if (options.estimate_accel_bias) estimated.insert(estimated.end(), {3, 4, 5});
  if (options.estimate_base_tilt) estimated.insert(estimated.end(), {6, 7});

  const std::size_t n_rows = problem.rows.size();
  // r = (observed - predicted)/sigma; H = d(predicted/sigma)/dx, so r(x + dx) ~ r - H dx.
  auto linearise = [&](const Vector8& x, const std::vector<int>& params, Eigen::MatrixXd& h,
                       Eigen::VectorXd& r) {
    h.resize(static_cast<Eigen::Index>(n_rows), static_cast<Eigen::Index>(params.size()));
    r = problem.residuals(x);
    const double step = 1e-7;
    for (std::size_t j = 0; j < params.size(); ++j) {
      Vector8 plus = x, minus = x;
      plus(params[j]) += step;
      minus(params[j]) -= step;
      h.col(static_cast<Eigen::Index>(j)) =
          -(problem.residuals(plus) - problem.residuals(minus)) / (2 * step);
    }
  };

  // Observability at the starting point.
  Vector8 x = Vector8::Zero();
  Eigen::MatrixXd h;
  Eigen::VectorXd r;
  linearise(x, estimated, h, r);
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
    if (eig.eigenvalues()(e) >= options.unobservable_threshold) continue;
    for (Eigen::Index j = 0; j < scale.size(); ++j)
      if (std::abs(eig.eigenvectors()(j, e)) > 0.05 && scale(j) > 0)
        unobservable[static_cast<std::size_t>(j)] = true;
  }
  std::vector<int> free;
  MultiPoseResult result;
  for (std::size_t j = 0; j < estimated.size(); ++j) {
    if (unobservable[j])
      result.unobservable.push_back(multipose_parameter_names()[estimated[j]]);
    else
      free.push_back(estimated[j]);
  }

  Eigen::MatrixXd cov_free;
  int iteration = 0;
  for (; iteration < options.max_iterations && !free.empty(); ++iteration) {
    linearise(x, free, h, r);
    const Eigen::MatrixXd n = h.transpose() * h;
    const Eigen::VectorXd dx = n.ldlt().solve(h.transpose() * r);
    for (std::size_t j = 0; j < free.size(); ++j)
      x(free[j]) += dx(static_cast<Eigen::Index>(j));
    if (dx.cwiseAbs().maxCoeff() < 1e-10) {
      ++iteration;
      break;
    }
  }
  linearise(x, free, h, r);
  result.iterations = iteration;
  result.residuals = n_rows;
  if (!free.empty()) {
    cov_free = (h.transpose() * h).inverse();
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
  return result;
}

namespace {

using nlohmann::json;

rig::Result<std::vector<double>> numbers(const json& j, std::size_t count,
                                         const std::string& where) {
  if (!j.is_array() || j.size() != count)
    return rig::Error(rig::Errc::invalid_argument,
                      where + " must be an array of " + std::to_string(count) + " numbers");
  std::vector<double> out;
  for (const auto& v : j) {
    if (!v.is_number())
      return rig::Error(rig::Errc::invalid_argument, where + " must contain only numbers");
    const double d = v.get<double>();
    if (!std::isfinite(d))
      return rig::Error(rig::Errc::invalid_argument, where + " must contain finite numbers");
    out.push_back(d);
  }
  return out;
}

rig::Result<double> positive(const json& j, const std::string& where) {
  if (!j.is_number() || !(j.get<double>() > 0) || !std::isfinite(j.get<double>()))
    return rig::Error(rig::Errc::invalid_argument, where + " must be a number > 0");
  return j.get<double>();
}

rig::Result<Eigen::Matrix3d> measured_quat(const std::vector<double>& q, const std::string& where) {
  const Eigen::Quaterniond quat(q[0], q[1], q[2], q[3]);
  if (std::abs(quat.norm() - 1) > 0.01)
    return rig::Error(rig::Errc::invalid_argument,
                      where + " is not a unit quaternion [w, x, y, z] (norm " +
                          std::to_string(quat.norm()) + ")");
  return Eigen::Matrix3d(quat.normalized().toRotationMatrix());
}

rig::Result<Euler> euler_checked(const std::vector<double>& v, const std::string& where) {
  if (std::abs(v[1]) > 90)
    return rig::Error(rig::Errc::invalid_argument, where + ": pitch outside [-90, 90]");
  return Euler{v[0], v[1], v[2]};
}

}  // namespace

rig::Result<MultiPoseInput> parse_multipose_json(const std::string& text,
                                                 const std::string& source) {
  auto parsed = rig::json_input::parse(text, source);
  if (!parsed) return parsed.error();
  const json root = std::move(*parsed);
  if (!root.is_object())
    return rig::Error(rig::Errc::invalid_argument, source + ": top level must be an object");
  MultiPoseInput input;
  std::optional<double> heading_sigma;
  TableGeometry table;
  bool have_table = false;
  for (const auto& [key, value] : root.items()) {
    if (key == "level_sigma_deg") {
      auto v = positive(value, fmt_path(source, key));
      if (!v) return v.error();
      input.level_sigma_deg = *v;
    } else if (key == "heading_sigma_deg") {
      auto v = positive(value, fmt_path(source, key));
      if (!v) return v.error();
      heading_sigma = *v;
    } else if (key == "table") {
      if (!value.is_object())
        return rig::Error(rig::Errc::invalid_argument, fmt_path(source, "table must be an object"));
      have_table = true;
      for (const auto& [tk, tv] : value.items()) {
        const std::string where = fmt_path(source, "table." + tk);
        if (!tv.is_number() || !std::isfinite(tv.get<double>()))
          return rig::Error(rig::Errc::invalid_argument, where + " must be a number");
        if (tk == "axes") {
          const double axes = tv.get<double>();
          if (axes != 2 && axes != 3)
            return rig::Error(rig::Errc::invalid_argument, where + " must be 2 or 3");
          table.axes = static_cast<int>(axes);
        } else if (tk == "base_azimuth_deg") {
          table.base_azimuth_deg = tv.get<double>();
        } else if (tk == "base_tilt_roll_deg") {
          table.base_tilt_roll_deg = tv.get<double>();
        } else if (tk == "base_tilt_pitch_deg") {
          table.base_tilt_pitch_deg = tv.get<double>();
        } else {
          return rig::Error(rig::Errc::invalid_argument,
                            where +
                                ": unknown key; known: axes, base_azimuth_deg, "
                                "base_tilt_roll_deg, base_tilt_pitch_deg");
        }
      }
    } else if (key != "poses") {
      return rig::Error(rig::Errc::invalid_argument, fmt_path(source, key) +
                                                         ": unknown key; known: level_sigma_deg, "
                                                         "heading_sigma_deg, table, poses");
    }
  }
  if (!root.contains("poses") || !root["poses"].is_array())
    return rig::Error(rig::Errc::invalid_argument, source + ": needs \"poses\": [ ... ]");
  std::size_t index = 0;
  for (const auto& item : root["poses"]) {
    const std::string at = "poses[" + std::to_string(index++) + "]";
    if (!item.is_object())
      return rig::Error(rig::Errc::invalid_argument, fmt_path(source, at) + " must be an object");
    PoseObservation pose;
    pose.heading_sigma_deg = heading_sigma;
    bool have_pose = false, have_measured = false;
    for (const auto& [key, value] : item.items()) {
      const std::string where = fmt_path(source, at + "." + key);
      if (key == "pose_deg" || key == "measured_deg") {
        auto v = numbers(value, 3, where);
        if (!v) return v.error();
        auto e = euler_checked(*v, where);
        if (!e) return e.error();
        (key == "pose_deg" ? pose.c_box_n : pose.c_b_n_measured) = dcm_from_euler(*e);
        (key == "pose_deg" ? have_pose : have_measured) = true;
      } else if (key == "axes_deg") {
        auto v = numbers(value, 3, where);
        if (!v) return v.error();
        if (!have_table)
          return rig::Error(rig::Errc::invalid_argument, where + " needs a \"table\" geometry");
        pose.c_box_n = housing_attitude(table, {(*v)[0], (*v)[1], (*v)[2]});
        have_pose = true;
      } else if (key == "measured_quat") {
        auto v = numbers(value, 4, where);
        if (!v) return v.error();
        auto c = measured_quat(*v, where);
        if (!c) return c.error();
        pose.c_b_n_measured = *c;
        have_measured = true;
      } else if (key == "down_b") {
        auto v = numbers(value, 3, where);
        if (!v) return v.error();
        pose.down_b = Eigen::Vector3d((*v)[0], (*v)[1], (*v)[2]);
        if (pose.down_b->norm() < 1e-9)
          return rig::Error(rig::Errc::invalid_argument, where + " has zero length");
        have_measured = true;
      } else if (key == "heading_sigma_deg") {
        auto v = positive(value, where);
        if (!v) return v.error();
        pose.heading_sigma_deg = *v;
      } else {
        return rig::Error(rig::Errc::invalid_argument,
                          where +
                              ": unknown key; known: pose_deg, axes_deg, measured_deg, "
                              "measured_quat, down_b, heading_sigma_deg");
      }
    }
    if (!have_pose)
      return rig::Error(rig::Errc::invalid_argument,
                        fmt_path(source, at) + " needs \"pose_deg\" or \"axes_deg\"");
    if (!have_measured)
      return rig::Error(
          rig::Errc::invalid_argument,
          fmt_path(source, at) + " needs \"measured_deg\", \"measured_quat\" or \"down_b\"");
    if (pose.down_b) pose.heading_sigma_deg.reset();
    input.poses.push_back(pose);
  }
  return input;
}

rig::Result<MultiPoseInput> parse_multipose_csv(const std::string& text,
                                                const std::string& source) {
  std::istringstream in(text);
  std::string line;
  int line_no = 0;
  std::vector<std::string> header;
  MultiPoseInput input;
  auto split = [](const std::string& s) {
    std::vector<std::string> out;
    std::string cell;
    std::istringstream cells(s);
    while (std::getline(cells, cell, ',')) {
      const auto b = cell.find_first_not_of(" \t\r");
      const auto e = cell.find_last_not_of(" \t\r");
      out.push_back(b == std::string::npos ? "" : cell.substr(b, e - b + 1));
    }
    if (!s.empty() && s.back() == ',') out.push_back("");
    return out;
  };
  static const std::vector<std::string> known = {
      "pose_roll_deg",      "pose_pitch_deg",       "pose_heading_deg", "measured_roll_deg",
      "measured_pitch_deg", "measured_heading_deg", "measured_qw",      "measured_qx",
      "measured_qy",        "measured_qz",          "heading_sigma_deg"};
  auto column = [&](const std::string& name) -> int {
    for (std::size_t i = 0; i < header.size(); ++i)
      if (header[i] == name) return static_cast<int>(i);
    return -1;
  };
  bool quat = false;
  while (std::getline(in, line)) {
    ++line_no;
    const std::string where = source + ":" + std::to_string(line_no) + ": ";
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    const auto cells = split(line);
    if (header.empty()) {
      header = cells;
      for (const auto& h : header)
        if (std::find(known.begin(), known.end(), h) == known.end())
          return rig::Error(rig::Errc::invalid_argument,
                            where + "unknown column '" + h +
                                "'; the header names pose_roll_deg, pose_pitch_deg, "
                                "pose_heading_deg and measured_*_deg or measured_q[wxyz]");
      for (const char* need : {"pose_roll_deg", "pose_pitch_deg", "pose_heading_deg"})
        if (column(need) < 0)
          return rig::Error(rig::Errc::invalid_argument,
                            where + "header lacks column '" + need + "'");
      quat = column("measured_qw") >= 0;
      const std::vector<std::string> measured =
          quat
              ? std::vector<std::string>{"measured_qw", "measured_qx", "measured_qy", "measured_qz"}
              : std::vector<std::string>{"measured_roll_deg", "measured_pitch_deg",
                                         "measured_heading_deg"};
      for (const auto& need : measured)
        if (column(need) < 0)
          return rig::Error(rig::Errc::invalid_argument,
                            where + "header lacks column '" + need + "'");
      continue;
    }
    if (cells.size() != header.size())
      return rig::Error(rig::Errc::invalid_argument,
                        where + "expected " + std::to_string(header.size()) + " values, got " +
                            std::to_string(cells.size()));
    auto value = [&](const std::string& name, double& out) -> rig::Result<void> {
      const std::string& cell = cells[static_cast<std::size_t>(column(name))];
      char* end = nullptr;
      out = std::strtod(cell.c_str(), &end);
      if (cell.empty() || end != cell.c_str() + cell.size() || !std::isfinite(out))
        return rig::Error(rig::Errc::invalid_argument,
                          where + name + " '" + cell + "' is not a finite number");
      return rig::ok();
    };
    double v[4] = {0, 0, 0, 0};
    PoseObservation pose;
    int i = 0;
    for (const char* name : {"pose_roll_deg", "pose_pitch_deg", "pose_heading_deg"}) {
      auto ok = value(name, v[i++]);
      if (!ok) return ok.error();
    }
    auto pose_e = euler_checked({v[0], v[1], v[2]}, where + "pose");
    if (!pose_e) return pose_e.error();
    pose.c_box_n = dcm_from_euler(*pose_e);
    i = 0;
    if (quat) {
      for (const char* name : {"measured_qw", "measured_qx", "measured_qy", "measured_qz"}) {
        auto ok = value(name, v[i++]);
        if (!ok) return ok.error();
      }
      auto c = measured_quat({v[0], v[1], v[2], v[3]}, where + "measured quaternion");
      if (!c) return c.error();
      pose.c_b_n_measured = *c;
    } else {
      for (const char* name : {"measured_roll_deg", "measured_pitch_deg", "measured_heading_deg"}) {
        auto ok = value(name, v[i++]);
        if (!ok) return ok.error();
      }
      auto e = euler_checked({v[0], v[1], v[2]}, where + "measured");
      if (!e) return e.error();
      pose.c_b_n_measured = dcm_from_euler(*e);
    }
    const int hs = column("heading_sigma_deg");
    if (hs >= 0 && !cells[static_cast<std::size_t>(hs)].empty()) {
      double s = 0;
      auto ok = value("heading_sigma_deg", s);
      if (!ok) return ok.error();
      if (!(s > 0))
        return rig::Error(rig::Errc::invalid_argument, where + "heading_sigma_deg must be > 0");
      pose.heading_sigma_deg = s;
    }
    input.poses.push_back(pose);
  }
  if (header.empty())
    return rig::Error(rig::Errc::invalid_argument, source + ": no header line and no poses");
  return input;
}

rig::Result<MultiPoseInput> load_multipose_input(const std::string& path) {
  std::ifstream in(path);
  if (!in) return rig::Error(rig::Errc::io, "cannot read multi-pose input '" + path + "'");
  std::stringstream s;
  s << in.rdbuf();
  const std::string text = s.str();
  const auto first = text.find_first_not_of(" \t\r\n");
  const bool is_json = (path.size() >= 5 && path.substr(path.size() - 5) == ".json") ||
                       (first != std::string::npos && text[first] == '{');
  return is_json ? parse_multipose_json(text, path) : parse_multipose_csv(text, path);
}

}  // namespace rig::math
