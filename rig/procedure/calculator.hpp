#pragma once
// The steps that need no hardware (compute, estimate, verify, report) and the final
// misalignment, shared by the engine and `recompute_results` so a replay redoes exactly what the
// run did. Internal to rig::procedure.
//
//   RunRecord record;  record.captures = {...};
//   Calculator calc(options, record);
//   StepRecord step;  step.outcome = StepOutcome::pass;
//   calc.compute(ComputeStep{.method = Method::rate_table, .name = "m1", .capture = "roll180"},
//                step);                     // record.results gains "m1", step gains measurements
//   calc.finish();                          // record.misalignment_deg, record.comparison
#include <string>
#include <unordered_map>

#include "rig/procedure/engine.hpp"

namespace rig::procedure {

class Calculator {
 public:
  Calculator(const RunOptions& options, RunRecord& record) : options_(options), record_(record) {}

  void compute(const ComputeStep& step, StepRecord& rec);
  void estimate(const EstimateStep& step, StepRecord& rec);
  void verify(const VerifyStep& step, StepRecord& rec);
  void report(const ReportStep& step, StepRecord& rec);
  /// An upload names the result the run ends with unless a report says otherwise.
  void note_upload(const std::string& from) { last_upload_ = from; }
  /// Resolves `best` (engine.hpp BestChoice) into record.best; on no candidate or a
  /// disagreement the step fails with the comparison table in its message and nullptr returns.
  const ResultRecord* best(StepRecord& rec);
  /// Fills the final misalignment, and the comparison table if no report step made one.
  void finish();

 private:
  const CaptureResult* need(const std::string& name, StepRecord& rec);
  /// Methods 2 and 3 by hand: how far the turn from `a` to `b` was from 180 deg lets that share
  /// of the fixture's tilt into the observed axes; added to their uncertainty (and to `details`
  /// as turn_leak_deg, with turn_error_deg and turn_axis_tilt_deg).
  void add_turn_leak(const CaptureResult& a, const CaptureResult& b, ResultRecord& r) const;
  /// The sensor spec a reversal of `a` and `b` on a manual fixture computes with: the fixture's
  /// flatness and re-seat terms in place of the table's pose terms (written into `details`);
  /// nullopt for captures on the table.
  std::optional<math::SensorSpec> fixture_spec(const CaptureResult& a, const CaptureResult& b,
                                               nlohmann::json& details) const;
  /// estimate with model imu-multiposition or gyro-rate-transfer (calculator_imu.cpp).
  void estimate_imu(const EstimateStep& step, StepRecord& rec);
  void estimate_rate_transfer(const EstimateStep& step, StepRecord& rec);
  /// The captures of an IMU estimate, each with its raw IMU means (else the step errs).
  std::optional<std::vector<const CaptureResult*>> imu_captures(const EstimateStep& step,
                                                                StepRecord& rec);
  /// An IMU fit into the record: parameters with their budget and tolerance decision, the
  /// residuals and the worst of them against max_residual_sigma.
  void record_imu_fit(const EstimateStep& step, const math::ImuFit& fit, ImuEstimateRecord r,
                      StepRecord& rec);
  /// record.capture(name) and record.result(name) through an index of the names (an estimate
  /// over every capture of a long sweep looked each one up in the whole list). The records only
  /// grow at their end; the index takes in what was added since it last looked.
  const CaptureResult* capture_named(const std::string& name);
  const ResultRecord* result_named(const std::string& name);
  void add_result(ResultRecord result, StepRecord& rec);
  void compare(const std::vector<std::string>& names);
  ComparisonRecord compare_pair(const ResultRecord& a, const ResultRecord& b) const;

  const RunOptions& options_;
  RunRecord& record_;
  std::string final_name_, last_upload_;
  bool compared_ = false;
  std::unordered_map<std::string, std::size_t> capture_at_, result_at_;  ///< name -> index
  std::size_t captures_indexed_ = 0, results_indexed_ = 0;
};

}  // namespace rig::procedure
