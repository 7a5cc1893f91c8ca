#pragma once
// The table's axis vocabulary, in one place: the axes and their names, which axes a 2- or
// 3-axis table has, and move targets — a housing pose {roll, pitch, heading} or table axis
// angles {inner, middle, outer} — with the one rule that the procedure loader, the control API
// and rigctl all apply to them (each front end reads its numbers its own way, then hands them
// here).
//
// Rules (docs/procedures.md#move, docs/api.md#tablemove):
//   - a pose needs roll, pitch and heading; roll and heading in [-360, 360], pitch in [-90, 90];
//   - axes need inner and outer; middle is optional (0) and must be 0 on a 2-axis table; each
//     in [-360, 360]. A continuous axis takes the shortest way to its target (the controller
//     does; docs/icd.md#a-rate-table-modbus): 350 and -10 are the same place;
//   - nothing else, no key twice, every number finite.
//
// Worked example:
//
//   using namespace rig::table;
//   auto pose = pose_from({{"roll", 180}, {"pitch", 0}, {"heading", 0}});     // Euler{180, 0, 0}
//   auto bad = pose_from({{"roll", 0}, {"pitch", 120}, {"heading", 0}});
//   // Error "pitch 120 is outside [-90, 90]"
//   auto axes = axes_from({{"inner", 0}, {"outer", 350}});                    // {0, 0, 350}
//   auto cli = target_from_text(TargetKind::axes, "0,0,350");                 // inner, middle,
//   outer check_table_axes(*axes, 2);                                               // ok
//   axis_from_name("middle");                                                 // Axis::middle
//   table_axes(2);                                                            // {inner, outer}
#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "rig/base/result.hpp"
#include "rig/math/attitude.hpp"
#include "rig/math/table_kinematics.hpp"

namespace rig::table {

/// docs/icd.md §A axis index: 0 inner (roll), 1 middle (pitch/tilt), 2 outer (heading).
enum class Axis : int { inner = 0, middle = 1, outer = 2 };
inline constexpr std::array<Axis, 3> kAllAxes = {Axis::inner, Axis::middle, Axis::outer};

/// "inner", "middle", "outer".
std::string_view to_string(Axis axis);
/// The axis a name means, or nullopt.
std::optional<Axis> axis_from_name(std::string_view name);
/// The axes a table of `axis_count` axes has: 2 -> {inner, outer}, otherwise all three.
std::vector<Axis> table_axes(int axis_count);

/// The range a target's angles may take (travel limits are the rig's, checked elsewhere).
inline constexpr double kTargetMinDeg = -360, kTargetMaxDeg = 360;
inline constexpr double kPitchMinDeg = -90, kPitchMaxDeg = 90;

enum class TargetKind { pose, axes };
/// "pose" or "axes".
std::string_view to_string(TargetKind kind);

/// Numbers by key, as a front end read them, in the order given.
using TargetValues = std::vector<std::pair<std::string, double>>;

/// A housing pose from {roll, pitch, heading}. Errors (Errc::invalid_argument) name the key:
/// "missing required key 'heading' (a pose is roll, pitch, heading)", "unknown key 'yaw';
/// allowed keys: roll, pitch, heading", "roll 1e+300 is outside [-360, 360]".
Result<math::Euler> pose_from(const TargetValues& values);
/// Table axis angles from {inner, middle?, outer}.
Result<math::AxisAngles> axes_from(const TargetValues& values);

/// Exactly one of a pose and axis angles.
struct MoveTarget {
  std::optional<math::Euler> pose;
  std::optional<math::AxisAngles> axes;
  /// "pose roll 180, pitch 0, heading 0" / "axes inner 0, middle 0, outer 350"
  std::string text() const;
};

/// rigctl's text: "ROLL,PITCH,HEADING" for a pose; "INNER,OUTER" or "INNER,MIDDLE,OUTER" for
/// axes. Spaces are allowed around the numbers.
Result<MoveTarget> target_from_text(TargetKind kind, std::string_view text);

/// Axis angles a table of `axis_count` axes can take: a 2-axis table has no middle axis, so
/// its middle angle must be 0 ("this is a 2-axis table: it has no middle axis; give middle 0").
Result<void> check_table_axes(const math::AxisAngles& axes, int axis_count);

}  // namespace rig::table
