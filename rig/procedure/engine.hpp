#pragma once
// The procedure engine: runs a validated `Procedure` against a `RigOps` and records the run.
//
// Phases: setup, then main, then teardown. Teardown always runs (also after a failure, an error
// or an abort), and the engine itself always ends with `ops.stop_table()` (stop the table, hold)
// whatever teardown says. A step that fails (a measurement out of its limits) or errors (a rig
// call failed) stops setup/main when its `stop_on_failure` (default: the procedure's, default
// true) says so; the steps not run are recorded as skipped. A rig call returning
// `Errc::aborted` (or `ops.abort_requested()` between steps) aborts the run: the rest of
// setup/main is skipped, teardown runs.
//
// Outcome of the run: aborted if it was aborted; else error if a step errored; else fail if a
// step failed; else pass. `reason` is the abort reason, or the message of the first step that
// errored or failed (the supervisor's reason when the rig call carried it).
//
// What the steps compute (docs/methods.md):
// - compute rate-table: `method1_rate_table(capture.pose, capture.mean)`;
//   level-reversal / roll-reversal: the methods on the Euler angles of the capture means;
//   standing-reversal: on the mean quaternions.
// - estimate: the multi-pose least-squares estimator over the captures' (pose, mean) pairs;
//   with model imu-multiposition, the sensors' errors from the captures' raw IMU means
//   (math::estimate_multiposition), each parameter judged against its group's tolerance.
// - upload (all-or-nothing): range check (|axis| <= limit, default 1 deg), read the previous
//   pending and active sets (kept in the record for `ins.restore`), write, read back (must equal
//   at the wire's 1e-6 deg resolution), store, power-cycle and wait for boot-up, read the ACTIVE
//   set and the stored CRC back and compare with what was written and `ins::expected_crc()`.
//   Nothing is stored when the read-back before the store differs.
// - verify: the residual of the compensated attitude (the capture's mean C_out^N, which must be
//   compensated) against the table pose C_box^N, as Euler321 of (C_box^N)^T * C_out^N =
//   C_out^box: (roll, pitch, yaw) in the housing frame, each |value| <= tolerance.
//
// Worked example:
//
//   auto procedure = rig::procedure::load_procedure("procedures/full-calibration.yaml", {});
//   // ... validate(*procedure, limits) came back empty ...
//   rig::procedure::RunOptions options;
//   options.sensor = sensor_spec;                 // uncertainty model, default tolerances
//   RunRecord record = rig::procedure::run_procedure(*procedure, daemon_ops, options);
//   session.write("result.json", rig::procedure::to_result_json(record).dump(2));
//   // report.md: rig::daemon::report_markdown(record), from its template (rig/daemon)
//   // record.outcome == Outcome::pass, record.misalignment_deg == (0.12, -0.05, 0.2)
#include <Eigen/Core>
#include <chrono>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "drivers/ins/ins_types.hpp"
#include "rig/math/imu_fit.hpp"
#include "rig/math/imu_model.hpp"
#include "rig/math/methods.hpp"
#include "rig/procedure/procedure.hpp"
#include "rig/procedure/rig_ops.hpp"

namespace rig::procedure {

using Clock = std::chrono::system_clock;

enum class Outcome { pass, fail, aborted, error };
enum class StepOutcome { pass, fail, error, skipped, aborted };
std::string_view to_string(Outcome outcome);
std::string_view to_string(StepOutcome outcome);

/// One measured value with its unit and limits (OpenHTF-style). `value` is a number, a bool
/// or text; numeric limits are inclusive; `expected` (when set) must equal `value`.
struct Measurement {
  std::string name;
  nlohmann::json value;
  std::string unit;
  std::optional<double> low, high;
  nlohmann::json expected;  ///< null: no equality check
  bool pass = true;

  /// value <= high:   Measurement::at_most("spread_deg", 0.003, 0.05, "deg")
  static Measurement at_most(std::string name, double value, double high, std::string unit);
  /// a count of at least `low`:   Measurement::count_at_least("samples", 400, 1)
  static Measurement count_at_least(std::string name, std::size_t value, std::size_t low);
  /// low <= value <= high
  static Measurement within(std::string name, double value, double low, double high,
                            std::string unit);
  /// value == expected (numbers compared exactly, e.g. CRCs; text and bools likewise)
  static Measurement equals(std::string name, nlohmann::json value, nlohmann::json expected,
                            std::string unit = "");
};

struct StepRecord {
  Phase phase = Phase::main;
  std::size_t index = 0;  ///< within its phase, 0-based
  std::string name;
  std::string kind;
  SourceLocation where;
  Clock::time_point started{}, finished{};
  StepOutcome outcome = StepOutcome::skipped;
  std::vector<Measurement> measurements;
  std::string message;  ///< why it failed, errored or was skipped ("" when it passed)
};

/// One parameter block an upload wrote besides (or instead of) the misalignment set.
struct BlockUploadRecord {
  std::string key;  ///< "gyro", "accel"
  ins::BlockValues written;
  std::uint32_t expected_crc = 0;  ///< ins::block_crc(written)
  std::optional<ins::BlockValues> read_back, active;
  std::optional<std::uint32_t> stored_crc;
  std::optional<ins::BlockValues> previous_pending, previous_active;  ///< for ins.restore
};

struct UploadRecord {
  std::string from;  ///< the compute/estimate the values came from
  /// The misalignment set was written (false: the upload wrote sensor blocks only, and the
  /// misalignment fields below stay empty).
  bool misalignment = true;
  std::vector<BlockUploadRecord> blocks;
  ins::ParameterSet written;                   ///< rounded to the wire's 1e-6 deg
  std::optional<ins::ParameterSet> read_back;  ///< pending set read back before the store
  std::optional<ins::ParameterSet> active;     ///< active set read after the re-power
  std::optional<std::uint32_t> stored_crc;     ///< 0x2100/5 after the re-power
  std::uint32_t expected_crc = 0;              ///< ins::expected_crc(written)
  std::optional<ins::ParameterSet> previous_pending, previous_active;  ///< for ins.restore
  bool stored = false;
  bool pass = false;
  std::string message;
};

struct VerifyRecord {
  std::string name;
  std::string capture;
  Eigen::Vector3d residual_deg{0, 0, 0};  ///< roll, pitch, yaw in the housing frame
  Eigen::Vector3d tolerance_deg{0, 0, 0};
  bool compensated = false;  ///< every sample of the capture had compensation active
  bool pass = false;
};

/// One line of the method-comparison table: a - b per axis (absent where either lacks it),
/// with the combined 1-sigma and whether the pair agrees within `k` sigma.
struct ComparisonRecord {
  std::string a, b;
  math::AxisValues difference_deg;
  math::AxisValues bound_deg;  ///< the agreement bound the difference is held against
  bool agree = true;
};

/// How `best` (`upload: {from: best}`, `report: {final: best}`) chose its result: among the
/// results that give all three axes with an uncertainty, the one with the smallest
/// root-sum-square 1-sigma, held against every other result of the run on the axes they share
/// (the comparison's bound: max(k * combined 1-sigma, floor)). `chosen` is empty when there was
/// no candidate or the candidate disagreed with another result (`disagreements` then lists the
/// pairs; the step that asked for `best` fails and nothing is uploaded).
struct BestChoice {
  struct Candidate {
    std::string name;
    double sigma_rss_deg = 0;  ///< sqrt(u_roll^2 + u_pitch^2 + u_yaw^2)
  };
  std::string chosen;
  std::vector<Candidate> candidates;     ///< smallest uncertainty first
  std::vector<ComparisonRecord> checks;  ///< the candidate against every other result
  std::string why;                       ///< one sentence for the report
  bool ok() const { return !chosen.empty(); }
};

/// One prompt the run showed and how the operator answered it (result.json `prompts`).
struct PromptRecord {
  std::string step;  ///< "main/3"
  std::string name, text, picture;
  PromptAnswer answer;
};

/// The result of a compute or estimate step, by name.
struct ResultRecord {
  std::string name;
  std::string step_kind;      ///< "compute" or "estimate"
  math::MethodResult result;  ///< for an estimate: method "multi-pose"
  nlohmann::json details;     ///< extra values (plate tilt, bias, covariance, reversal check)
};

/// One parameter of an IMU estimate: its value and 1-sigma (from the fit's covariance), the
/// expanded uncertainty U = 2 sigma, and, when the step gives its group a tolerance, the
/// decision: simple acceptance, |value| <= tolerance (the rule of the verification residuals,
/// docs/certificate.md), with `near_limit` when |value| + U exceeds it.
struct ImuParameterRecord {
  std::string name;  ///< "accel_bias_x", ... (imu_calibration.hpp)
  std::string unit;
  double value = 0, sigma = 0;
  std::optional<double> tolerance;
  bool pass = true;
  bool near_limit = false;
  /// The uncertainty budget: each error source's 1-sigma on this parameter (math::ImuFit's
  /// sources: "noise", "table rate", "table axis", ...), in the parameter's unit.
  std::vector<std::pair<std::string, double>> budget;
};

/// An estimate of the sensors' own errors (EstimateStep model imu-multiposition or
/// gyro-rate-transfer).
struct ImuEstimateRecord {
  std::string name;
  std::string model;  ///< "imu-multiposition", "gyro-rate-transfer"
  std::vector<std::string> captures;
  std::vector<ImuParameterRecord> parameters;  ///< in the fit's order
  std::vector<math::ImuResidual> residuals;    ///< per capture, specific force and angular rate
  double chi2 = 0, sigma0 = 0;
  int dof = 0, iterations = 0;
  double max_residual_sigma = 5;    ///< the limit of every |normalised residual|
  double worst_residual_sigma = 0;  ///< the largest |normalised residual|
  std::string worst_residual;       ///< "p07 specific_force z"
  bool pass = true;                 ///< every judged parameter and every residual
  /// What an upload writes (SI, sensor axes): the accelerometers' bias, scale factor and
  /// non-orthogonality (yx, zx, zy) and the gyro bias; the gyros' scale factor and
  /// misalignment stay as they are (a rate test measures them).
  math::TriadErrors accel;
  Eigen::Vector3d gyro_bias = Eigen::Vector3d::Zero();
  /// gyro-rate-transfer: the gyros' scale factor, asymmetry and misalignment against the
  /// housing (K_g^box; bias zero: the per-orientation biases are in `parameters`).
  std::optional<math::TriadErrors> gyro_box;
};

struct RunRecord {
  std::string procedure;
  std::string file;
  nlohmann::json parameters = nlohmann::json::object();
  Outcome outcome = Outcome::error;
  std::string reason;
  Clock::time_point started{}, finished{};
  std::optional<ins::Identity> ins;
  std::vector<StepRecord> steps;
  std::vector<CaptureResult> captures;  ///< in the order taken
  std::vector<ResultRecord> results;    ///< computes and estimates, in order
  std::vector<ComparisonRecord> comparison;
  std::vector<UploadRecord> uploads;
  std::vector<VerifyRecord> verifies;
  std::vector<PromptRecord> prompts;                ///< the prompts answered, in order
  std::vector<ImuEstimateRecord> imu_estimates;     ///< the sensors' errors, in order
  std::optional<Eigen::Vector3d> misalignment_deg;  ///< the final canonical value, all 3 axes
  /// When no result has all three axes: the final result's observable axes (m2: roll, pitch).
  std::optional<math::AxisValues> partial_misalignment_deg;
  std::string final_source;        ///< the result the final value came from
  std::optional<BestChoice> best;  ///< set when a step asked for `best`
  bool stop_table_called = false;

  const CaptureResult* capture(const std::string& name) const;
  const ResultRecord* result(const std::string& name) const;
  const ImuEstimateRecord* imu_estimate(const std::string& name) const;
};

struct RunOptions {
  math::SensorSpec sensor{};  ///< uncertainty model of the methods
  /// The rig's nominal table model (its survey): an IMU estimate computes each position's pose
  /// from the axis angles the table reported, and estimates the table's geometry terms.
  math::TableGeometry table{};
  double misalignment_limit_deg = 1.0;  ///< upload range check, per axis
  /// Verify tolerance when the step gives none; default: `default_verify_tolerance(sensor)`.
  std::optional<Eigen::Vector3d> verify_tolerance_deg;
  double comparison_sigma = 3;          ///< pairs agree within k * combined 1-sigma
  double comparison_floor_deg = 0.005;  ///< ... or this, whichever is larger
  double reversal_refuse_deg = 10;      ///< a reversal pair further off errors the step
  /// Bound of the axis a reversal cannot see, for the second-order term of method 2
  /// (rig/math/methods.hpp); default misalignment_limit_deg. 0 leaves the term out.
  std::optional<double> reversal_unobserved_limit_deg;
  /// The rig's manual fixtures (`fixtures:` of its configuration): a reversal of two captures
  /// on one of them takes its flatness and re-seat terms instead of the table's pose terms.
  std::map<std::string, FixtureSpec> fixtures;
  /// Called after every step (the daemon logs it and sends progress).
  std::function<void(const StepRecord&)> on_step;
};

/// The sensor-limited verification bound: 3 * sqrt(2) times the per-reading level (roll,
/// pitch) and heading (yaw) uncertainty (the calibration reading and the verification reading
/// each contribute one), e.g. about (0.025, 0.025, 0.2) deg for the default spec.
Eigen::Vector3d default_verify_tolerance(const math::SensorSpec& sensor);

/// Runs the procedure on the calling thread. Never throws; every failure is in the record.
RunRecord run_procedure(const Procedure& procedure, RigOps& ops, const RunOptions& options);

/// The run record as result.json (see docs/procedures.md for every key).
nlohmann::json to_result_json(const RunRecord& record);
/// The computed keys of result.json only: methods, comparison_deg, verify, misalignment_deg,
/// final (what recompute_results compares; no captures or steps, so it costs what the results
/// do, not what the run's length does).
///   to_computed_json(record)["methods"] == to_result_json(record)["methods"]
nlohmann::json to_computed_json(const RunRecord& record);
/// A time as result.json writes it: UTC with milliseconds; "" for the epoch (not known).
///   iso_time(Clock::from_time_t(1798000000))  // "2026-12-23T04:26:40.000Z"
std::string iso_time(Clock::time_point t);

/// A capture summary as stored in result.json / the session, and back (for replay).
nlohmann::json to_json(const CaptureResult& capture);
Result<CaptureResult> capture_from_json(const nlohmann::json& j);

/// Redoes compute, estimate, comparison, verify and the final misalignment from captures alone
/// (no hardware): what `rigctl replay SESSION` compares against the recorded result.json. The
/// keys are those of result.json: `methods`, `comparison_deg`, `verify`, `misalignment_deg`,
/// `final`, and `stopped_before_capture`: the first capture the procedure names that `captures`
/// lacks (a run aborted or failed before it), where the recomputation stops, or null.
///   auto again = recompute_results(procedure, captures_from_can_log, options);
///   if (again && (*again)["methods"] != recorded["methods"]) print_differences(...);
Result<nlohmann::json> recompute_results(const Procedure& procedure,
                                         const std::map<std::string, CaptureResult>& captures,
                                         const RunOptions& options = {});

}  // namespace rig::procedure
