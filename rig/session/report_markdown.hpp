#pragma once
// report.md, the report of a finished run a person reads (docs/procedures.md): rendered from
// rig/session/templates/report.md (page_template.hpp) with a view built here from the run record
// and nothing else. The header (procedure, INS, outcome, reason, times, the final
// misalignment), the methods, their comparison, which result is final, the verification, every
// upload, the steps, the operator's answers to the prompt steps (the certificate's view,
// operator_answers.hpp; left out when the run had no prompt) and the captures. Text from the run
// is escaped for a table cell ('|', line breaks), numbers have 4 decimals unless said, "—"
// stands where a method gives no value.
//
// Worked example:
//
//   auto md = rig::daemon::report_markdown(record);  // record: procedure::run_procedure(...)
//   if (!md) return md.error();                      // a template that does not parse
//   session->write_file("report.md", *md);           // "# Calibration report: full-calibration\n"
#include <string>

#include "rig/base/result.hpp"
#include "rig/procedure/engine.hpp"

namespace rig::daemon {

/// report.md of `record`. An error only when the compiled-in template does not render (a defect
/// of the build, named).
///   report_markdown(procedure::RunRecord{})  // "# Calibration report: \n\n| | |\n|---|---|\n..."
Result<std::string> report_markdown(const procedure::RunRecord& record);

}  // namespace rig::daemon
