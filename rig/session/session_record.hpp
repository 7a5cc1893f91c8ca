#pragma once
// Reading a finished session's files into what the results database keeps of it
// (rig/records/session_record.hpp, SessionRecord): result.json for the INS, the rig and its
// reference equipment, the operator, the outcome, every method's result with its uncertainty,
// the uploads, the verification and the estimates of the sensors' own errors (run.json for a
// session that ended without result.json); MANIFEST.sha256 for the procedure's SHA-256 and the
// manifest's digest; version.txt for the software version. docs/records.md lists every column.
//
// Worked example:
//
//   auto rec = rig::records::parse_session(id, path, result_json_text, manifest_text,
//                                          version_text, manifest_digest);
//   if (!rec) return rec.error();        // "…/result.json: ins.serial: expected a number, ..."
//   rec->ins_serial;                      // 12345
//   rec->as_found();                      // the active set before the first upload, if any
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "rig/base/json_input.hpp"
#include "rig/base/result.hpp"
#include "rig/records/session_record.hpp"

namespace rig::records {

/// Reads a record from the texts of a session's files. `manifest_digest` is the SHA-256 of
/// MANIFEST.sha256. An empty `result_json` is a session that ended without a result
/// (outcome "interrupted"): its procedure, start, INS, rig, reference equipment and operator
/// then come from `run_json` (run.json, written when the run started; empty for sessions of
/// older daemons). Errors name the file and key.
Result<SessionRecord> parse_session(const std::string& id, const std::string& path,
                                    const std::string& result_json, const std::string& manifest,
                                    const std::string& version, const std::string& manifest_digest,
                                    const std::string& run_json = "");

/// The one reader of a session's result.json (the writer is rig::procedure::to_result_json):
/// what it holds as a typed record (the outcome, the procedure, the INS, the rig and its
/// reference, the operator, the answer and every method's result, the uploads with their
/// as-found and as-left sets and CRCs, the verification, the estimates of the sensors' own
/// errors), every field read through the guarded readers. Errors name `file` and the key;
/// unknown keys are ignored; older sessions' forms still read (a CRC as an integer). The
/// fields result.json does not hold (session id, path, digests, version) stay empty.
///
///   RIG_ASSIGN(auto doc, json_input::read_file(dir / "result.json", file_kind::session_file));
///   auto result = from_result_json(doc, "S/result.json");
///   if (!result) return result.error();  // "S/result.json: outcome: expected a string, ..."
///   result->outcome;                      // "pass"
Result<SessionRecord> from_result_json(const nlohmann::json& doc, std::string_view file);

/// The estimates of the sensors' own errors of a session's result.json (its `imu_estimates`;
/// none when the key is absent). `where` is the Fields of the result.json object, so that errors
/// name the file and key: "result.json: imu_estimates[0].parameters.accel_bias_x.sigma: expected
/// a number, got string \"1\"". At most 64 estimates of at most 1024 parameters each.
///
///   json_input::Fields f(doc, "result.json");
///   auto estimates = imu_estimates_of(f);
///   if (!estimates) return estimates.error();
///   (*estimates)[0].parameters[0].kind;   // "bias"
Result<std::vector<ImuEstimate>> imu_estimates_of(const json_input::Fields& result);

}  // namespace rig::records
