#pragma once
// Files compiled into the binaries so that a session is complete without an installation tree:
// the templates of the session documents and the vendored plotting libraries they inline
// (third_party/, npm packages with their licences) and the INS description files other tools read
// (config/ins/ins-node16.dbc, config/ins/ins.eds), copied into every session as ins.dbc and
// ins.eds. The one embedder (cmake/embed_files.cmake) writes their definitions from the list in
// rig/session/CMakeLists.txt, byte for byte, at build time.
//
// Worked example:
//
//   session->write_file("ins.dbc", rig::daemon::ins_dbc(0x11));  // identifiers 0x191, 0x291, ...
//   session->write_file("ins.eds", rig::daemon::embedded::ins_eds());
//   html += "<script>" + std::string(rig::daemon::embedded::d3_js()) + "</script>";
#include <string>
#include <string_view>

namespace rig::daemon {

namespace embedded {
std::string_view d3_js();           ///< third_party/d3/d3.min.js (d3 7.9.2, ISC)
std::string_view d3_license();      ///< third_party/d3/LICENSE
std::string_view plot_js();         ///< third_party/observablehq-plot/plot.umd.min.js (0.6.19)
std::string_view plot_license();    ///< third_party/observablehq-plot/LICENSE
std::string_view ins_dbc_node16();  ///< config/ins/ins-node16.dbc, the INS at node 0x10
std::string_view ins_eds();         ///< config/ins/ins.eds
// The session documents' templates and what they inline (rig/session/templates/,
// page_template.hpp).
std::string_view page_css();          ///< page.css, the certificate's and drift page's styles
std::string_view plots_js();          ///< plots.js, draws every plot from the #rig-data block
std::string_view head_html();         ///< head.html, partial: <head> with the title and styles
std::string_view tail_html();         ///< tail.html, partial: plot data, libraries, plots.js
std::string_view value_html();        ///< value.html, partial: one value or "not recorded"
std::string_view certificate_html();  ///< certificate.html, the certificate
std::string_view drift_html();        ///< drift.html, the drift page of one unit
std::string_view report_md();         ///< report.md, the session's report for a person
std::string_view value_md();          ///< value.md, partial: one value in report.md
}  // namespace embedded

/// The DBC of the INS at CANopen node `node_id` (1..127): the shipped file with every frame
/// identifier moved from node 0x10 to `node_id` (0x190 -> 0x180 + node_id, ...).
///   ins_dbc(0x10) == embedded::ins_dbc_node16()
std::string ins_dbc(int node_id);

}  // namespace rig::daemon
