#pragma once
// The calibration certificate of a session, and the drift page of a unit: self-contained HTML
// pages rendered from the templates in rig/session/templates/ (page_template.hpp); this file
// reads the session and builds the pages' views. The certificate is one page (styles, data, the
// vendored plotting libraries and the script that draws the plots are inline; nothing is
// fetched), read from the session's files alone, so `rigctl report` gives the same page offline
// that rigd writes into the session (report.html, beside report.md).
//
// Contents (ISO/IEC 17025 7.8): certificate id, the item (INS identity), the rig and its
// reference equipment, the procedure and its SHA-256, dates, operator; every method's result
// with its expanded uncertainty (k = 2) and its uncertainty budget (accelerometer bias, gyro
// bias, noise, table pose knowledge); as-found and as-left; the verification residuals against
// their tolerances and the decision rule (simple acceptance); software version; the manifest's
// SHA-256. A value the session does not record is shown as "not recorded". Plots (SVG, drawn in
// the page by Observable Plot): each capture's roll, pitch and heading over time with its mean
// and its 1-sigma band, the method comparison with k = 2 error bars, the verification residuals
// against their tolerance band. docs/certificate.md describes every item and where it comes from.
//
// Worked example:
//
//   auto html = rig::daemon::certificate_html("/var/lib/rig/sessions/20261219T191225Z-full-...");
//   if (!html) return fail(html.error().message());  // "…/result.json: no such file"
//   write_file_atomic("cert.html", *html);
//   // rigd, before the manifest exists: certificate_html(dir, {.manifest_written = false})
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "rig/base/result.hpp"
#include "rig/records/session_record.hpp"

namespace rig::daemon {

struct CertificateOptions {
  /// False when the page is written into the session before its manifest (rigd): the page then
  /// says the manifest lists it instead of giving the manifest's digest.
  bool manifest_written = true;
};

/// The certificate of the session in `session`. Needs result.json; every other file is optional
/// (what is missing is "not recorded"). Never throws.
Result<std::string> certificate_html(const std::filesystem::path& session,
                                     CertificateOptions options = {});

/// The drift page of one unit (`rigctl history SERIAL --drift --html FILE`), from its records
/// in the results database (any order): per axis, a plot of every calibration's as-found (its
/// result) and as-left (the set it left in the INS) over time with error bars (U, k = 2), the
/// drift bound (records::drift) about the previous as-left, flagged calibrations ringed; then
/// the calibrations and the drift as tables. The same page, styles and plotting script as the
/// certificate; `database` says where the records came from. Never throws; an error is a defect
/// of the build's template (rig/session/templates/drift.html), named in the message.
///   auto rows = store->history(12345);
///   auto page = drift_html(12345, *rows, store->target().describe());
///   if (page) write_file_atomic("drift.html", *page);
Result<std::string> drift_html(std::int64_t serial, std::vector<records::SessionRecord> history,
                               std::string_view database);

}  // namespace rig::daemon
