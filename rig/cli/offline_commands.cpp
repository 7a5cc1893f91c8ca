#include "rig/cli/offline_commands.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "rig/base/number_text.hpp"
#include "rig/base/shown_text.hpp"
#include "rig/config/multipose_input.hpp"
#include "rig/config/sensor_spec.hpp"
#include "rig/math/compensation.hpp"
#include "rig/math/methods.hpp"
#include "rig/math/multipose.hpp"

namespace rig::cli {
namespace {

namespace rm = rig::math;
using nlohmann::json;

struct CommonOptions {
  bool json = false;
  std::string sensor;
  double limit_deg = 1.0;
};

struct ReversalOptions {
  double warn_deg = 2.0;
  double refuse_deg = 10.0;
};

/// The options of a reversal command: the two readings, as the command's option texts.
struct ReversalCommandOptions {
  CommonOptions common;
  ReversalOptions reversal;
  std::string before, after;
};

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t");
  if (b == std::string::npos) return {};
  const auto e = s.find_last_not_of(" \t");
  return s.substr(b, e - b + 1);
}

rig::Result<std::vector<double>> parse_numbers(const std::string& option, const std::string& text,
                                               std::size_t count, const std::string& shape) {
  std::vector<std::string> parts;
  std::size_t start = 0;
  while (true) {
    const auto comma = text.find(',', start);
    parts.push_back(trim(text.substr(start, comma == std::string::npos ? comma : comma - start)));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  if (parts.size() != count)
    return rig::Error(rig::Errc::invalid_argument, option + ": expected " + std::to_string(count) +
                                                       " comma-separated numbers " + shape +
                                                       ", got " + std::to_string(parts.size()) +
                                                       " in " + shown_text(text, 64));
  std::vector<double> values;
  for (const auto& p : parts) {
    char* end = nullptr;
    const double v = p.empty() ? 0 : std::strtod(p.c_str(), &end);
    if (p.empty() || end != p.c_str() + p.size())
      return rig::Error(rig::Errc::invalid_argument,
                        option + ": " + shown_text(p, 64) + " is not a number (in " +
                            shown_text(text, 64) + ", expected " + shape + ")");
    if (!std::isfinite(v))
      return rig::Error(rig::Errc::invalid_argument, option + ": " + shown_text(p, 64) +
                                                         " is not a finite number (in " +
                                                         shown_text(text, 64) + ")");
    values.push_back(v);
  }
  return values;
}

rig::Result<rm::Euler> parse_attitude(const std::string& option, const std::string& text) {
  auto v = parse_numbers(option, text, 3, "R,P,H (roll, pitch, heading in degrees)");
  if (!v) return v.error();
  const auto& n = *v;
  if (std::abs(n[1]) > 90)
    return rig::Error(
        rig::Errc::invalid_argument,
        option + ": pitch " + number_text::significant(n[1], 6) + " is outside [-90, 90]");
  return rm::Euler{n[0], n[1], n[2]};
}

rig::Result<rm::Euler> parse_misalignment(const std::string& option, const std::string& text) {
  auto v = parse_numbers(option, text, 3, "R,P,Y (roll, pitch, yaw misalignment in degrees)");
  if (!v) return v.error();
  return rm::Euler{(*v)[0], (*v)[1], (*v)[2]};
}

rig::Result<Eigen::Quaterniond> parse_quaternion(const std::string& option,
                                                 const std::string& text) {
  auto v = parse_numbers(option, text, 4, "W,X,Y,Z (unit quaternion, scalar first)");
  if (!v) return v.error();
  const Eigen::Quaterniond q((*v)[0], (*v)[1], (*v)[2], (*v)[3]);
  if (std::abs(q.norm() - 1.0) > 0.01)
    return rig::Error(rig::Errc::invalid_argument, option + ": not a unit quaternion (norm " +
                                                       number_text::significant(q.norm(), 6) +
                                                       "); give W,X,Y,Z with norm 1");
  return q.normalized();
}

json axis_json(const rm::AxisValues& a) {
  auto value = [](const std::optional<double>& v) { return v ? json(*v) : json(nullptr); };
  return json{{"roll", value(a.roll)}, {"pitch", value(a.pitch)}, {"yaw", value(a.yaw)}};
}

void print_method(const rm::MethodResult& r, bool as_json) {
  if (as_json) {
    const json out{{"method", r.method},
                   {"misalignment_deg", axis_json(r.misalignment_deg)},
                   {"raw_deg", axis_json(r.raw_deg)},
                   {"uncertainty_deg", axis_json(r.uncertainty_deg)}};
    std::cout << out.dump() << '\n';
    return;
  }
  auto cell = [](const std::optional<double>& v) {
    return v ? number_text::fixed(*v, 6) : std::string("-");
  };
  std::printf("method: %s (canonical sign: C_box^N = C_b^N * C_box^b; '-' = unobservable)\n",
              r.method.c_str());
  std::printf("%-6s %18s %12s %18s\n", "axis", "misalignment_deg", "raw_deg", "uncertainty_deg");
  const std::pair<const char*, std::optional<double> rm::AxisValues::*> axes[] = {
      {"roll", &rm::AxisValues::roll},
      {"pitch", &rm::AxisValues::pitch},
      {"yaw", &rm::AxisValues::yaw}};
  for (const auto& [name, member] : axes)
    std::printf("%-6s %18s %12s %18s\n", name, cell(r.misalignment_deg.*member).c_str(),
                cell(r.raw_deg.*member).c_str(), cell(r.uncertainty_deg.*member).c_str());
  if (!r.extra.empty()) std::printf("%-26s %12s %18s\n", "extra", "value_deg", "uncertainty_deg");
  for (const auto& e : r.extra)
    std::printf("%-26s %12s %18s\n", e.name.c_str(), number_text::fixed(e.value_deg, 6).c_str(),
                number_text::fixed(e.uncertainty_deg, 6).c_str());
  std::fflush(stdout);
}

void add_common(CLI::App* sub, CommonOptions& o) {
  sub->add_flag("--json", o.json, "print one JSON object instead of a table");
  sub->add_option("--sensor", o.sensor, "sensor spec YAML for the uncertainties");
  sub->add_option("--limit-deg", o.limit_deg, "misalignment limit per axis, degrees")
      ->capture_default_str();
}

void add_reversal(CLI::App* sub, ReversalOptions& o) {
  sub->add_option("--warn-deg", o.warn_deg, "warn when the pair is this far from a half turn")
      ->capture_default_str();
  sub->add_option("--refuse-deg", o.refuse_deg, "refuse when the pair is this far from it")
      ->capture_default_str();
}

// Validates the common options and loads the sensor spec; prints the error and returns nullopt
// on failure.
std::optional<rm::SensorSpec> prepare(const CommonOptions& o, CommandStatus& status) {
  if (!std::isfinite(o.limit_deg) || o.limit_deg <= 0) {
    status.usage_error("--limit-deg: must be a positive number of degrees, got " +
                       number_text::significant(o.limit_deg, 6));
    return std::nullopt;
  }
  if (o.sensor.empty()) return rm::SensorSpec{};
  auto spec = config::load_sensor_spec(o.sensor);
  if (!spec) {
    status.usage_error("--sensor: " + spec.error().message());
    return std::nullopt;
  }
  return *spec;
}

bool valid_thresholds(const ReversalOptions& r, CommandStatus& status) {
  if (!std::isfinite(r.warn_deg) || r.warn_deg < 0) {
    status.usage_error("--warn-deg: must be a non-negative number of degrees, got " +
                       number_text::significant(r.warn_deg, 6));
    return false;
  }
  if (!std::isfinite(r.refuse_deg) || r.refuse_deg < r.warn_deg) {
    status.usage_error("--refuse-deg: must be a number of degrees >= --warn-deg (" +
                       number_text::significant(r.warn_deg, 6) + "), got " +
                       number_text::significant(r.refuse_deg, 6));
    return false;
  }
  return true;
}

// Warns or refuses a reversal pair; returns false if refused (error printed).
bool accept_reversal(rm::ReversalAxis axis, const Eigen::Matrix3d& before,
                     const Eigen::Matrix3d& after, const std::string& option,
                     const ReversalOptions& r, CommandStatus& status) {
  const rm::ReversalCheck check = rm::check_reversal(axis, before, after);
  switch (rm::classify_reversal(check, r.warn_deg, r.refuse_deg)) {
    case rm::ReversalVerdict::ok:
      return true;
    case rm::ReversalVerdict::warn:
      std::cerr << "rigctl: warning: " << option << ": " << check.description << "; beyond "
                << number_text::significant(r.warn_deg, 6) << " deg (--warn-deg)\n";
      return true;
    case rm::ReversalVerdict::refuse:
      status.usage_error(option + ": " + check.description + "; refusing beyond " +
                         number_text::significant(r.refuse_deg, 6) + " deg (--refuse-deg)");
      return false;
  }
  return false;
}

bool within_limit(const rm::AxisValues& m, const CommonOptions& o, CommandStatus& status) {
  auto limit = rm::check_misalignment_limit(m, o.limit_deg);
  if (!limit) status.usage_error("--limit-deg: " + limit.error().message());
  return limit.ok();
}

// Finishes a method: limit check, then output.
void report(const rm::MethodResult& r, const CommonOptions& o, CommandStatus& status) {
  if (!within_limit(r.misalignment_deg, o, status)) return;
  print_method(r, o.json);
}

void add_rate_table(CLI::App* compute, CommandStatus& status) {
  struct Opts {
    CommonOptions common;
    std::string pose, measured;
  };
  auto o = std::make_shared<Opts>();
  auto* sub = compute->add_subcommand(
      "rate-table", "method 1: housing at a known table pose, INS attitude measured there");
  sub->add_option("--pose", o->pose, "housing pose R,P,H (C_box^N as Euler), degrees")->required();
  sub->add_option("--measured", o->measured, "INS attitude R,P,H (C_b^N as Euler), degrees")
      ->required();
  add_common(sub, o->common);
  sub->footer(
      "Examples:\n  rigctl compute rate-table --pose 180,0,0 --measured 179.88,0.05,359.8\n"
      "  rigctl compute rate-table --pose 0,0,90 --measured 0.12,-0.05,90.2 --json");
  sub->callback([o, &status] {
    auto spec = prepare(o->common, status);
    if (!spec) return;
    auto pose = parse_attitude("--pose", o->pose);
    if (!pose) return status.usage_error(pose.error().message());
    auto measured = parse_attitude("--measured", o->measured);
    if (!measured) return status.usage_error(measured.error().message());
    report(rm::method1_rate_table(rm::dcm_from_euler(*pose), rm::dcm_from_euler(*measured), *spec),
           o->common, status);
  });
}

void add_euler_reversal(CLI::App* compute, CommandStatus& status, bool level) {
  auto o = std::make_shared<ReversalCommandOptions>();
  auto* sub = compute->add_subcommand(
      level ? "level-reversal" : "roll-reversal",
      level ? "method 2: level, read, turned 180 deg about the vertical, read (roll, pitch)"
            : "method 4: read, rolled 180 deg about the housing x axis, read (pitch, yaw)");
  sub->add_option("--before", o->before, "INS attitude R,P,H before the turn, degrees")->required();
  sub->add_option("--after", o->after, "INS attitude R,P,H after the turn, degrees")->required();
  sub->footer(level ? "Example:\n  rigctl compute level-reversal --before 0.13,-0.04,10 --after "
                      "0.11,-0.06,190.2 --json"
                    : "Example:\n  rigctl compute roll-reversal --before 0,0.1,20 --after "
                      "180,-0.1,19.8");
  add_common(sub, o->common);
  add_reversal(sub, o->reversal);
  sub->callback([o, &status, level] {
    auto spec = prepare(o->common, status);
    if (!spec || !valid_thresholds(o->reversal, status)) return;
    auto before = parse_attitude("--before", o->before);
    if (!before) return status.usage_error(before.error().message());
    auto after = parse_attitude("--after", o->after);
    if (!after) return status.usage_error(after.error().message());
    const auto axis = level ? rm::ReversalAxis::vertical : rm::ReversalAxis::housing_x;
    if (!accept_reversal(axis, rm::dcm_from_euler(*before), rm::dcm_from_euler(*after), "--after",
                         o->reversal, status))
      return;
    report(level ? rm::method2_level_reversal(*before, *after, *spec)
                 : rm::method4_roll_reversal(*before, *after, *spec),
           o->common, status);
  });
}

void add_standing_reversal(CLI::App* compute, CommandStatus& status) {
  auto o = std::make_shared<ReversalCommandOptions>();
  auto* sub = compute->add_subcommand(
      "standing-reversal",
      "method 3: standing with x vertical, read, turned 180 deg about the vertical, read (yaw)");
  sub->add_option("--before-quat", o->before, "INS attitude quaternion W,X,Y,Z before the turn")
      ->required();
  sub->add_option("--after-quat", o->after, "INS attitude quaternion W,X,Y,Z after the turn")
      ->required();
  add_common(sub, o->common);
  sub->footer(
      "Example:\n  rigctl compute standing-reversal --before-quat 0.7071068,0,0.7071068,0 "
      "--after-quat 0,-0.7071068,0,0.7071068");
  add_reversal(sub, o->reversal);
  sub->callback([o, &status] {
    auto spec = prepare(o->common, status);
    if (!spec || !valid_thresholds(o->reversal, status)) return;
    auto before = parse_quaternion("--before-quat", o->before);
    if (!before) return status.usage_error(before.error().message());
    auto after = parse_quaternion("--after-quat", o->after);
    if (!after) return status.usage_error(after.error().message());
    const Eigen::Matrix3d a = before->toRotationMatrix(), b = after->toRotationMatrix();
    for (const auto& [option, c] : {std::pair{"--before-quat", a}, std::pair{"--after-quat", b}}) {
      const double off = rm::x_off_vertical_deg(c);
      if (off > o->reversal.refuse_deg)
        return status.usage_error(
            std::string(option) + ": the x axis is " + number_text::fixed(off, 3) +
            " deg from the vertical; a standing reversal needs it vertical "
            "(refusing beyond " +
            number_text::significant(o->reversal.refuse_deg, 6) + " deg, --refuse-deg)");
    }
    if (!accept_reversal(rm::ReversalAxis::vertical, a, b, "--after-quat", o->reversal, status))
      return;
    const bool x_up = a(2, 0) < 0;  // the x axis' down component is negative: x points up
    report(rm::method3_standing_reversal(*before, *after, x_up, *spec), o->common, status);
  });
}

void add_multi_pose(CLI::App* compute, CommandStatus& status) {
  struct Opts {
    CommonOptions common;
    std::string input;
    double level_sigma_deg = 0;
    double heading_sigma_deg = 0;
  };
  auto o = std::make_shared<Opts>();
  auto* sub = compute->add_subcommand(
      "multi-pose", "least squares over static poses: misalignment, accelerometer bias, base tilt");
  sub->add_option("--input", o->input, "poses and readings, JSON or CSV (docs/compute.md)")
      ->required();
  sub->footer("Example:\n  rigctl compute multi-pose --input docs/examples/six-poses.csv");
  sub->add_option("--level-sigma-deg", o->level_sigma_deg,
                  "1-sigma of each level reading (default: the file's, else the sensor spec's)");
  sub->add_option("--heading-sigma-deg", o->heading_sigma_deg,
                  "use every pose's heading with this 1-sigma");
  add_common(sub, o->common);
  sub->callback([o, &status] {
    auto spec = prepare(o->common, status);
    if (!spec) return;
    for (const auto& [name, v] : {std::pair{"--level-sigma-deg", o->level_sigma_deg},
                                  std::pair{"--heading-sigma-deg", o->heading_sigma_deg}})
      if (!std::isfinite(v) || v < 0)
        return status.usage_error(std::string(name) + ": must be a positive number of degrees");
    auto input = config::load_multipose_input(o->input);
    if (!input) return status.usage_error("--input: " + input.error().message());
    rm::MultiPoseOptions options;
    options.level_sigma_deg =
        input->level_sigma_deg.value_or(rm::reading_uncertainty(*spec).level_noise_deg);
    if (o->level_sigma_deg > 0) options.level_sigma_deg = o->level_sigma_deg;
    if (o->heading_sigma_deg > 0)
      for (auto& p : input->poses)
        if (!p.down_b) p.heading_sigma_deg = o->heading_sigma_deg;
    auto result = rm::estimate_multipose(input->poses, options);
    if (!result) return status.usage_error("--input: " + result.error().message());
    if (!o->common.json && !result->unobservable.empty()) {
      std::string names;
      for (const auto& n : result->unobservable)
        names += (names.empty() ? "" : ", ") + n;
      std::cerr << "rigctl: note: not observable from these poses: " << names << '\n';
    }
    report(result->method, o->common, status);
  });
}

void add_compensate(CLI::App& app, CommandStatus& status) {
  struct Opts {
    bool json = false;
    double limit_deg = 1.0;
    std::string misalignment, measured;
  };
  auto o = std::make_shared<Opts>();
  auto* sub = app.add_subcommand(
      "compensate", "apply a canonical misalignment to a measured attitude: C_b^N * C_box^b");
  sub->add_option("--misalignment", o->misalignment, "canonical misalignment R,P,Y, degrees")
      ->required();
  sub->footer("Example:\n  rigctl compensate --misalignment 0.12,-0.05,0.2 --measured 0.3,1.2,45");
  sub->add_option("--measured", o->measured, "INS attitude R,P,H (C_b^N as Euler), degrees")
      ->required();
  sub->add_flag("--json", o->json, "print one JSON object instead of a table");
  sub->add_option("--limit-deg", o->limit_deg, "misalignment limit per axis, degrees")
      ->capture_default_str();
  sub->callback([o, &status] {
    if (!std::isfinite(o->limit_deg) || o->limit_deg <= 0)
      return status.usage_error("--limit-deg: must be a positive number of degrees, got " +
                                number_text::significant(o->limit_deg, 6));
    auto m = parse_misalignment("--misalignment", o->misalignment);
    if (!m) return status.usage_error(m.error().message());
    auto measured = parse_attitude("--measured", o->measured);
    if (!measured) return status.usage_error(measured.error().message());
    auto limit =
        rm::check_misalignment_limit({m->roll_deg, m->pitch_deg, m->heading_deg}, o->limit_deg);
    if (!limit)
      return status.usage_error("--misalignment: " + limit.error().message() + " (--limit-deg " +
                                number_text::significant(o->limit_deg, 6) + ")");
    const rm::Euler out = rm::compensate(*measured, *m);
    if (o->json) {
      const json j{
          {"attitude_deg",
           {{"roll", out.roll_deg}, {"pitch", out.pitch_deg}, {"heading", out.heading_deg}}}};
      std::cout << j.dump() << '\n';
      return;
    }
    std::printf("compensated attitude (C_box^N = C_b^N * C_box^b)\n");
    std::printf("%-8s %14s\n", "axis", "attitude_deg");
    std::printf("%-8s %14s\n", "roll", number_text::fixed(out.roll_deg, 6).c_str());
    std::printf("%-8s %14s\n", "pitch", number_text::fixed(out.pitch_deg, 6).c_str());
    std::printf("%-8s %14s\n", "heading", number_text::fixed(out.heading_deg, 6).c_str());
    std::fflush(stdout);
  });
}

}  // namespace

void add_offline_commands(CLI::App& app, CommandStatus& status) {
  auto* compute = app.add_subcommand("compute", "compute the misalignment from readings");
  compute->callback([compute, &status] {
    if (compute->get_subcommands().empty())
      status.usage_error(
          "compute: give a method: rate-table, level-reversal, roll-reversal, "
          "standing-reversal or multi-pose (see rigctl compute --help)");
  });
  add_rate_table(compute, status);
  add_euler_reversal(compute, status, true);
  add_euler_reversal(compute, status, false);
  add_standing_reversal(compute, status);
  add_multi_pose(compute, status);
  add_compensate(app, status);
}

}  // namespace rig::cli
