// The session documents' templates (rig/session/page_template.hpp) rendered from fixed views:
// each parses, has the shared head and tail, and escapes the text a session brings.
#include <gtest/gtest.h>

#include <string>

#include "rig/session/embedded_files.hpp"
#include "rig/session/page_template.hpp"

namespace {

using rig::daemon::Page;
using rig::daemon::PageView;
using rig::daemon::render_page;

constexpr const char* kHostile = "<script>alert(1)</script> & 'co'";
constexpr const char* kEscaped = "&lt;script&gt;alert(1)&lt;/script&gt; &amp; &#39;co&#39;";

// One value as the `value` partial reads it (certificate.cpp builds these).
PageView value(const std::string& text, bool not_recorded = false) {
  PageView v;
  v.set("text", text);
  v.set("nr", not_recorded);
  v.set("dash", false);
  v.set("pm", false);
  v.set("cls", false);
  return v;
}

void expect_page(const std::string& html) {
  EXPECT_EQ(html.rfind("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n", 0), 0u);
  EXPECT_NE(html.find(std::string(rig::daemon::embedded::page_css())), std::string::npos);
  EXPECT_NE(html.find(std::string(rig::daemon::embedded::plots_js())), std::string::npos);
  EXPECT_NE(html.find("@observablehq/plot 0.6.19"), std::string::npos);
  ASSERT_GE(html.size(), 16u);
  EXPECT_EQ(html.substr(html.size() - 16), "</body>\n</html>\n");
}

// The page rendered from `view`, checked for the shared head and tail and for no raw <script>
// from the session; empty when it did not render (the test has failed then).
std::string rendered(Page page, const PageView& view) {
  auto html = render_page(page, view);
  EXPECT_TRUE(html.ok()) << html.error().message();
  if (!html) return {};
  expect_page(*html);
  EXPECT_EQ(html->find("<script>alert"), std::string::npos);
  return *html;
}

TEST(PageTemplate, EveryTemplateRendersFromAnEmptyView) {
  for (Page page : {Page::certificate, Page::drift}) {
    auto html = render_page(page, PageView());
    ASSERT_TRUE(html.ok()) << html.error().message();
    expect_page(*html);
  }
  auto md = render_page(Page::report_md, PageView());
  ASSERT_TRUE(md.ok()) << md.error().message();
  EXPECT_EQ(md->rfind("# Calibration report: \n", 0), 0u) << *md;
}

TEST(PageTemplate, TheCertificateEscapesTheSessionsText) {
  PageView view;
  view.set("title", std::string("Calibration certificate CAL-") + kHostile);
  view.set("cert_id", kHostile);
  view.set("procedure", value(kHostile));
  view.set("rig_id", value("", true));
  view.set("data", "{\"captures\":[]}");
  const std::string html = rendered(Page::certificate, view);
  EXPECT_NE(html.find(std::string("<title>Calibration certificate CAL-") + kEscaped + "</title>"),
            std::string::npos);
  EXPECT_NE(html.find(std::string("<tr><th>Procedure</th><td>") + kEscaped + "</td></tr>"),
            std::string::npos);
  EXPECT_NE(html.find(std::string("<b>") + kEscaped + "</b>"), std::string::npos);
  EXPECT_NE(html.find("<tr><th>Rig id</th><td><span class=\"nr\">not recorded</span></td></tr>"),
            std::string::npos);
  EXPECT_NE(html.find("id=\"rig-data\">{\"captures\":[]}</script>"), std::string::npos);
}

TEST(PageTemplate, TheDriftPageEscapesTheRecordsText) {
  PageView row;
  row.set("started", value("2026-01-01T10:00:00.000Z"));
  row.set("session", kHostile);
  row.set("outcome", "pass");
  row.set("found", PageView(PageView::type::list));
  row.set("left", false);
  row.set("rig", value(kHostile));
  PageView rows{PageView::type::list};
  rows.push_back(row);
  PageView view;
  view.set("title", std::string("Drift of INS serial 5 ") + kHostile);
  view.set("calibrations", rows);
  view.set("database", value(kHostile));
  view.set("no_drift", true);
  const std::string html = rendered(Page::drift, view);
  EXPECT_NE(html.find(std::string("<h1>Drift of INS serial 5 ") + kEscaped + "</h1>"),
            std::string::npos);
  EXPECT_NE(html.find(std::string("<td class=\"mono\">") + kEscaped + "</td>"), std::string::npos);
  EXPECT_NE(html.find(std::string("<tr><th>Results database</th><td>") + kEscaped),
            std::string::npos);
  EXPECT_NE(html.find("<td colspan=\"3\">&mdash;</td>"), std::string::npos);
  EXPECT_NE(html.find("<p>No drift to show.</p>"), std::string::npos);
}

TEST(PageTemplate, EscapeHtmlWritesEveryMarkupCharacterAsAnEntity) {
  EXPECT_EQ(rig::daemon::escape_html(kHostile), kEscaped);
  EXPECT_EQ(rig::daemon::escape_html("\"x\""), "&quot;x&quot;");
  EXPECT_EQ(rig::daemon::escape_html("plain"), "plain");
}

// report.md is Markdown: the run's text is escaped for a table cell, never as HTML, and the
// markup the page's `value` partial writes is not in it.
TEST(PageTemplate, TheReportEscapesTheRunsTextForATableCell) {
  PageView view;
  view.set("procedure", "a|b\nc <x>");
  view.set("file", "p.yaml");
  view.set("ins", false);
  view.set("outcome", "PASS");
  view.set("reason", false);
  view.set("misalignment", false);
  view.set("parameters", false);
  PageView answers;
  PageView row;
  row.set("damaged", rig::daemon::shown("result.json: prompts/0: 'answer' missing", "fail"));
  answers.set("prompts", rig::daemon::list_of({row}));
  view.set("operator_answers", answers);
  auto md = render_page(Page::report_md, view);
  ASSERT_TRUE(md.ok()) << md.error().message();
  EXPECT_EQ(md->rfind("# Calibration report: a\\|b c <x>\n", 0), 0u) << *md;
  EXPECT_NE(md->find("| Procedure | a\\|b c <x> (`p.yaml`) |\n"), std::string::npos) << *md;
  EXPECT_NE(md->find("| result.json: prompts/0: 'answer' missing | | | | | |\n"), std::string::npos)
      << *md;
  EXPECT_EQ(md->find("<span"), std::string::npos) << *md;
  EXPECT_EQ(md->find("&lt;"), std::string::npos) << *md;
}

TEST(PageTemplate, EscapeMarkdownCellKeepsTheCellOnOneLine) {
  EXPECT_EQ(rig::daemon::escape_markdown_cell("a|b\nc"), "a\\|b c");
  EXPECT_EQ(rig::daemon::escape_markdown_cell("<plain & 'x'>"), "<plain & 'x'>");
}

}  // namespace
