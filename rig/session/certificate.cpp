#include "rig/session/certificate.hpp"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <initializer_list>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string_view>
#include <vector>

#include "rig/base/crc_text.hpp"
#include "rig/base/json_input.hpp"
#include "rig/base/number_text.hpp"
#include "rig/base/text_file.hpp"
#include "rig/base/version.hpp"
#include "rig/base/yaml_input.hpp"
#include "rig/config/session_inputs.hpp"
#include "rig/procedure/budget.hpp"
#include "rig/procedure/procedure.hpp"
#include "rig/records/store.hpp"
#include "rig/session/operator_answers.hpp"
#include "rig/session/page_template.hpp"
#include "rig/session/session.hpp"

namespace rig::daemon {

namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

constexpr const char* kAxes[] = {"roll", "pitch", "yaw"};

// --- reading what the session holds, never throwing -------------------------------------------

const json* at(const json& j, std::initializer_list<std::string_view> path) {
  const json* v = &j;
  for (auto key : path) {
    if (!v->is_object()) return nullptr;
    auto it = v->find(key);
    if (it == v->end() || it->is_null()) return nullptr;
    v = &*it;
  }
  return v;
}

std::optional<double> number(const json* v) {
  if (!v || !v->is_number()) return std::nullopt;
  return v->get<double>();
}

// A value as text: strings as they are, numbers and booleans as JSON prints them.
PageView text(const json* v) {
  if (!v) return not_recorded();
  if (v->is_string()) {
    const auto& s = v->get_ref<const std::string&>();
    return s.empty() ? not_recorded() : shown(s);
  }
  return shown(json_input::dump(*v));
}

PageView text(const std::string& s) {
  return s.empty() ? not_recorded() : shown(s);
}

// Degrees with `decimals` decimals, a dash when absent; `plus_minus` puts "&plusmn; " before.
PageView degrees(std::optional<double> v, int decimals = 6, bool plus_minus = false) {
  return v ? shown(number_text::fixed(*v, decimals), {}, plus_minus) : dash();
}

PageView hex32(const json* v) {
  if (!v || !v->is_number_integer()) return text(v);
  return shown(fmt::format("0x{:08X} ({})", v->get<std::int64_t>(), v->get<std::int64_t>()));
}

PageView pass_text(const json* v) {
  if (!v || !v->is_boolean()) return not_recorded();
  return v->get<bool>() ? shown("pass", "pass") : shown("fail", "fail");
}

// A CRC in its one text form, as result.json writes it (or as the integer older sessions hold).
PageView crc_text(const json* v) {
  if (v && v->is_number_integer() && v->get<std::int64_t>() >= 0 &&
      v->get<std::int64_t>() <= 0xffffffffLL)
    return shown(format_crc(static_cast<std::uint32_t>(v->get<std::int64_t>())));
  if (v && v->is_string())
    if (auto crc = parse_crc(v->get_ref<const std::string&>())) return shown(format_crc(*crc));
  return text(v);
}

// A scalar of the rig configuration (config.yaml in the session), or nullopt.
std::optional<std::string> config_text(const YAML::Node& root,
                                       std::initializer_list<std::string_view> path) {
  try {
    YAML::Node n;
    n.reset(root);  // reset rebinds; assignment would write into the document
    for (auto key : path) {
      if (!n.IsMap()) return std::nullopt;
      const YAML::Node child = n[std::string(key)];
      if (!child) return std::nullopt;
      n.reset(child);
    }
    if (!n.IsScalar()) return std::nullopt;
    return n.Scalar();
  } catch (const std::exception&) {
    return std::nullopt;
  }
}

// result.json first (what rigd recorded for the run), then the configuration the run had.
PageView recorded(const json& result, const YAML::Node& config,
                  std::initializer_list<std::string_view> path) {
  if (const json* v = at(result, path)) return text(v);
  if (auto c = config_text(config, path)) return text(*c);
  return not_recorded();
}

std::optional<std::string> sha256_of(const fs::path& file) {
  std::error_code ec;
  if (!fs::is_regular_file(file, ec)) return std::nullopt;
  auto h = sha256_file(file);
  if (!h) return std::nullopt;
  return *h;
}

// One capture's samples from captures/<name>.csv: time (s from the first sample), roll, pitch,
// heading (unwrapped about the capture's mean heading), rounded for the page.
struct Series {
  std::vector<double> t, roll, pitch, heading;
  std::size_t unreadable = 0;  // lines that are not a sample
};

bool parse_double(std::string_view s, double& out) {
  auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), out);
  return ec == std::errc() && p == s.data() + s.size() && std::isfinite(out);
}

double rounded(double v, double scale) {
  return std::round(v * scale) / scale;
}

double wrap_180(double d) {
  d = std::fmod(d + 180.0, 360.0);
  if (d < 0) d += 360.0;
  return d - 180.0;
}

Series read_series(const fs::path& csv, double mean_heading) {
  Series s;
  auto content = read_text_file(csv, file_kind::capture);
  if (!content) return s;
  std::string_view rest(*content);
  bool header = true;
  std::optional<double> t0;
  while (!rest.empty()) {
    const auto eol = rest.find('\n');
    std::string_view line = rest.substr(0, eol);
    rest = eol == std::string_view::npos ? std::string_view() : rest.substr(eol + 1);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (header) {
      header = false;
      continue;
    }
    if (line.empty()) continue;
    // time,counter,status,qw,qx,qy,qz,roll_deg,pitch_deg,heading_deg
    std::vector<std::string_view> cells;
    for (std::size_t start = 0;;) {
      const auto comma = line.find(',', start);
      cells.push_back(
          line.substr(start, comma == std::string_view::npos ? line.npos : comma - start));
      if (comma == std::string_view::npos || cells.size() > 10) break;
      start = comma + 1;
    }
    double time = 0, roll = 0, pitch = 0, heading = 0;
    if (cells.size() != 10 || !parse_double(cells[0], time) || !parse_double(cells[7], roll) ||
        !parse_double(cells[8], pitch) || !parse_double(cells[9], heading)) {
      ++s.unreadable;
      continue;
    }
    if (!t0) t0 = time;
    s.t.push_back(rounded(time - *t0, 1e4));
    s.roll.push_back(rounded(roll, 1e6));
    s.pitch.push_back(rounded(pitch, 1e6));
    s.heading.push_back(rounded(mean_heading + wrap_180(heading - mean_heading), 1e6));
  }
  return s;
}

// --- the view of a page ---------------------------------------------------------------------

// JSON inside <script>: "</" and "<!--" must not appear; '<' only occurs inside strings.
std::string script_json(const json& value) {
  std::string s = json_input::dump(value);
  std::string out;
  out.reserve(s.size());
  for (char c : s)
    if (c == '<')
      out += "\\u003c";
    else
      out += c;
  return out;
}

// An INS parameter set (roll, pitch, yaw, enabled) or false: the template says "not recorded".
PageView set_view(const json* set) {
  if (!set || !set->is_object()) return PageView(false);
  const json* enabled = at(*set, {"enabled"});
  PageView v;
  v.set("roll", degrees(number(at(*set, {"roll"}))));
  v.set("pitch", degrees(number(at(*set, {"pitch"}))));
  v.set("yaw", degrees(number(at(*set, {"yaw"}))));
  v.set("enabled", enabled && enabled->is_boolean() ? shown(enabled->get<bool>() ? "on" : "off")
                                                    : not_recorded());
  return v;
}

// A SHA-256 in a mono span, or "not recorded".
PageView digest_view(const std::optional<std::string>& digest) {
  return digest ? shown(*digest, "mono") : not_recorded();
}

// The budget: recorded by rigd in result.json, else recomputed as rig/math does. Sets `source`.
json session_budget(const json& result, const Result<config::SessionInputs>& inputs,
                    std::string& source) {
  source = "result.json (uncertainty_budget)";
  if (const json* b = at(result, {"uncertainty_budget"}); b && b->is_object()) return *b;
  if (!inputs) {
    source = "not available: " + inputs.error().message();
    return json();
  }
  std::map<std::string, procedure::CaptureResult> captures;
  if (const json* list = at(result, {"captures"}); list && list->is_array())
    for (const auto& c : *list)
      if (auto parsed = procedure::capture_from_json(c)) captures[parsed->name] = *parsed;
  auto computed = procedure::uncertainty_budget(inputs->procedure, captures, inputs->options);
  if (!computed) {
    source = "not available: " + computed.error().message();
    return json();
  }
  source = "recomputed from the session's captures and sensor spec";
  return *computed;
}

// Sheet 1: identity, item, rig, procedure, dates, operator, the result.
void identity_view(PageView& v, const fs::path& session, const json& result,
                   const YAML::Node& config) {
  PageView outcome = text(at(result, {"outcome"}));
  const json* reason = at(result, {"reason"});
  v.set("outcome", outcome);
  v.set("reason", reason && reason->is_string() && !reason->get<std::string>().empty()
                      ? text(reason)
                      : PageView(false));
  v.set("serial", text(at(result, {"ins", "serial"})));
  v.set("vendor_id", hex32(at(result, {"ins", "vendor_id"})));
  v.set("product_code", hex32(at(result, {"ins", "product_code"})));
  v.set("revision", hex32(at(result, {"ins", "revision"})));
  v.set("rig_id", recorded(result, config, {"rig", "id"}));
  v.set("reference_model", recorded(result, config, {"rig", "reference", "model"}));
  v.set("reference_serial", recorded(result, config, {"rig", "reference", "serial"}));
  v.set("calibration_due", recorded(result, config, {"rig", "reference", "calibration_due"}));
  v.set("traceability", recorded(result, config, {"rig", "reference", "traceability"}));
  const json* override_v = at(result, {"rig", "reference_override"});
  v.set("reference_override", override_v ? text(override_v) : PageView(false));
  v.set("table_profile", recorded(result, config, {"table", "profile"}));
  v.set("base_azimuth", recorded(result, config, {"table", "survey", "base_azimuth_deg"}));
  v.set("base_tilt_roll", recorded(result, config, {"table", "survey", "base_tilt_roll_deg"}));
  v.set("base_tilt_pitch", recorded(result, config, {"table", "survey", "base_tilt_pitch_deg"}));
  v.set("procedure", text(at(result, {"procedure"})));
  v.set("procedure_file", text(at(result, {"file"})));
  v.set("procedure_sha256", digest_view(sha256_of(session / "procedure.yaml")));
  const json* parameters = at(result, {"parameters"});
  v.set("parameters", parameters ? shown(json_input::dump(*parameters), "mono") : not_recorded());
  v.set("started", text(at(result, {"started"})));
  v.set("finished", text(at(result, {"finished"})));
  PageView op = not_recorded(), client(false);
  if (const json* o = at(result, {"operator"})) {
    if (o->is_string()) {
      op = text(o);
    } else if (const json* user = at(*o, {"user"})) {
      op = text(user);
      if (const json* c = at(*o, {"client"})) client = text(c);
    }
  }
  v.set("operator", op);
  v.set("operator_client", client);
  auto version = read_text_file(session / "version.txt", file_kind::session_file);
  std::string version_text = version ? *version : "";
  while (!version_text.empty() && (version_text.back() == '\n' || version_text.back() == '\r'))
    version_text.pop_back();
  v.set("version", text(version_text));

  const json* final_name = at(result, {"final"});
  v.set("final", text(final_name));
  std::vector<PageView> misalignment, expanded;
  for (const char* a : kAxes)
    misalignment.push_back(degrees(number(at(result, {"misalignment_deg", a}))));
  const bool has_expanded = final_name && final_name->is_string();
  if (has_expanded)
    for (const char* a : kAxes) {
      auto u =
          number(at(result, {"methods", final_name->get<std::string>(), "uncertainty_deg", a}));
      expanded.push_back(u ? degrees(2 * *u, 6, true) : dash());
    }
  v.set("misalignment", list_of(std::move(misalignment)));
  v.set("has_expanded", has_expanded);
  v.set("expanded", list_of(std::move(expanded)));
}

// Sheet 2: every method's result (and its plot data) and the comparison of the methods.
void methods_view(PageView& v, const json& result, json& plot_data) {
  std::vector<PageView> rows;
  const json* methods = at(result, {"methods"});
  v.set("has_methods", methods && methods->is_object());
  if (methods && methods->is_object())
    for (auto m = methods->begin(); m != methods->end(); ++m)
      for (const char* a : kAxes) {
        auto value = number(at(m.value(), {"misalignment_deg", a}));
        auto u = number(at(m.value(), {"uncertainty_deg", a}));
        if (!value) continue;
        PageView row;
        row.set("result", m.key());
        row.set("method", text(at(m.value(), {"method"})));
        row.set("axis", a);
        row.set("deg", degrees(value));
        row.set("u", degrees(u));
        row.set("expanded_u", u ? degrees(2 * *u, 6, true) : dash());
        rows.push_back(row);
        plot_data["methods"].push_back({{"label", m.key()},
                                        {"axis", a},
                                        {"value", *value},
                                        {"lo", *value - 2 * u.value_or(0)},
                                        {"hi", *value + 2 * u.value_or(0)}});
      }
  v.set("methods", list_of(std::move(rows)));

  std::vector<PageView> pairs;
  const json* cmp = at(result, {"comparison_deg"});
  v.set("has_comparison", cmp && cmp->is_array() && !cmp->empty());
  if (cmp && cmp->is_array())
    for (const auto& c : *cmp) {
      PageView pair;
      pair.set("a", text(at(c, {"a"})));
      pair.set("b", text(at(c, {"b"})));
      std::vector<PageView> cells;
      for (const char* a : kAxes) {
        auto d = number(at(c, {"difference_deg", a}));
        PageView cell;
        cell.set("difference", d ? degrees(d, 4) : PageView(false));
        cell.set("bound", degrees(number(at(c, {"bound_deg", a})), 4));
        cells.push_back(cell);
      }
      pair.set("cells", list_of(std::move(cells)));
      pair.set("agree", pass_text(at(c, {"agree"})));
      pairs.push_back(pair);
    }
  v.set("comparison", list_of(std::move(pairs)));
}

// Sheet 3: the uncertainty budget, as found and as left.
void budget_view(PageView& v, const json& budget, const std::string& source, const json& result) {
  v.set("budget_source", source);
  std::vector<PageView> rows;
  const json* bm = at(budget, {"methods"});
  v.set("has_budget", bm && bm->is_object());
  if (bm && bm->is_object())
    for (auto m = bm->begin(); m != bm->end(); ++m)
      for (const char* a : kAxes) {
        const json* e = at(m.value(), {a});
        if (!e) continue;
        PageView row;
        row.set("result", m.key());
        row.set("axis", a);
        std::vector<PageView> shares;
        for (const char* k : {"accel_bias", "gyro_bias", "noise", "table_pose", "second_order",
                              "combined", "expanded"})
          shares.push_back(degrees(number(at(*e, {k})), 5));
        row.set("shares", list_of(std::move(shares)));
        rows.push_back(row);
      }
  v.set("budget", list_of(std::move(rows)));
  const json* sources = at(budget, {"sources"});
  v.set("sensor_spec", sources ? PageView(json_input::dump(*sources)) : PageView(false));

  const json* uploads = at(result, {"uploads"});
  const bool any = uploads && uploads->is_array() && !uploads->empty();
  const json* first = any ? &uploads->front() : nullptr;
  const json* last = any ? &uploads->back() : nullptr;
  v.set("as_found", first ? set_view(at(*first, {"previous", "active"})) : PageView(false));
  v.set("as_left", last ? set_view(at(*last, {"active"})) : PageView(false));
  PageView crc(false);
  if (last) {
    crc = PageView();
    crc.set("stored", crc_text(at(*last, {"crc"})));
    crc.set("expected", crc_text(at(*last, {"expected_crc"})));
  }
  v.set("crc", crc);
  v.set("upload_from", last ? text(at(*last, {"from"})) : not_recorded());
  v.set("upload_pass", last ? pass_text(at(*last, {"pass"})) : not_recorded());
}

// Sheet 4: the verification's residuals against their tolerances, and the records.
void verification_view(PageView& v, const fs::path& session, const json& result,
                       const std::optional<procedure::RunOptions>& run_options,
                       CertificateOptions options, json& plot_data) {
  // U of a residual: the calibration reading and the verification reading each contribute one
  // per-reading uncertainty (what default_verify_tolerance uses with 3 sigma).
  std::optional<Eigen::Vector3d> residual_u;
  if (run_options)
    residual_u =
        procedure::kCoverageFactor / 3.0 * procedure::default_verify_tolerance(run_options->sensor);
  const json* checks = at(result, {"verify", "checks"});
  v.set("has_checks", checks && checks->is_array());
  std::vector<PageView> check_views;
  if (checks && checks->is_array())
    for (const auto& c : *checks) {
      std::vector<PageView> axes;
      for (int i = 0; i < 3; ++i) {
        const char* a = kAxes[i];
        auto r = number(at(c, {"residual_deg", a}));
        auto t = number(at(c, {"tolerance_deg", a}));
        std::optional<double> u;
        if (residual_u) u = (*residual_u)[i];
        PageView row;
        row.set("name", text(at(c, {"name"})));
        row.set("capture", text(at(c, {"capture"})));
        row.set("axis", a);
        row.set("residual", degrees(r));
        row.set("u", degrees(u, 4, true));
        row.set("tolerance", degrees(t, 4));
        const bool ok = r && t && std::abs(*r) <= *t;
        row.set("decision", !(r && t) ? not_recorded()
                            : ok      ? shown("pass", "pass")
                                      : shown("fail", "fail"));
        row.set("near_limit", ok && u && std::abs(*r) + *u > *t);
        axes.push_back(row);
        if (r && t) {
          const json* name = at(c, {"name"});
          plot_data["verify"].push_back(
              {{"label", name && name->is_string() ? name->get<std::string>() : "check"},
               {"axis", a},
               {"value", *r},
               {"lo", *r - u.value_or(0)},
               {"hi", *r + u.value_or(0)},
               {"tlo", -*t},
               {"thi", *t}});
        }
      }
      PageView check;
      check.set("axes", list_of(std::move(axes)));
      check.set("compensated", text(at(c, {"compensated"})));
      check.set("check_pass", pass_text(at(c, {"pass"})));
      check_views.push_back(check);
    }
  v.set("checks", list_of(std::move(check_views)));
  v.set("manifest_written", options.manifest_written);
  if (options.manifest_written) {
    v.set("manifest_sha256", digest_view(sha256_of(session / "MANIFEST.sha256")));
    auto checked = verify_manifest(session);
    v.set("manifest_check", checked
                                ? shown("every file of the session hashes as listed, none missing")
                                : shown(checked.error().message(), "fail"));
  }
}

// The sheet of the sensors' own errors (result.json imu_estimates), or false when the run has
// none: per estimate each parameter with its 1-sigma, U and decision, and the residuals.
PageView imu_estimates_view(const json& result) {
  const json* estimates = at(result, {"imu_estimates"});
  if (!estimates || !estimates->is_array() || estimates->empty()) return PageView(false);
  auto num = [](const json* v, int digits) {
    auto d = number(v);
    return d ? shown(number_text::significant(*d, digits)) : dash();
  };
  std::vector<PageView> views;
  for (const auto& e : *estimates) {
    PageView ev;
    ev.set("name", text(at(e, {"name"})));
    ev.set("model", text(at(e, {"model"})));
    std::vector<PageView> rows;
    if (const json* parameters = at(e, {"parameters"}); parameters && parameters->is_object())
      for (auto it = parameters->begin(); it != parameters->end(); ++it) {
        const json& p = it.value();
        PageView row;
        row.set("parameter", it.key());
        row.set("unit", text(at(p, {"unit"})));
        // Not "value": a key of that name would hide the template's `value` partial.
        row.set("estimate", num(at(p, {"value"}), 6));
        row.set("sigma", num(at(p, {"sigma"}), 3));
        row.set("expanded", num(at(p, {"expanded"}), 3));
        const json* tolerance = at(p, {"tolerance"});
        row.set("tolerance", tolerance ? num(tolerance, 6) : dash());
        row.set("decision",
                !tolerance ? shown("reported, not judged") : pass_text(at(p, {"pass"})));
        const json* near = at(p, {"near_limit"});
        row.set("near_limit", tolerance && near && near->is_boolean() && near->get<bool>());
        std::string budget;
        if (const json* b = at(p, {"budget"}); b && b->is_object())
          for (auto s = b->begin(); s != b->end(); ++s)
            if (auto d = number(&s.value()))
              budget += (budget.empty() ? "" : ", ") + s.key().substr(0, 40) + " " +
                        number_text::significant(*d, 2);
        row.set("budget", budget.empty() ? dash() : shown(budget));
        rows.push_back(row);
      }
    ev.set("parameters", list_of(std::move(rows)));
    std::vector<PageView> residuals;
    if (const json* list = at(e, {"residuals"}); list && list->is_array())
      for (const auto& r : *list) {
        PageView row;
        row.set("capture", text(at(r, {"capture"})));
        row.set("quantity", text(at(r, {"quantity"})));
        row.set("unit", text(at(r, {"unit"})));
        std::vector<PageView> cells;
        for (const char* axis : {"x", "y", "z"}) {
          PageView cell;
          cell.set("residual", num(at(r, {"value", axis}), 3));
          cell.set("normalised", num(at(r, {"normalised", axis}), 2));
          cells.push_back(cell);
        }
        row.set("cells", list_of(std::move(cells)));
        residuals.push_back(row);
      }
    ev.set("residuals", list_of(std::move(residuals)));
    ev.set("chi2", num(at(e, {"chi2"}), 4));
    ev.set("dof", text(at(e, {"dof"})));
    ev.set("sigma0", num(at(e, {"sigma0"}), 3));
    ev.set("worst_residual", text(at(e, {"worst_residual"})));
    ev.set("worst_residual_sigma", num(at(e, {"worst_residual_sigma"}), 3));
    ev.set("max_residual_sigma", num(at(e, {"max_residual_sigma"}), 3));
    ev.set("estimate_pass", pass_text(at(e, {"pass"})));
    views.push_back(ev);
  }
  PageView sheet;
  sheet.set("estimates", list_of(std::move(views)));
  return sheet;
}

// Sheets 5...: the captures, two per sheet, each with its samples for the plots.
void captures_view(PageView& v, const fs::path& session, const json& result, json& plot_data) {
  const json* captures = at(result, {"captures"});
  const std::size_t count = captures && captures->is_array() ? captures->size() : 0;
  std::vector<PageView> sheets, on_sheet;
  auto opt = [](std::optional<double> d) { return d ? json(*d) : json(); };
  for (std::size_t i = 0; i < count; ++i) {
    const json& c = (*captures)[i];
    const json* name_v = at(c, {"name"});
    const std::string name = name_v && name_v->is_string() ? name_v->get<std::string>() : "";
    Series s;
    if (procedure::check_capture_name(name))
      s = read_series(session / "captures" / (name + ".csv"),
                      number(at(c, {"mean_deg", "heading"})).value_or(0));
    auto deg = [&](std::initializer_list<std::string_view> path, int decimals) {
      return degrees(number(at(c, path)), decimals);
    };
    PageView cv;
    cv.set("name", name);
    cv.set("index", std::to_string(i));
    cv.set("mean_roll", deg({"mean_deg", "roll"}, 6));
    cv.set("mean_pitch", deg({"mean_deg", "pitch"}, 6));
    cv.set("mean_heading", deg({"mean_deg", "heading"}, 6));
    cv.set("std_roll", deg({"std_deg", "roll"}, 5));
    cv.set("std_pitch", deg({"std_deg", "pitch"}, 5));
    cv.set("std_yaw", deg({"std_deg", "yaw"}, 5));
    cv.set("sem_roll", deg({"mean_sigma_deg", "roll"}, 6));
    cv.set("sem_pitch", deg({"mean_sigma_deg", "pitch"}, 6));
    cv.set("sem_yaw", deg({"mean_sigma_deg", "yaw"}, 6));
    cv.set("spread", deg({"spread_deg"}, 5));
    cv.set("samples", text(at(c, {"samples"})));
    cv.set("duration", deg({"duration_s"}, 1));
    cv.set("lost", text(at(c, {"lost"})));
    cv.set("pose_roll", deg({"pose_deg", "roll"}, 3));
    cv.set("pose_pitch", deg({"pose_deg", "pitch"}, 3));
    cv.set("pose_heading", deg({"pose_deg", "heading"}, 3));
    cv.set("capture_started", text(at(c, {"started"})));
    cv.set("capture_finished", text(at(c, {"finished"})));
    cv.set("no_samples", s.t.empty());
    cv.set("unreadable",
           !s.t.empty() && s.unreadable ? PageView(std::to_string(s.unreadable)) : PageView(false));
    on_sheet.push_back(cv);
    plot_data["captures"].push_back({{"index", i},
                                     {"name", name},
                                     {"t", s.t},
                                     {"roll", s.roll},
                                     {"pitch", s.pitch},
                                     {"heading", s.heading},
                                     {"mean",
                                      {{"roll", opt(number(at(c, {"mean_deg", "roll"})))},
                                       {"pitch", opt(number(at(c, {"mean_deg", "pitch"})))},
                                       {"heading", opt(number(at(c, {"mean_deg", "heading"})))}}},
                                     {"std",
                                      {{"roll", opt(number(at(c, {"std_deg", "roll"})))},
                                       {"pitch", opt(number(at(c, {"std_deg", "pitch"})))},
                                       {"yaw", opt(number(at(c, {"std_deg", "yaw"})))}}}});
    if (i % 2 == 1 || i + 1 == count) {
      PageView sheet;
      sheet.set("sheet", std::to_string(i / 2 + 1));
      sheet.set("first", std::to_string(i / 2 * 2 + 1));
      sheet.set("last", std::to_string(i + 1));
      sheet.set("count", std::to_string(count));
      sheet.set("captures", list_of(std::move(on_sheet)));
      on_sheet.clear();
      sheets.push_back(sheet);
    }
  }
  v.set("capture_sheets", list_of(std::move(sheets)));
}

// The drift page's sheet of the sensors' own errors over time (the records' imu_estimates), or
// false when no record has one: per parameter every session's value, U and decision, oldest
// first, and their plot data (plot_data["imu"], only then).
PageView imu_history_view(const std::vector<records::SessionRecord>& history, json& plot_data) {
  struct Entry {
    const records::SessionRecord* record;
    const records::ImuEstimate* estimate;
    const records::ImuParameter* parameter;
  };
  std::vector<Entry> entries;
  for (const auto& r : history)
    for (const auto& e : r.imu_estimates)
      for (const auto& p : e.parameters)
        entries.push_back({&r, &e, &p});
  if (entries.empty()) return PageView(false);
  // By parameter, each oldest first (the history is sorted already).
  std::stable_sort(entries.begin(), entries.end(), [](const Entry& a, const Entry& b) {
    return a.parameter->parameter < b.parameter->parameter;
  });
  auto num = [](double v, int digits) { return shown(number_text::significant(v, digits)); };
  std::vector<PageView> rows;
  std::size_t parameters = 0;
  json points = json::array();
  for (std::size_t i = 0; i < entries.size(); ++i) {
    const auto& [r, e, p] = entries[i];
    const bool first = i == 0 || entries[i - 1].parameter->parameter != p->parameter;
    parameters += first ? 1 : 0;
    PageView row;
    row.set("parameter", first ? shown(p->parameter) : PageView(false));
    row.set("started", text(r->started));
    row.set("session", r->session_id);
    row.set("estimate", text(e->name));
    row.set("unit", text(p->unit));
    row.set("estimate_value", num(p->value, 6));
    row.set("expanded", num(p->expanded, 3));
    row.set("tolerance", p->tolerance ? num(*p->tolerance, 6) : dash());
    row.set("decision", !p->pass   ? shown("reported, not judged")
                        : *p->pass ? shown("pass", "pass")
                                   : shown("fail", "fail"));
    row.set("near_limit", p->near_limit);
    rows.push_back(row);
    if (r->started.empty()) continue;
    points.push_back({{"parameter", p->parameter},
                      {"unit", p->unit},
                      {"estimate", e->name},
                      {"started", r->started},
                      {"session", r->session_id},
                      {"value", p->value},
                      {"lo", p->value - p->expanded},
                      {"hi", p->value + p->expanded},
                      {"tolerance", p->tolerance ? json(*p->tolerance) : json()},
                      {"pass", p->pass ? json(*p->pass) : json()}});
  }
  plot_data["imu"] = std::move(points);
  PageView sheet;
  sheet.set("parameter_count", std::to_string(parameters));
  sheet.set("rows", list_of(std::move(rows)));
  return sheet;
}

// The drift page's view: the unit, the calibrations and the drift (and their plot data).
PageView drift_view(std::int64_t serial, const std::vector<records::SessionRecord>& history,
                    std::string_view database, json& plot_data) {
  const auto drifts = records::drift(history);
  std::map<std::string, const records::Drift*> drift_of;
  for (const auto& d : drifts)
    drift_of[d.session] = &d;
  // Three cells of degrees, each "value &plusmn; U" when `u` gives its standard uncertainty.
  auto axes_cells = [](const records::Axes& v, const records::Axes* u) {
    std::vector<PageView> cells;
    for (int k = 0; k < 3; ++k) {
      PageView cell;
      cell.set("deg", degrees(v[k], 4));
      cell.set("expanded_u", u && v[k] && (*u)[k] ? degrees(2 * *(*u)[k], 4) : PageView(false));
      cells.push_back(cell);
    }
    return list_of(std::move(cells));
  };
  auto opt = [](std::optional<double> v) { return v ? json(*v) : json(); };

  std::size_t flagged = 0, undated = 0;
  for (const auto& d : drifts)
    flagged += d.flagged ? 1 : 0;
  std::vector<PageView> calibrations;
  for (const auto& r : history) {
    const records::ParameterSet* left = r.as_left();
    PageView row;
    row.set("started", text(r.started));
    row.set("session", r.session_id);
    row.set("outcome", r.outcome);
    row.set("found", axes_cells(r.misalignment_deg, &r.uncertainty_deg));
    row.set("left", left ? axes_cells(left->deg, nullptr) : PageView(false));
    row.set("rig", text(r.rig.id));
    calibrations.push_back(row);
    if (r.started.empty()) {
      ++undated;
      continue;
    }
    const records::Drift* d = drift_of.count(r.session_id) ? drift_of[r.session_id] : nullptr;
    for (int k = 0; k < 3; ++k) {
      const auto found = r.misalignment_deg[k];
      const auto u = r.uncertainty_deg[k];
      const auto left_k = left ? left->deg[k] : std::nullopt;
      if (!found && !left_k) continue;
      // The U of the as-left is that of the result written: the session's own when it wrote it.
      json point = {
          {"axis", kAxes[k]},
          {"started", r.started},
          {"session", r.session_id},
          {"found", opt(found)},
          {"lo", opt(found ? std::optional(*found - 2 * u.value_or(0)) : std::nullopt)},
          {"hi", opt(found ? std::optional(*found + 2 * u.value_or(0)) : std::nullopt)},
          {"left", opt(left_k)},
          {"llo", opt(left_k ? std::optional(*left_k - 2 * u.value_or(0)) : std::nullopt)},
          {"lhi", opt(left_k ? std::optional(*left_k + 2 * u.value_or(0)) : std::nullopt)},
          {"blo", nullptr},
          {"bhi", nullptr},
          {"flagged", false}};
      if (d && d->bound_deg[k] && d->previous_left_deg[k] && d->drift_deg[k]) {
        point["blo"] = *d->previous_left_deg[k] - *d->bound_deg[k];
        point["bhi"] = *d->previous_left_deg[k] + *d->bound_deg[k];
        point["flagged"] = std::abs(*d->drift_deg[k]) > *d->bound_deg[k];
      }
      plot_data["drift"].push_back(std::move(point));
    }
  }

  PageView v;
  v.set("title", fmt::format("Drift of INS serial {}", serial));
  v.set("serial", std::to_string(serial));
  PageView identity(false);
  if (!history.empty()) {
    const auto& last = history.back();
    auto hex = [](const std::optional<std::int64_t>& id) {
      return id ? shown(fmt::format("0x{:08X}", *id)) : not_recorded();
    };
    identity = PageView();
    identity.set("vendor", hex(last.ins_vendor));
    identity.set("product", hex(last.ins_product));
    identity.set("revision", hex(last.ins_revision));
  }
  v.set("identity", identity);
  v.set("calibration_count", std::to_string(history.size()));
  v.set("undated", undated ? PageView(std::to_string(undated)) : PageView(false));
  v.set("no_drift", drifts.empty());
  v.set("flagged",
        !drifts.empty() && flagged ? PageView(std::to_string(flagged)) : PageView(false));
  v.set("none_flagged", !drifts.empty() && !flagged);
  v.set("compared", std::to_string(drifts.size()));
  v.set("database", text(std::string(database)));
  v.set("issued", iso_time(std::chrono::system_clock::now()));
  v.set("software", std::string(rig::version()));
  v.set("calibrations", list_of(std::move(calibrations)));
  std::vector<PageView> drift_rows;
  for (const auto& d : drifts) {
    PageView row;
    row.set("started", d.started);
    row.set("session", d.session);
    row.set("previous", d.previous_session);
    row.set("drift", axes_cells(d.drift_deg, nullptr));
    row.set("bound", axes_cells(d.bound_deg, nullptr));
    row.set("drifted", d.flagged);
    row.set("set_changed", d.set_changed);
    drift_rows.push_back(row);
  }
  v.set("drifts", list_of(std::move(drift_rows)));
  v.set("imu", imu_history_view(history, plot_data));
  return v;
}

}  // namespace

Result<std::string> certificate_html(const fs::path& session, CertificateOptions options) {
  auto result_doc = json_input::read_file(session / "result.json", file_kind::session_file);
  if (!result_doc) return result_doc.error();
  if (!result_doc->is_object())
    return Error(Errc::invalid_argument, (session / "result.json").string() +
                                             ": not a JSON object: the session's run "
                                             "record is damaged; check its manifest");
  const json& result = *result_doc;
  YAML::Node config;
  if (auto c = yamlcfg::load_file(session / "config.yaml", file_kind::configuration)) config = *c;
  const std::string session_id =
      at(result, {"session"}) && at(result, {"session"})->is_string()
          ? at(result, {"session"})->get<std::string>()
          : (session / "").lexically_normal().parent_path().filename().string();
  auto inputs = config::load_session_inputs(session);
  std::optional<procedure::RunOptions> run_options;
  if (inputs) run_options = inputs->options;
  std::string budget_source;
  const json budget = session_budget(result, inputs, budget_source);

  json plot_data = {
      {"captures", json::array()}, {"methods", json::array()}, {"verify", json::array()}};
  PageView v;
  const std::string cert_id = "CAL-" + session_id;
  v.set("title", "Calibration certificate " + cert_id);
  v.set("cert_id", cert_id);
  v.set("session", session_id);
  v.set("issued", iso_time(std::chrono::system_clock::now()));
  v.set("not_recorded", not_recorded());
  identity_view(v, session, result, config);
  methods_view(v, result, plot_data);
  budget_view(v, budget, budget_source, result);
  verification_view(v, session, result, run_options, options, plot_data);
  v.set("imu_estimates", imu_estimates_view(result));
  v.set("operator_answers", operator_answers_view(result));
  captures_view(v, session, result, plot_data);
  v.set("data", script_json(plot_data));
  return render_page(Page::certificate, std::move(v));
}

Result<std::string> drift_html(std::int64_t serial, std::vector<records::SessionRecord> history,
                               std::string_view database) {
  std::sort(history.begin(), history.end(), [](const auto& a, const auto& b) {
    return a.started != b.started ? a.started < b.started : a.session_id < b.session_id;
  });
  json plot_data = {{"drift", json::array()}};
  PageView v = drift_view(serial, history, database, plot_data);
  v.set("data", script_json(plot_data));
  return render_page(Page::drift, std::move(v));
}

}  // namespace rig::daemon
