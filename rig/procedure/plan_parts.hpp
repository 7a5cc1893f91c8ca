// The planner's parts, shared by its files: plan_timeline.cpp (each step's time on the
// table's and the INS's timeline), plan_sigma.cpp (the sigmas a perfect INS would give and
// what each pose contributes) and plan_order.cpp (the station order with the least travel);
// plan.cpp puts them together and writes the plan. Internal to rig/procedure.
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "rig/procedure/plan.hpp"

namespace rig::procedure::plan_detail {

using nlohmann::json;
inline constexpr double kInf = std::numeric_limits<double>::infinity();

/// printf-formatted text of one or two numbers: fmt("%.1f s", 2.25) == "2.2 s".
std::string fmt(const char* format, double a);
std::string fmt(const char* format, double a, double b);

/// Where a move sends the table: the commanded axes as the supervisor sends them.
Result<math::AxisAngles> move_target(const MoveStep& m, const RigLimits& limits);

struct MoveTime {
  double profile_s = 0;  // the slowest axis
  int slowest = -1;      // -1: nothing moves
  double distance_deg = 0;
};

/// The slowest axis's profile from `from` to `to`.
MoveTime move_time(const math::AxisAngles& from, const math::AxisAngles& to, double speed,
                   double accel, const RigLimits& limits);

/// The axes as the table reports them (continuous axes wrapped to +-180).
math::AxisAngles reported(const math::AxisAngles& a, const RigLimits& limits);
double speed_of(const MoveStep& m, const RigLimits& l);
double accel_of(const MoveStep& m, const RigLimits& l);

// The timeline: the table's axes and the INS's boot and alignment.
struct Timeline {
  explicit Timeline(const PlanOptions& o) : options(o) {}
  const PlanOptions& options;
  double t = 0;
  math::AxisAngles axes;
  bool powered = true;
  bool failed = false;  // the last step would fail (a wait or settle past its timeout)
  double booted_at = -kInf, aligned_at = -kInf;
  std::uint64_t alignment = 1;  // as the daemon counts them: one per boot

  void boot_at(double when) {
    powered = true;
    booted_at = when;
    aligned_at = when + options.timing.ins_align_s;
    ++alignment;
  }
  // The alignment a capture starting now belongs to; 0 if the INS is not aligned then.
  std::uint64_t alignment_now() const { return powered && aligned_at <= t + 1e-9 ? alignment : 0; }
};
/// Whether the procedure's first INS step is a power on (the INS starts off then).
bool switches_ins_on_first(const Procedure& p);

/// One step on the timeline: how long it takes, what it does to the table and the INS.
double advance(Timeline& tl, const Step& step, std::string& detail, std::vector<std::string>& notes,
               const std::string& label);

/// "main/3": a step in notes.
std::string label_of(Phase phase, std::size_t index);

struct Timing {
  std::vector<PlannedStep> steps;
  std::vector<std::string> notes;
  double total = 0, move = 0, ins = 0, settle = 0, capture = 0, other = 0, operator_time = 0;
  std::size_t prompts = 0;
};

/// Every step's time, as the engine would run them (a failing step stops setup/main).
Timing time_of(const Procedure& p, const PlanOptions& o);

/// The plan's sigmas, the final result and what each pose contributes (plan_sigma.cpp).
Result<void> predict_sigmas(const Procedure& procedure, const PlanOptions& options, Plan& plan);

/// The plan's order suggestions and the total with them (plan_order.cpp).
void suggest_order(const Procedure& procedure, const PlanOptions& options, Plan& plan);

}  // namespace rig::procedure::plan_detail
