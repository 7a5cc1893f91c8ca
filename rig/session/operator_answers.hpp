#pragma once
// The operator's answers to a run's prompt steps, as the session documents show them: the
// certificate's "Operator answers" sheet and report.md's "Operator answers" section are drawn
// from this one view, read from result.json's `prompts` (docs/procedures.md) with the guarded
// reader (rig/base/json_input.hpp).
//
// Worked example:
//
//   PageView v;
//   v.set("operator_answers", operator_answers_view(result));  // result.json, parsed
//   // certificate.html: {{#operator_answers}}<section ...>{{#prompts}}<tr>...{{/prompts}}
//   // report.md:        {{#operator_answers}}## Operator answers ...{{/operator_answers}}
#include <nlohmann/json.hpp>

#include "rig/session/page_template.hpp"

namespace rig::daemon {

/// The answers' view: `prompts`, a list with one row per answered prompt (`step`, `name`,
/// `text`, `picture` (false when none), `answer` ("confirmed" or "aborted"), `note` (a dash when
/// none), `by`, `via`, `answered`, each a value for the `value` partial, and `damaged`: false),
/// or false when the session has no `prompts` (or an empty list), so that such a session renders
/// byte for byte as before. A damaged list or entry is a row whose `damaged` says what is wrong
/// (as a value), never a throw.
///   operator_answers_view(json::parse(R"({"prompts": []})"))  // false: no section
///   operator_answers_view(json::parse(R"({"prompts": 3})"))   // one row: "result.json: ..."
PageView operator_answers_view(const nlohmann::json& result);

}  // namespace rig::daemon
