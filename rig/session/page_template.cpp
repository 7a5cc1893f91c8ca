#include "rig/session/page_template.hpp"

#include "rig/session/embedded_files.hpp"

namespace rig::daemon {

namespace {

namespace mu = kainjow::mustache;

// A licence inside a /* */ comment of a <script>: its own "*/" must not end the comment.
std::string comment_safe(std::string_view license) {
  std::string l(license);
  for (auto at = l.find("*/"); at != std::string::npos; at = l.find("*/", at))
    l.replace(at, 2, "* /");
  return l;
}

// A document's template: its file name (in errors), its text, and whether it is an HTML page.
struct Document {
  std::string_view name, text;
  bool html = true;
};

Document document(Page page) {
  switch (page) {
    case Page::certificate:
      return {"certificate.html", embedded::certificate_html()};
    case Page::drift:
      return {"drift.html", embedded::drift_html()};
    case Page::report_md:
      return {"report.md", embedded::report_md(), false};
  }
  return {"certificate.html", embedded::certificate_html()};
}

}  // namespace

std::string escape_html(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text)
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&#39;";
        break;
      default:
        out += c;
    }
  return out;
}

std::string escape_markdown_cell(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    if (c == '|')
      out += "\\|";
    else if (c == '\n')
      out += ' ';
    else
      out += c;
  }
  return out;
}

PageView shown(std::string text, std::string_view cls, bool plus_minus) {
  PageView v;
  v.set("text", std::move(text));
  v.set("nr", false);
  v.set("dash", false);
  v.set("pm", plus_minus);
  v.set("cls", cls.empty() ? PageView(false) : PageView(std::string(cls)));
  return v;
}

PageView not_recorded() {
  PageView v = shown("");
  v.set("nr", true);
  return v;
}

PageView dash() {
  PageView v = shown("");
  v.set("dash", true);
  return v;
}

PageView list_of(std::vector<PageView> items) {
  PageView list{PageView::type::list};
  for (auto& i : items)
    list.push_back(i);
  return list;
}

Result<std::string> render_page(Page page, PageView view) {
  const Document doc = document(page);
  if (doc.html) {
    view.set("style", std::string(embedded::page_css()));
    view.set("script", std::string(embedded::plots_js()));
    view.set("d3_js", std::string(embedded::d3_js()));
    view.set("d3_license", comment_safe(embedded::d3_license()));
    view.set("plot_js", std::string(embedded::plot_js()));
    view.set("plot_license", comment_safe(embedded::plot_license()));
    view.set("head", mu::partial([] { return std::string(embedded::head_html()); }));
    view.set("tail", mu::partial([] { return std::string(embedded::tail_html()); }));
    view.set("value", mu::partial([] { return std::string(embedded::value_html()); }));
  } else {
    view.set("value", mu::partial([] { return std::string(embedded::value_md()); }));
  }
  const std::string name(doc.name);
  try {
    mu::mustache tmpl{std::string(doc.text)};
    if (!tmpl.is_valid())
      return Error(Errc::failed, "rig/session/templates/" + name + ": " + tmpl.error_message() +
                                     " (a defect of this build: report it)");
    if (doc.html)
      tmpl.set_custom_escape([](const std::string& s) { return escape_html(s); });
    else
      tmpl.set_custom_escape([](const std::string& s) { return escape_markdown_cell(s); });
    std::string out = tmpl.render(view);
    if (!tmpl.is_valid())
      return Error(Errc::failed, "rig/session/templates/" + name + ": " + tmpl.error_message() +
                                     " (a defect of this build: report it)");
    return out;
  } catch (const std::exception& e) {
    return Error(Errc::failed, "rendering rig/session/templates/" + name + ": " + e.what());
  }
}

}  // namespace rig::daemon
