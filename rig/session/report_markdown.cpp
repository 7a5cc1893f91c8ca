#include "rig/session/report_markdown.hpp"

#include <fmt/format.h>

#include <cctype>
#include <cmath>
#include <vector>

#include "rig/base/number_text.hpp"
#include "rig/math/attitude.hpp"
#include "rig/session/operator_answers.hpp"
#include "rig/session/page_template.hpp"

namespace rig::daemon {

namespace {

namespace rp = procedure;
using nlohmann::json;

// The report's numbers: 4 decimals unless said, "—" where a method gives no value.
std::string fixed(double v, int digits = 4) {
  return number_text::fixed(v, digits);
}
std::string fixed(const std::optional<double>& v, int digits = 4) {
  return number_text::fixed_or(v, digits, "—");
}

std::string value_text(const json& v) {
  if (v.is_number_float()) return fixed(v.get<double>(), 6);
  if (v.is_string()) return v.get<std::string>();
  return v.dump();
}

// roll, pitch, yaw of `v` under the keys prefix + axis ("d_roll", ...).
void set_axes(PageView& view, const std::string& prefix, const math::AxisValues& v) {
  view.set(prefix + "roll", fixed(v.roll));
  view.set(prefix + "pitch", fixed(v.pitch));
  view.set(prefix + "yaw", fixed(v.yaw));
}

// A table of the report: its rows under `key`, and whether it has any under "has_" + key.
void set_rows(PageView& v, const std::string& key, std::vector<PageView> rows) {
  v.set("has_" + key, !rows.empty());
  v.set(key, list_of(std::move(rows)));
}

PageView misalignment_view(const rp::RunRecord& r) {
  PageView m;
  m.set("source", r.final_source);
  if (r.misalignment_deg) {
    m.set("complete", true);
    m.set("missing", "");
    set_axes(m, "", {(*r.misalignment_deg)[0], (*r.misalignment_deg)[1], (*r.misalignment_deg)[2]});
    return m;
  }
  if (!r.partial_misalignment_deg) return PageView(false);
  const auto& p = *r.partial_misalignment_deg;
  std::string missing;
  for (auto [name, v] :
       {std::pair{"roll", p.roll}, std::pair{"pitch", p.pitch}, std::pair{"yaw", p.yaw}})
    if (!v) missing += std::string(missing.empty() ? "" : ", ") + name;
  m.set("complete", false);
  m.set("missing", missing);
  set_axes(m, "", p);
  return m;
}

std::vector<PageView> comparison_rows(const std::vector<rp::ComparisonRecord>& pairs) {
  std::vector<PageView> rows;
  for (const auto& c : pairs) {
    PageView row;
    row.set("a", c.a);
    row.set("b", c.b);
    set_axes(row, "d_", c.difference_deg);
    set_axes(row, "b_", c.bound_deg);
    row.set("agree", c.agree);
    rows.push_back(std::move(row));
  }
  return rows;
}

PageView best_view(const rp::RunRecord& r) {
  if (!r.best) return PageView(false);
  PageView b;
  b.set("chosen", r.best->ok());
  b.set("why", r.best->ok() ? r.best->why : r.best->why.substr(0, r.best->why.find('\n')));
  set_rows(b, "checks", comparison_rows(r.best->checks));
  return b;
}

void results_view(PageView& v, const rp::RunRecord& r) {
  std::vector<PageView> methods;
  for (const auto& res : r.results) {
    PageView row;
    row.set("name", res.name);
    row.set("method", res.result.method);
    set_axes(row, "", res.result.misalignment_deg);
    set_axes(row, "u_", res.result.uncertainty_deg);
    set_axes(row, "raw_", res.result.raw_deg);
    methods.push_back(std::move(row));
  }
  set_rows(v, "methods", std::move(methods));
  set_rows(v, "comparison", comparison_rows(r.comparison));
  v.set("best", best_view(r));
  std::vector<PageView> verifies;
  for (const auto& c : r.verifies) {
    PageView row;
    row.set("name", c.name);
    row.set("capture", c.capture);
    set_axes(row, "", {c.residual_deg[0], c.residual_deg[1], c.residual_deg[2]});
    set_axes(row, "tol_", {c.tolerance_deg[0], c.tolerance_deg[1], c.tolerance_deg[2]});
    row.set("compensated", c.compensated);
    row.set("pass", c.pass);
    verifies.push_back(std::move(row));
  }
  set_rows(v, "verifies", std::move(verifies));
}

std::string set_text(const std::optional<ins::ParameterSet>& s) {
  if (!s) return "—";
  return "roll " + fixed(s->roll_deg, 6) + ", pitch " + fixed(s->pitch_deg, 6) + ", yaw " +
         fixed(s->yaw_deg, 6) + (s->enabled ? ", enabled" : ", disabled");
}

// Each upload under its own heading: a setup's neutral set is not the calibration's.
void uploads_view(PageView& v, const rp::RunRecord& r) {
  std::vector<PageView> uploads;
  for (const auto& u : r.uploads) {
    PageView row;
    row.set("number", std::to_string(uploads.size() + 1));
    row.set("count", std::to_string(r.uploads.size()));
    row.set("disable", u.from == "(disable)");
    row.set("given", u.from == "(set)");
    row.set("computed", u.from != "(disable)" && u.from != "(set)");
    row.set("from", u.from);
    row.set("written", set_text(u.written));
    row.set("read_back", set_text(u.read_back));
    row.set("stored", u.stored);
    row.set("active", set_text(u.active));
    row.set("crc", u.stored_crc ? fmt::format("0x{:08x}", *u.stored_crc) : "—");
    row.set("expected_crc", fmt::format("0x{:08x}", u.expected_crc));
    row.set("previous_pending", set_text(u.previous_pending));
    row.set("previous_active", set_text(u.previous_active));
    row.set("pass", u.pass);
    row.set("message", u.message);
    uploads.push_back(std::move(row));
  }
  set_rows(v, "uploads", std::move(uploads));
}

// A step's measurements in one cell: "name value unit (limits) ok", "; " between them.
std::string measurements_text(const std::vector<rp::Measurement>& measurements) {
  std::string ms;
  for (const auto& m : measurements) {
    if (!ms.empty()) ms += "; ";
    ms += m.name + " " + value_text(m.value) + (m.unit.empty() ? "" : " " + m.unit);
    if (!m.expected.is_null())
      ms += " (expected " + value_text(m.expected) + ")";
    else if (m.low && m.high && std::isfinite(*m.high))
      ms += " in [" + fixed(*m.low, 4) + ", " + fixed(*m.high, 4) + "]";
    else if (m.high)
      ms += " <= " + fixed(*m.high, 4);
    else if (m.low && m.value.is_number_integer())
      ms += " >= " + std::to_string(static_cast<long long>(*m.low));
    else if (m.low)
      ms += " >= " + fixed(*m.low, 4);
    ms += m.pass ? " ok" : " FAIL";
  }
  return ms;
}

void steps_view(PageView& v, const rp::RunRecord& r) {
  std::vector<PageView> steps;
  for (const auto& s : r.steps) {
    PageView row;
    row.set("number", std::to_string(steps.size() + 1));
    row.set("phase", std::string(rp::to_string(s.phase)));
    row.set("line", std::to_string(s.where.line));
    row.set("name", s.name);
    row.set("outcome", std::string(rp::to_string(s.outcome)));
    row.set("measurements", measurements_text(s.measurements));
    row.set("message", s.message);
    steps.push_back(std::move(row));
  }
  set_rows(v, "steps", std::move(steps));
}

void captures_view(PageView& v, const rp::RunRecord& r) {
  std::vector<PageView> captures;
  for (const auto& c : r.captures) {
    const auto e = math::euler_from_quaternion(c.mean);
    const auto p = math::euler_from_dcm(c.pose);
    PageView row;
    row.set("name", c.name);
    row.set("roll", fixed(e.roll_deg));
    row.set("pitch", fixed(e.pitch_deg));
    row.set("heading", fixed(e.heading_deg));
    row.set("spread", fixed(c.spread_deg));
    row.set("samples", std::to_string(c.samples));
    row.set("lost", std::to_string(c.lost));
    row.set("compensated", c.compensated);
    row.set("pose_roll", fixed(p.roll_deg, 2));
    row.set("pose_pitch", fixed(p.pitch_deg, 2));
    row.set("pose_heading", fixed(p.heading_deg, 2));
    captures.push_back(std::move(row));
  }
  set_rows(v, "captures", std::move(captures));
}

PageView header_view(const rp::RunRecord& r) {
  PageView v;
  v.set("procedure", r.procedure);
  v.set("file", r.file);
  if (r.ins) {
    PageView ins;
    ins.set("serial", std::to_string(r.ins->serial));
    ins.set("vendor", fmt::format("{:x}", r.ins->vendor_id));
    ins.set("product", fmt::format("{:x}", r.ins->product_code));
    ins.set("revision", fmt::format("{:x}", r.ins->revision));
    v.set("ins", ins);
  } else {
    v.set("ins", false);
  }
  std::string outcome(rp::to_string(r.outcome));
  for (auto& ch : outcome)
    ch = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
  v.set("outcome", outcome);
  v.set("reason", r.reason.empty() ? PageView(false) : PageView(r.reason));
  v.set("started", rp::iso_time(r.started));
  v.set("finished", rp::iso_time(r.finished));
  v.set("misalignment", misalignment_view(r));
  v.set("parameters", r.parameters.empty() ? PageView(false) : PageView(r.parameters.dump()));
  return v;
}

}  // namespace

Result<std::string> report_markdown(const procedure::RunRecord& record) {
  PageView v = header_view(record);
  results_view(v, record);
  uploads_view(v, record);
  steps_view(v, record);
  // The certificate's model of the answers, read from the run's result.json `prompts`.
  v.set("operator_answers", record.prompts.empty()
                                ? PageView(false)
                                : operator_answers_view(procedure::to_result_json(record)));
  captures_view(v, record);
  return render_page(Page::report_md, std::move(v));
}

}  // namespace rig::daemon
