#pragma once
// A calibration procedure: the YAML language (docs/procedures.md), its loader and its validator.
//
// Loading turns a file into a `Procedure` whose steps are concrete: parameters (`${name}`) are
// replaced by their values (defaults, or `--set name=value` overrides typed by the parameter's
// declared type), `repeat` loops are expanded, and every value has been type-checked. Validating
// then checks what needs the rig: poses reachable through the table kinematics and within each
// axis' travel, speeds and accelerations within the rig's limits, names defined before they are
// used, capture names unique, uploads from a source that gives all three axes. Nothing moves
// before both passed. Every problem is a `Diagnostic` with file:line (1-based), and all of them
// are collected, not only the first.
//
// Worked example (what `rigctl validate FILE --set capture_s=3` does):
//
//   rig::procedure::RigLimits limits{.geometry = rig.table_geometry()};
//   limits.travel[1] = {.min_deg = -95, .max_deg = 95};          // middle axis
//   auto checked = rig::procedure::validate_file("procedures/full-calibration.yaml",
//                                                {{"capture_s", "3"}}, limits);
//   if (!checked.ok()) {
//     for (const auto& d : checked.diagnostics) std::cerr << d.to_string() << '\n';
//     // procedures/full-calibration.yaml:14: move: pose pitch 120 is outside [-90, 90]
//     return 1;
//   }
//   run(*checked.procedure);
//
// Or in two steps, when the procedure is needed even without a rig (for `rigctl replay`):
//
//   auto procedure = rig::procedure::load_procedure("procedures/x.yaml", {});
//   if (!procedure) { std::cerr << procedure.error().message() << '\n'; return 1; }
//   auto problems = rig::procedure::validate(*procedure, limits);   // empty: valid
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "drivers/ins/ins_types.hpp"
#include "rig/base/result.hpp"
#include "rig/math/attitude.hpp"
#include "rig/math/table_kinematics.hpp"
#include "rig/procedure/rig_ops.hpp"

namespace rig::procedure {

/// Where something was written: file and 1-based line (0 when there is no line).
struct SourceLocation {
  std::string file;
  int line = 0;
};

/// One problem found while loading or validating, for a person to fix.
struct Diagnostic {
  std::string file;
  int line = 0;  ///< 1-based; 0 when the problem is not on a line (file missing)
  std::string message;

  /// "procedures/x.yaml:14: move: pose pitch 120 is outside [-90, 90]"
  std::string to_string() const;
  bool operator==(const Diagnostic&) const = default;
};

/// All diagnostics, one per line: the message of a failed `load_procedure`.
std::string to_string(const std::vector<Diagnostic>& diagnostics);

/// Drops repeated diagnostics (the same file, line and message: a repeat reports a mistake once
/// per iteration), keeping the first of each in order; linear in their number.
///   keep_first_of_each(d);   // {a, b, a, c} -> {a, b, c}
void keep_first_of_each(std::vector<Diagnostic>& diagnostics);

/// `--set name=value` overrides; each value is parsed as the parameter's declared type
/// ("3.5" for a number, "true" for a bool, "[0, 90, 180]" for a list, anything for a string).
using Overrides = std::map<std::string, std::string>;

enum class ParameterType { number, string, boolean, list };
std::string_view to_string(ParameterType type);

struct Parameter {
  std::string name;
  ParameterType type = ParameterType::number;
  nlohmann::json value;  ///< the value the run uses: the default or the override
  bool overridden = false;
  std::string unit;
  std::string description;
  std::optional<double> min, max;
  SourceLocation where;
};

enum class Method { rate_table, level_reversal, standing_reversal, roll_reversal };
/// "rate-table", "level-reversal", "standing-reversal", "roll-reversal" (the YAML spelling).
std::string_view to_string(Method method);
/// Which canonical axes a method observes: {roll, pitch, yaw}.
std::array<bool, 3> observed_axes(Method method);

struct PowerStep {
  bool on = true;
};
/// Switches the table's drives on or off. Moves never switch them on by themselves: a procedure
/// that moves has a `drives: {on: true}` step before its first move (the validator checks it).
struct DrivesStep {
  bool on = true;
};
struct WaitInsStep {
  InsCondition until = InsCondition::aligned;
  Seconds timeout{120};
};
/// Exactly one of `pose` (housing attitude, through the kinematics) and `axes` is set.
/// Without speed_dps/accel_dps2 a move runs at the rig's configured move profile (table.move
/// in its configuration); a procedure asks for less by giving them.
struct MoveStep {
  std::optional<math::Euler> pose;
  std::optional<math::AxisAngles> axes;
  MoveOptions options;
  /// The parameter speed_dps / accel_dps2 came from ("" when written on the step), so a limit
  /// that bites can name the --set that fixes it.
  std::string speed_parameter, accel_parameter;
};
struct SettleStep {
  SettleOptions options;
};
/// A capture's name is also its file name in the session (captures/<name>.csv, .json): 1 to 64
/// letters, digits, '_', '-' or '.', not starting with '.'. The loader, the API's `capture` and
/// the daemon all check it here.
///   check_capture_name("roll180");   // ok
///   check_capture_name("../x");      // Errc::invalid_argument "capture name '../x' ..."
Result<void> check_capture_name(std::string_view name);

/// A procedure's `name` is part of its runs' session ids (YYYYmmddTHHMMSSZ-<name>-<serial>,
/// rig/base/session_id.hpp) and of every message about a run: 1 to 64 letters, digits, '-' or
/// '_' (the session id's alphabet). The loader checks it, so `validate` refuses a bad name
/// before a run is started.
///   check_procedure_name("full-calibration");  // ok
///   check_procedure_name("my calibration");    // Errc::invalid_argument "procedure name 'my
///                                              //  calibration' is not allowed: ..."
inline constexpr std::size_t kMaxProcedureNameLength = 64;
Result<void> check_procedure_name(std::string_view name);

/// A capture's length is `duration_s: T`, or `until_sigma_deg: S, max_s: T, min_s: M`: it ends
/// once the standard error of its mean is at most S deg on every axis, not before M s (default
/// kDefaultMinCapture, so that an early estimate from a few batches cannot end it), and fails at
/// T with the sigma it reached (options.duration = T, options.min_duration = M). A step's own
/// form replaces the other form given in `defaults: capture:`.
inline constexpr Seconds kDefaultMinCapture{1};
/// The largest until_sigma_deg (the 1-sigma of the mean, deg) a capture may ask for.
inline constexpr double kMaxUntilSigmaDeg = 1;

/// The checks of the until-sigma form, shared by the loader and the API's `capture`, so a
/// procedure's capture step and a manual capture accept the same values:
///   check_until_sigma_deg(0.002);                    // ok
///   check_until_sigma_deg(0);                        // Errc::invalid_argument "until_sigma_deg
///                                                    //  must be above 0 and at most 1 deg ..."
///   check_capture_min_max(Seconds(5), Seconds(60));  // ok
///   check_capture_min_max(Seconds(90), Seconds(60)); // "min_s 90 s is above max_s 60 s"
Result<void> check_until_sigma_deg(double sigma_deg);
Result<void> check_capture_min_max(Seconds min, Seconds max);

struct CaptureStep {
  CaptureOptions options;
  double max_spread_deg = 0.05;  ///< measurement limit on the capture's spread
};
struct ComputeStep {
  Method method = Method::rate_table;
  std::string name;
  std::string capture;  ///< rate-table
  std::string before;   ///< reversal methods
  std::string after;
  bool x_up = true;  ///< standing-reversal: housing x axis points up
};
/// What an estimate fits: the misalignment from the attitude of many poses (multi-pose,
/// rig/math/multipose.hpp), or the sensors' own errors from the raw IMU means of static
/// positions (imu-multiposition, rig/math/imu_calibration.hpp, docs/methods.md §8).
/// gyro-rate-transfer: the gyros' scale factor, its asymmetry and their misalignment against the
/// housing from the raw IMU means of captures at constant rates (capture `rotate:`).
enum class EstimateModel { misalignment, imu_multiposition, gyro_rate_transfer };
/// "misalignment", "imu-multiposition", "gyro-rate-transfer" (the YAML spelling of `model:`).
std::string_view to_string(EstimateModel model);

/// The groups of an IMU estimate's parameters a tolerance applies to (each to x, y, z, or the
/// three non-orthogonality terms), with their units: the keys of an estimate's `tolerance:`.
inline constexpr std::array<std::string_view, 7> kImuToleranceGroups = {
    "accel_bias_ug", "accel_sf_ppm",  "accel_nonorth_urad",    "gyro_bias_dph",
    "gyro_sf_ppm",   "gyro_asym_ppm", "gyro_misalignment_urad"};
/// Whether `model` estimates the sensors' own errors (an IMU estimate, ImuEstimateRecord).
constexpr bool is_imu_model(EstimateModel model) {
  return model == EstimateModel::imu_multiposition || model == EstimateModel::gyro_rate_transfer;
}

struct EstimateStep {
  std::string name;
  std::vector<std::string> captures;
  EstimateModel model = EstimateModel::misalignment;
  /// imu-multiposition: the limit of |value| per group (kImuToleranceGroups); a group without
  /// one is reported, not judged.
  std::map<std::string, double> tolerance;
  /// imu-multiposition: every normalised residual (residual / its sigma) within this.
  double max_residual_sigma = 5;
};
/// Writes a result (`from`), or with `disable` the neutral set {0, 0, 0, disabled} so that the
/// following captures see the raw sensor (a calibration measures from uncompensated output), or
/// an explicit `set` (what `ins.restore` runs: the set a session recorded as found).
/// A declared parameter block's values to write (ins_types.hpp parameter_blocks(): "gyro",
/// "accel"), what `ins.restore` gives an upload besides the misalignment set.
struct BlockWrite {
  std::string key;
  ins::BlockValues values;
};
struct UploadStep {
  std::string from;      ///< a compute (rate-table) or estimate name; with `set`, a label
  bool disable = false;  ///< write {0, 0, 0, enabled = false} instead of `from`
  /// With `disable`: the blocks set neutral (all zero, disabled) besides the misalignment:
  /// `sensors: true` in the YAML, the gyro and accelerometer calibrations (the raw sensor).
  bool disable_sensors = false;
  /// Blocks written as given (with `set`, or alone: what `ins.restore` runs).
  std::vector<BlockWrite> blocks;
  std::optional<ins::ParameterSet> set;  ///< write these values instead of `from`
  Seconds off{2};                        ///< power-off time of the re-power
  Seconds boot_timeout{30};              ///< until the INS booted again
  std::optional<double> limit_deg;       ///< per-axis limit; default RigLimits/RunOptions
};
struct PowerCycleStep {
  Seconds off{2};
  Seconds boot_timeout{30};
};
struct VerifyStep {
  std::string name;
  std::string capture;
  std::optional<Eigen::Vector3d> tolerance_deg;  ///< roll, pitch, yaw; default RunOptions
};
/// The name `upload.from` and `report.final` take to mean "the best result of the run" (engine.hpp
/// BestChoice); no compute or estimate may be called so.
inline constexpr std::string_view kBestResult = "best";

/// The most results one comparison table takes (a report's `compare` list, or every result so
/// far when it gives none, or at the end of a run without a report step): the table holds every
/// pair, n (n - 1) / 2 of them, in result.json and the certificate. The validator refuses more.
inline constexpr std::size_t kMaxCompared = 64;

/// Asks the operator to do something by hand and waits for the answer: confirm (the run goes
/// on) or abort (the run is aborted). `text` says what to do; `picture` is a PNG or JPEG file in
/// the procedure's directory (the loader resolves it, see resolve_procedure_picture), shown by
/// the dashboard; `timeout` is how long the run waits before it ends as an error naming the
/// step; `expected` is the operator's time the plan counts (apart from the machine's).
///   - name: turn-180
///     prompt: {text: "Turn the INS 180 deg on the plate", picture: plate.png, timeout_s: 600,
///              expected_s: 60}
inline constexpr Seconds kDefaultPromptTimeout{600};
inline constexpr Seconds kMaxPromptTimeout{86400};
inline constexpr Seconds kDefaultPromptExpected{60};
inline constexpr std::size_t kMaxPromptTextBytes = 2000;
/// A station on a manual fixture (`station: {fixture: surface-plate, pose: {heading: 180},
/// prompt: "..."}`) is a prompt that checks, once the operator confirmed, from the INS's own
/// attitude that the housing was put where the prompt asked: the angle it turned since the
/// fixture's previous station must be the angle between the two poses within `tolerance_deg`,
/// the INS held still (`settle`). The first station on a fixture is a placing: nothing to
/// compare with, only steady. Otherwise rigd says what it saw and prompts again, at most
/// `max_prompts` times.
///   - station: {name: h180, fixture: surface-plate, pose: {heading: 180},
///               prompt: "Turn the INS 180 deg about its vertical on the plate"}
inline constexpr double kDefaultTurnToleranceDeg = 10;
inline constexpr int kDefaultFixturePrompts = 5;
struct FixtureCheck {
  std::string fixture;  ///< a name in the rig configuration's `fixtures:`
  math::Euler pose;     ///< the housing's pose on the fixture, as the station gives it
  double tolerance_deg = kDefaultTurnToleranceDeg;
  int max_prompts = kDefaultFixturePrompts;
  /// The station's wait_ins (the INS streaming, aligned) and settle options: the check waits
  /// for the INS as the station does, then for it to hold still after the hands left it.
  InsCondition until = InsCondition::aligned;
  Seconds wait_timeout{120};
  SettleOptions settle;
};

struct PromptStep {
  std::string text;
  std::string picture;       ///< as written in the file, "" = none
  std::string picture_path;  ///< the canonical file it names (set by the loader)
  Seconds timeout = kDefaultPromptTimeout;
  std::optional<Seconds> expected;      ///< unset: the plan assumes kDefaultPromptExpected
  std::optional<FixtureCheck> fixture;  ///< set: a station on a manual fixture
};

struct ReportStep {
  std::vector<std::string> compare;  ///< compute/estimate names for the comparison table
  std::string final_name;            ///< the result reported as the misalignment ("" = default)
};

using StepAction =
    std::variant<PowerStep, DrivesStep, WaitInsStep, MoveStep, SettleStep, CaptureStep, ComputeStep,
                 EstimateStep, UploadStep, PowerCycleStep, VerifyStep, ReportStep, PromptStep>;

/// The YAML keys of the step kinds, in the order of StepAction's alternatives: the one list.
inline constexpr std::array<std::string_view, std::variant_size_v<StepAction>> kStepKinds = {
    "power",    "drives", "wait_ins",    "move",   "settle", "capture", "compute",
    "estimate", "upload", "power_cycle", "verify", "report", "prompt"};

/// The YAML key of a step kind: "power", "wait_ins", "move", ..., "report".
constexpr std::string_view step_kind(const StepAction& action) {
  return kStepKinds[action.index()];
}

namespace detail {
template <class S, class... Kinds>
constexpr std::size_t alternative_index(const std::variant<Kinds...>*) {
  constexpr bool same[] = {std::is_same_v<S, Kinds>...};
  for (std::size_t i = 0; i < sizeof...(Kinds); ++i)
    if (same[i]) return i;
  return sizeof...(Kinds);  // not a step type: kStepKinds[] below does not compile
}
}  // namespace detail

/// The YAML key of the step type S, from kStepKinds: kStepKindOf<CaptureStep> == "capture".
template <class S>
inline constexpr std::string_view kStepKindOf =
    kStepKinds[detail::alternative_index<S>(static_cast<const StepAction*>(nullptr))];

struct Step {
  std::string name;  ///< the step's `name:` or one made from what it does ("capture roll180")
  std::optional<bool> stop_on_failure;  ///< unset: the procedure's
  SourceLocation where;
  StepAction action;

  std::string_view kind() const { return step_kind(action); }
};

enum class Phase { setup, main, teardown };
std::string_view to_string(Phase phase);

struct Procedure {
  std::string name;
  std::string description;
  std::string file;         ///< the path it was loaded from (or the name given to load_text)
  std::string source_text;  ///< the YAML as read, kept for the session
  std::vector<Parameter> parameters;
  std::vector<Step> setup, main, teardown;  ///< repeats expanded, parameters substituted
  bool stop_on_failure = true;

  const std::vector<Step>& steps(Phase phase) const;
  /// The parameter values the run uses, {name: value}.
  nlohmann::json parameter_values() const;
};

/// The most steps a procedure may have once its repeats and stations are expanded, unless the
/// rig's configuration says otherwise (`limits.max_steps`); a procedure beyond it is refused
/// before it is expanded, with its count. The configuration may raise it up to the ceiling (a
/// step takes a few hundred bytes in rigd, and every step is checked, planned and run).
inline constexpr std::size_t kDefaultMaxSteps = 10000;
inline constexpr std::size_t kMaxStepsCeiling = 100000;

/// Whether `steps` (after expansion) is within `max_steps`; the error says by how much and what
/// to do:
///   check_step_count(12000, 10000)  // Errc::invalid_argument "procedure has 12,000 steps after
///                                   //  expanding repeat and station, more than limits.max_steps
///                                   //  10,000: split it or raise the limit ..."
Result<void> check_step_count(std::uint64_t steps, std::size_t max_steps);

/// What a file gave: the procedure (as far as it could be read) and every problem found.
struct Loaded {
  Procedure procedure;
  std::vector<Diagnostic> diagnostics;
  bool ok() const { return diagnostics.empty(); }
};

/// Parses YAML text; `file` names it in diagnostics. Never throws. A procedure that has more
/// than `max_steps` steps once expanded is refused with its count before it is expanded (one
/// diagnostic, no steps): see check_step_count. The work grows linearly with the text and the
/// steps.
///   auto loaded = parse_procedure("name: x\nmain:\n  - power: {on: true}\n", "x.yaml", {});
///   // loaded.ok(), loaded.procedure.main[0].kind() == "power"
Loaded parse_procedure(std::string_view text, const std::string& file, const Overrides& overrides,
                       std::size_t max_steps = kDefaultMaxSteps);

/// Reads and parses a file. The error (Errc::invalid_argument, or not_found when the file is
/// missing) lists every diagnostic, one "file:line: message" per line.
Result<Procedure> load_procedure(const std::string& path, const Overrides& overrides,
                                 std::size_t max_steps = kDefaultMaxSteps);

/// Travel of one table axis; unset bounds = unlimited (a continuous axis).
struct AxisTravel {
  std::optional<double> min_deg;
  std::optional<double> max_deg;
  /// The axis' own rate and acceleration limits (limits.axes); unset: RigLimits' lowest.
  std::optional<double> max_rate_dps{}, max_accel_dps2{};
};

/// A fixture other than the table (`fixtures:` in the rig configuration): a surface plate, an
/// airframe. A manual fixture is one the operator moves the INS on, by hand; what is known of it
/// enters the uncertainty of the methods computed from its captures (docs/methods.md):
/// `flatness_sigma_deg`, the plate's tilt between the places the housing stands on (1 sigma),
/// `reseat_sigma_deg`, how well the housing returns against the fixture's stops after a turn.
struct FixtureSpec {
  std::string kind = "manual";  ///< the only kind so far
  double flatness_sigma_deg = 0;
  double reseat_sigma_deg = 0;
};

/// What the validator knows about the rig: its geometry and soft limits.
struct RigLimits {
  math::TableGeometry geometry{};
  std::array<AxisTravel, 3> travel{};  ///< index: inner, middle, outer
  double max_speed_dps = 60;
  double max_accel_dps2 = 60;
  /// The rig's move profile for moves that give no speed/acceleration (table.move).
  double move_speed_dps = 20;
  double move_accel_dps2 = 20;
  double misalignment_limit_deg = 1.0;       ///< per axis, for uploads
  std::size_t max_steps = kDefaultMaxSteps;  ///< limits.max_steps
  /// False for a bench without a table (`table: none`): a procedure that moves or switches the
  /// drives is refused; stations on manual fixtures need no table.
  bool has_table = true;
  /// The rig's fixtures; unset when the rig is not known (`rigctl validate` without --config),
  /// then a station's fixture name is not checked.
  std::optional<std::map<std::string, FixtureSpec>> fixtures;
};

/// Checks everything that needs the rig or the whole procedure (names, poses, limits, upload
/// sources). Empty: valid.
///   auto problems = validate(procedure, limits);
///   // {"x.yaml:9: compute m1: capture 'roll180' is not defined before this step"}
std::vector<Diagnostic> validate(const Procedure& procedure, const RigLimits& limits);

struct Validation {
  std::optional<Procedure> procedure;  ///< set when the file could be read, even if invalid
  std::vector<Diagnostic> diagnostics;
  bool ok() const { return procedure.has_value() && diagnostics.empty(); }
  /// Every diagnostic, one per line ("valid" when there is none).
  std::string message() const;
};

/// Load + validate: what `rigctl validate FILE --set k=v` and `procedure.validate` call.
Validation validate_file(const std::string& path, const Overrides& overrides,
                         const RigLimits& limits);
/// The same for text (tests, the control API when it is handed a document).
Validation validate_text(std::string_view text, const std::string& file, const Overrides& overrides,
                         const RigLimits& limits);

}  // namespace rig::procedure
