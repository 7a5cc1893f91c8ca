#pragma once
// The session documents rendered from their templates (the certificate, the drift page and
// report.md): Mustache files in rig/session/templates/, compiled in by the build
// (embedded_files.hpp). The HTML pages share the partials `head` (title, styles) and `tail` (the
// plot data, the vendored plotting libraries and plots.js); every document has the partial
// `value` (one value: its text, "not recorded" or a dash; value.html for the pages, value.md for
// report.md). The C++ side builds a view (plain data) and nothing else; every text of the view
// is escaped by the template unless the template says otherwise ({{{...}}}, used only for the
// embedded files and the plot data): HTML-escaped in the pages, table-cell-escaped in report.md
// (escape_markdown_cell).
//
// Worked example:
//
//   PageView view;
//   view.set("title", "Calibration certificate CAL-20261219T191225Z-full");
//   view.set("data", script_json(plot_data));  // the #rig-data block plots.js reads
//   auto html = render_page(Page::certificate, view);
//   if (!html) return html.error();            // a template that does not parse, named
#include <kainjow/mustache.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "rig/base/result.hpp"

namespace rig::daemon {

using PageView = kainjow::mustache::data;

/// The documents: certificate.html (report.html in a session), drift.html, report.md.
enum class Page { certificate, drift, report_md };

/// The document rendered from its template with `view`; for the HTML pages the styles,
/// plots.js, the vendored libraries and their licences are added to the view here. An error
/// names the template and what is wrong with it (a template that does not parse is a defect of
/// the build, not of the session).
///   render_page(Page::drift, view)      // "<!DOCTYPE html>\n<html lang=\"en\">..."
///   render_page(Page::report_md, view)  // "# Calibration report: full-calibration\n..."
Result<std::string> render_page(Page page, PageView view);

/// Text as HTML writes it: & < > " ' as entities. The pages' escaping.
///   escape_html("a<b & 'c'")  // "a&lt;b &amp; &#39;c&#39;"
std::string escape_html(std::string_view text);

/// Text as one cell of a Markdown table: '|' as "\\|", a line break as a space. report.md's
/// escaping.
///   escape_markdown_cell("a|b\nc")  // "a\\|b c"
std::string escape_markdown_cell(std::string_view text);

// --- the views of one value, drawn by the `value` partial -------------------------------------
// Every key of a value is set, so that a template never reads a key of an enclosing value.

/// One value: its text (escaped by the template); `cls` wraps it in a span of that class in
/// the pages (mono, pass, fail; report.md shows the text alone); `plus_minus` puts a "±" before.
///   row.set("answer", shown("confirmed", "pass"));  // <span class="pass">confirmed</span>
PageView shown(std::string text, std::string_view cls = {}, bool plus_minus = false);

/// A value the session does not record: "not recorded".
///   row.set("operator", not_recorded());
PageView not_recorded();

/// A value that has no meaning here (an axis a method cannot observe): a dash.
///   row.set("yaw", dash());
PageView dash();

/// The views as a Mustache list.
///   v.set("methods", list_of(std::move(rows)));  // {{#methods}}...{{/methods}} once per row
PageView list_of(std::vector<PageView> items);

}  // namespace rig::daemon
