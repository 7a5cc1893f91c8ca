#pragma once
// Parameter checks for method handlers. Each returns the value or a -32602 error whose message
// names the parameter and says what is wrong and what is expected, so the person at the other
// end can fix the call without reading the source.
//
// Worked example (the `capture` handler):
//
//   server.register_motion_method("capture", [&](const json& p, const ClientInfo&, Reply r) {
//     if (auto bad = api::reject_unknown(p, {"duration_s", "name"}); !bad) return
//     r.fail(bad.error()); auto duration = api::require_number(p, "duration_s", {.min = 0.1, .max =
//     3600}); if (!duration) return r.fail(duration.error());
//     // {"duration_s": "ten"} -> -32602 "parameter 'duration_s' must be a number, got
//     //                           string \"ten\""
//     // {}                    -> -32602 "parameter 'duration_s' is missing: give a number"
//     // {"duration_s": 0}     -> -32602 "parameter 'duration_s' must be >= 0.1, got 0"
//     auto name = api::optional_string(p, "name");  // Result<std::optional<std::string>>
//     ...
//   });
#include <initializer_list>
#include <limits>
#include <optional>
#include <string>
#include <string_view>

#include "rig/api/rpc.hpp"
#include "rig/base/json_input.hpp"

namespace rig::api {

/// Inclusive bounds for a number parameter.
using NumberRange = json_input::Range;

/// A short description of a JSON value for messages: `string "ten"`, `number 3`, `null`, ...
using json_input::describe;

/// The params of a request as `json_input::Fields` that name keys "parameter 'pose.roll'" and
/// fail with -32602: the one way handlers read their parameters.
///   auto pose = api::fields(params).object("pose");
json_input::Fields fields(const json& params);

Result<double> require_number(const json& params, std::string_view name, NumberRange range = {});
Result<std::optional<double>> optional_number(const json& params, std::string_view name,
                                              NumberRange range = {});
Result<std::string> require_string(const json& params, std::string_view name);
Result<std::optional<std::string>> optional_string(const json& params, std::string_view name);
Result<bool> require_bool(const json& params, std::string_view name);
Result<std::optional<bool>> optional_bool(const json& params, std::string_view name);
/// A JSON object parameter (e.g. "pose"); returns a copy.
Result<json> require_object(const json& params, std::string_view name);
Result<std::optional<json>> optional_object(const json& params, std::string_view name);
/// A string parameter that must be one of `choices`: 'axis' must be one of inner, middle, outer.
Result<std::string> require_choice(const json& params, std::string_view name,
                                   std::initializer_list<std::string_view> choices);

/// -32602 "unknown parameter 'speed'; table.rate takes: axis, rate_dps, accel_dps2" when
/// `params` has a key not in `known`. `method` only improves the message.
Result<void> reject_unknown(const json& params, std::initializer_list<std::string_view> known,
                            std::string_view method = {});

}  // namespace rig::api
