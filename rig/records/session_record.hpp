#pragma once
// What the results database keeps of one finished session (its rows), read by rig/session
// (rig/session/session_record.hpp, parse_session) from the session's own files (they stay the
// source of truth): result.json for the INS, the rig and its reference equipment,
// the operator, the outcome, every method's result with its uncertainty, the uploads, the
// verification and the estimates of the sensors' own errors (run.json for a session that ended
// without result.json); MANIFEST.sha256 for the procedure's SHA-256 and the manifest's digest;
// version.txt for the software version.
// docs/records.md lists every column.
//
// Worked example:
//
//   rig::records::SessionRecord rec = ...;  // rig::records::parse_session (rig/session)
//   rec->ins_serial;                      // 12345
//   rec->as_found();                      // the active set before the first upload, if any
//   rec->as_left();                       // the active set after the last upload, with its CRC
//   rec->imu_estimates;                   // imu-multiposition, rate transfer: every parameter
#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "rig/base/result.hpp"

namespace rig::records {

/// Roll, pitch, yaw in degrees; an axis a method cannot observe is empty.
struct Axes {
  std::optional<double> roll, pitch, yaw;
  std::optional<double>& operator[](int k) { return k == 0 ? roll : k == 1 ? pitch : yaw; }
  const std::optional<double>& operator[](int k) const {
    return k == 0 ? roll : k == 1 ? pitch : yaw;
  }
};

/// The configured rig and its reference equipment (rig: in the rig's configuration).
struct RigInfo {
  std::string id;
  std::string reference_model;
  std::string reference_serial;
  std::string calibration_due;  ///< YYYY-MM-DD
};

/// A misalignment parameter set of the INS.
struct ParameterSet {
  Axes deg;
  std::optional<bool> enabled;
};

struct MethodResult {
  std::string name, method;
  Axes misalignment_deg, uncertainty_deg;  ///< uncertainty: 1 sigma
};

struct UploadResult {
  std::string from;                    ///< which result was written
  std::optional<ParameterSet> before;  ///< active set before (the as-found of the first upload)
  std::optional<ParameterSet> written;
  std::optional<ParameterSet> after;  ///< active set after (the as-left of the last upload)
  std::optional<std::int64_t> crc, expected_crc;
  bool stored = false, pass = false;
  std::string message;
};

struct VerifyResult {
  std::string name, capture;
  Axes residual_deg, tolerance_deg;
  bool pass = false;
};

/// One parameter of an estimate of the sensors' own errors (result.json
/// imu_estimates[].parameters): "accel_bias_x" is sensor "accel", kind "bias", term "x";
/// "gyro_asym_y" is "gyro", "scale_factor_asymmetry", "y"; a parameter of the fit that is not a
/// sensor's ("misalignment_roll", "base_tilt_north", "table_middle_zero") has sensor "".
struct ImuParameter {
  std::string parameter;  ///< the name as result.json gives it (the key within its estimate)
  std::string sensor;     ///< "accel", "gyro" or ""
  std::string kind;       ///< "bias", "scale_factor", "nonorthogonality", ... (any name)
  std::string term;       ///< the axis or term: "x", "yx", "roll", "north"; "" when none
  std::string unit;
  double value = 0, sigma = 0, expanded = 0;  ///< sigma: 1 sigma; expanded: U (k = 2)
  std::optional<double> tolerance;            ///< empty: reported, not judged
  std::optional<bool> pass;                   ///< the simple-acceptance decision (empty: none)
  bool near_limit = false;                    ///< passed, but |value| + U beyond the tolerance
};

/// One estimate of the sensors' own errors (an `estimate` step: imu-multiposition,
/// gyro-rate-transfer, ...): its fit and its parameters in result.json's order (by name). The
/// residuals per capture stay in the session's result.json.
struct ImuEstimate {
  std::string name, model;
  std::int64_t captures = 0;  ///< how many captures the fit used
  std::optional<double> chi2, sigma0, worst_residual_sigma, max_residual_sigma;
  std::optional<std::int64_t> dof;
  std::string worst_residual;  ///< "p07 specific_force z"
  std::optional<bool> pass;
  std::vector<ImuParameter> parameters;
};

struct SessionRecord {
  std::string session_id;
  std::string path;  ///< the session directory when it was recorded
  std::optional<std::int64_t> ins_serial, ins_vendor, ins_product, ins_revision;
  RigInfo rig;
  std::string reference_override;  ///< why a run went ahead past the due date ("" = none)
  std::string procedure, procedure_sha256, software_version, operator_name;
  std::string started, finished;  ///< ISO 8601 UTC
  std::string outcome, reason;
  std::string final_method;                ///< which result is the session's answer
  Axes misalignment_deg, uncertainty_deg;  ///< that result and its 1-sigma uncertainty
  std::string manifest_sha256;
  std::vector<MethodResult> methods;
  std::vector<UploadResult> uploads;
  std::vector<VerifyResult> verifications;
  std::optional<bool> verify_pass;
  std::vector<ImuEstimate> imu_estimates;  ///< in result.json's order; empty without any

  const ParameterSet* as_found() const {
    return uploads.empty() || !uploads.front().before ? nullptr : &*uploads.front().before;
  }
  const ParameterSet* as_left() const {
    return uploads.empty() || !uploads.back().after ? nullptr : &*uploads.back().after;
  }
  std::optional<std::int64_t> as_left_crc() const {
    return uploads.empty() ? std::nullopt : uploads.back().crc;
  }
};

/// The sensor, kind and term of a parameter's name (see ImuParameter):
///   split_imu_parameter("accel_nonorth_zx") -> {"accel", "nonorthogonality", "zx"}
///   split_imu_parameter("gyro_bias_oz_down_x") -> {"gyro", "bias_oz_down", "x"}
///   split_imu_parameter("table_middle_zero") -> {"", "table_middle_zero", ""}
struct ImuParameterName {
  std::string sensor, kind, term;
};
ImuParameterName split_imu_parameter(std::string_view parameter);

/// The record as JSON (`rigctl history --json`).
nlohmann::json to_json(const SessionRecord& r);

}  // namespace rig::records
