#pragma once
// What the results database keeps of one finished session, read from the session's own files
// (they stay the source of truth): result.json for the INS, the rig and its reference equipment,
// the operator, the outcome, every method's result with its uncertainty, the uploads and the
// verification (run.json for a session that ended without result.json); MANIFEST.sha256 for the
// procedure's SHA-256 and the manifest's digest; version.txt for the software version.
// docs/records.md lists every column.
//
// Worked example:
//
//   auto rec = rig::records::parse_session(id, path, result_json_text, manifest_text,
//                                          version_text, manifest_digest);
//   if (!rec) return rec.error();        // "…/result.json: ins.serial: expected a number, ..."
//   rec->ins_serial;                      // 12345
//   rec->as_found();                      // the active set before the first upload, if any
//   rec->as_left();                       // the active set after the last upload, with its CRC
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

/// Reads a record from the texts of a session's files. `manifest_digest` is the SHA-256 of
/// MANIFEST.sha256. An empty `result_json` is a session that ended without a result
/// (outcome "interrupted"): its procedure, start, INS, rig, reference equipment and operator
/// then come from `run_json` (run.json, written when the run started; empty for sessions of
/// older daemons). Errors name the file and key.
Result<SessionRecord> parse_session(const std::string& id, const std::string& path,
                                    const std::string& result_json, const std::string& manifest,
                                    const std::string& version, const std::string& manifest_digest,
                                    const std::string& run_json = "");

/// The record as JSON (`rigctl history --json`).
nlohmann::json to_json(const SessionRecord& r);

}  // namespace rig::records
