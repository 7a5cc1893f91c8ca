#include "drivers/table/axes.hpp"

#include <fmt/format.h>

#include <charconv>
#include <cmath>

#include "rig/base/shown_text.hpp"

namespace rig::table {

std::string_view to_string(Axis axis) {
  switch (axis) {
    case Axis::inner:
      return "inner";
    case Axis::middle:
      return "middle";
    case Axis::outer:
      return "outer";
  }
  return "?";
}

std::optional<Axis> axis_from_name(std::string_view name) {
  for (Axis a : kAllAxes)
    if (to_string(a) == name) return a;
  return std::nullopt;
}

std::vector<Axis> table_axes(int axis_count) {
  if (axis_count == 2) return {Axis::inner, Axis::outer};
  return {kAllAxes.begin(), kAllAxes.end()};
}

std::string_view to_string(TargetKind kind) {
  return kind == TargetKind::pose ? "pose" : "axes";
}

namespace {

struct Key {
  std::string_view name;
  bool required;
  double min, max;
};

Result<std::array<double, 3>> take(const TargetValues& values, const std::array<Key, 3>& keys,
                                   std::string_view what) {
  const std::string list = fmt::format("{}, {}, {}", keys[0].name, keys[1].name, keys[2].name);
  std::array<double, 3> out{0, 0, 0};
  std::array<bool, 3> seen{false, false, false};
  for (const auto& [key, value] : values) {
    std::size_t k = 0;
    while (k < keys.size() && keys[k].name != key)
      ++k;
    if (k == keys.size())
      return Error(Errc::invalid_argument,
                   fmt::format("unknown key '{}'; allowed keys: {}", key, list));
    if (seen[k]) return Error(Errc::invalid_argument, fmt::format("'{}' is given twice", key));
    seen[k] = true;
    if (!std::isfinite(value) || value < keys[k].min || value > keys[k].max)
      return Error(Errc::invalid_argument, fmt::format("{} {:g} is outside [{:g}, {:g}]", key,
                                                       value, keys[k].min, keys[k].max));
    out[k] = value;
  }
  for (std::size_t k = 0; k < keys.size(); ++k)
    if (keys[k].required && !seen[k])
      return Error(Errc::invalid_argument,
                   fmt::format("missing required key '{}' ({} is {})", keys[k].name, what, list));
  return out;
}

}  // namespace

Result<math::Euler> pose_from(const TargetValues& values) {
  auto v = take(values,
                {Key{"roll", true, kTargetMinDeg, kTargetMaxDeg},
                 Key{"pitch", true, kPitchMinDeg, kPitchMaxDeg},
                 Key{"heading", true, kTargetMinDeg, kTargetMaxDeg}},
                "a pose");
  if (!v) return v.error();
  return math::Euler{(*v)[0], (*v)[1], (*v)[2]};
}

Result<math::AxisAngles> axes_from(const TargetValues& values) {
  auto v = take(values,
                {Key{"inner", true, kTargetMinDeg, kTargetMaxDeg},
                 Key{"middle", false, kTargetMinDeg, kTargetMaxDeg},
                 Key{"outer", true, kTargetMinDeg, kTargetMaxDeg}},
                "axes");
  if (!v) return v.error();
  return math::AxisAngles{(*v)[0], (*v)[1], (*v)[2]};
}

std::string MoveTarget::text() const {
  if (pose)
    return fmt::format("pose roll {:g}, pitch {:g}, heading {:g}", pose->roll_deg, pose->pitch_deg,
                       pose->heading_deg);
  if (axes)
    return fmt::format("axes inner {:g}, middle {:g}, outer {:g}", axes->inner_deg,
                       axes->middle_deg, axes->outer_deg);
  return "no target";
}

Result<MoveTarget> target_from_text(TargetKind kind, std::string_view text) {
  std::vector<double> numbers;
  std::size_t start = 0;
  while (start <= text.size()) {
    std::size_t comma = text.find(',', start);
    if (comma == std::string_view::npos) comma = text.size();
    std::string_view part = text.substr(start, comma - start);
    while (!part.empty() && part.front() == ' ')
      part.remove_prefix(1);
    while (!part.empty() && part.back() == ' ')
      part.remove_suffix(1);
    if (!part.empty() && part.front() == '+') part.remove_prefix(1);
    double value = 0;
    auto [end, ec] = std::from_chars(part.data(), part.data() + part.size(), value);
    if (part.empty() || ec != std::errc() || end != part.data() + part.size() ||
        !std::isfinite(value))
      return Error(Errc::invalid_argument, shown_text(part, 40) + " is not a number");
    numbers.push_back(value);
    if (numbers.size() > 3) break;
    start = comma + 1;
  }
  MoveTarget t;
  if (kind == TargetKind::pose) {
    if (numbers.size() != 3)
      return Error(Errc::invalid_argument, "give a pose as ROLL,PITCH,HEADING, e.g. 180,0,0");
    auto pose = pose_from({{"roll", numbers[0]}, {"pitch", numbers[1]}, {"heading", numbers[2]}});
    if (!pose) return pose.error();
    t.pose = *pose;
    return t;
  }
  TargetValues values;
  if (numbers.size() == 2)
    values = {{"inner", numbers[0]}, {"outer", numbers[1]}};
  else if (numbers.size() == 3)
    values = {{"inner", numbers[0]}, {"middle", numbers[1]}, {"outer", numbers[2]}};
  else
    return Error(Errc::invalid_argument,
                 "give axes as INNER,MIDDLE,OUTER (or INNER,OUTER on a 2-axis table), e.g. 0,0,90");
  auto axes = axes_from(values);
  if (!axes) return axes.error();
  t.axes = *axes;
  return t;
}

Result<void> check_table_axes(const math::AxisAngles& axes, int axis_count) {
  if (axis_count == 2 && axes.middle_deg != 0)
    return Error(Errc::invalid_argument,
                 fmt::format("this is a 2-axis table: it has no middle axis; give middle 0, not "
                             "{:g}",
                             axes.middle_deg));
  return ok();
}

}  // namespace rig::table
