#pragma once
// The control API's shared parts, for the files that serve it (daemon_api.cpp: registration,
// the heavy pool, status and the ins methods; daemon_api_<noun>.cpp: the other nouns' tables
// and handlers). Not a public header: only rig/daemon's daemon_api*.cpp include it.
//
//   std::vector<Daemon::ApiEntry> Daemon::ApiTables::table() {
//     return {{{.name = "table.stop", .summary = "...", .access = api::Access::safety},
//              &Daemon::api_table_stop}};
//   }
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "drivers/table/axes.hpp"
#include "rig/api/server.hpp"
#include "rig/daemon/daemon.hpp"
#include "rig/procedure/plan.hpp"
#include "rig/procedure/procedure.hpp"

namespace rig::daemon {

/// A method of the table: its spec, its handler, and whether it is manual motion (refused
/// while a procedure runs, 1007).
struct Daemon::ApiEntry {
  api::MethodSpec spec;
  void (Daemon::*handle)(ApiArgs, const api::ClientInfo&, api::Reply);
  bool manual = false;
};

/// One table per noun, concatenated by api_table() in the order of docs/api.md.
struct Daemon::ApiTables {
  static std::vector<ApiEntry> table();      // daemon_api_table.cpp
  static std::vector<ApiEntry> ins();        // daemon_api.cpp
  static std::vector<ApiEntry> capture();    // daemon_api_capture.cpp
  static std::vector<ApiEntry> procedure();  // daemon_api_procedure.cpp
  static std::vector<ApiEntry> sessions();   // daemon_api_sessions.cpp
};

namespace api_detail {

// The words of every handler file (each says `using namespace api_detail;`).
using json = nlohmann::json;
using api::Access;
using api::ClientInfo;
using api::Param;
using api::Reply;

inline constexpr api::NumberRange kSpeed{.min = 0.001, .max = 1000};
inline constexpr api::NumberRange kAccel{.min = 0.001, .max = 1000};
inline constexpr api::NumberRange kAngle{.min = table::kTargetMinDeg, .max = table::kTargetMaxDeg};
inline constexpr api::NumberRange kPitch{.min = table::kPitchMinDeg, .max = table::kPitchMaxDeg};
inline constexpr api::NumberRange kCaptureSeconds{.min = 0.1, .max = 3600};

/// The `axis` parameter: inner, middle or outer.
api::Param axis_param();
/// A procedure's diagnostics as the API's procedure_invalid error, {errors: [{file, line, ...}]}.
api::RpcError invalid(const std::vector<procedure::Diagnostic>& diagnostics);
/// The procedure file a request's `path` names, canonical, inside the configured procedure
/// directories, else a -32602 error that says what to do.
Result<std::string> procedure_file(const nlohmann::json& p, const RigConfig& config);
/// `set` {name: value} as the loader's overrides.
procedure::Overrides overrides_of(const nlohmann::json& p);
/// The numbers of a pose or axes object.
table::TargetValues target_values(const nlohmann::json& object);
nlohmann::json axes_json(const math::AxisAngles& a);
/// Passes a Result<void> on to the reply as {} or the error.
std::function<void(Result<void>)> done_reply(api::Reply reply);
/// A manual capture's length from duration_s, or until_sigma_deg with max_s (and min_s).
Result<void> capture_length(const nlohmann::json& p, procedure::CaptureOptions& o);
/// The timeline of a run (the plan without sigmas), or nothing when the plan fails.
std::optional<procedure::Plan> timeline_of(const procedure::Procedure& procedure,
                                           procedure::PlanOptions options);

}  // namespace api_detail
}  // namespace rig::daemon
