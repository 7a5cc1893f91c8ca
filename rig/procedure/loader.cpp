#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <functional>
#include <optional>
#include <set>
#include <sstream>
#include <unordered_set>

#include "drivers/table/axes.hpp"
#include "rig/base/name_list.hpp"
#include "rig/base/number_text.hpp"
#include "rig/base/procedure_path.hpp"
#include "rig/base/shown_text.hpp"
#include "rig/base/text_file.hpp"
#include "rig/base/yaml_input.hpp"
#include "rig/procedure/loader_parser.hpp"
#include "rig/procedure/procedure.hpp"

namespace rig::procedure {

std::string Diagnostic::to_string() const {
  if (line > 0) return file + ":" + std::to_string(line) + ": " + message;
  return file + ": " + message;
}

std::string to_string(const std::vector<Diagnostic>& diagnostics) {
  std::string out;
  for (const auto& d : diagnostics) {
    if (!out.empty()) out += '\n';
    out += d.to_string();
  }
  return out;
}

void keep_first_of_each(std::vector<Diagnostic>& diagnostics) {
  std::unordered_set<std::string> seen;
  std::vector<Diagnostic> unique;
  for (auto& d : diagnostics) {
    std::string key = d.file;
    key += '\0';
    key += std::to_string(d.line);
    key += '\0';
    key += d.message;
    if (seen.insert(std::move(key)).second) unique.push_back(std::move(d));
  }
  diagnostics = std::move(unique);
}

std::string_view to_string(ParameterType type) {
  switch (type) {
    case ParameterType::number:
      return "number";
    case ParameterType::string:
      return "string";
    case ParameterType::boolean:
      return "bool";
    case ParameterType::list:
      return "list";
  }
  return "?";
}

std::string_view to_string(EstimateModel model) {
  switch (model) {
    case EstimateModel::imu_multiposition:
      return "imu-multiposition";
    case EstimateModel::gyro_rate_transfer:
      return "gyro-rate-transfer";
    case EstimateModel::misalignment:
      break;
  }
  return "misalignment";
}

std::string_view to_string(Method method) {
  switch (method) {
    case Method::rate_table:
      return "rate-table";
    case Method::level_reversal:
      return "level-reversal";
    case Method::standing_reversal:
      return "standing-reversal";
    case Method::roll_reversal:
      return "roll-reversal";
  }
  return "?";
}

std::array<bool, 3> observed_axes(Method method) {
  switch (method) {
    case Method::rate_table:
      return {true, true, true};
    case Method::level_reversal:
      return {true, true, false};
    case Method::standing_reversal:
      return {false, false, true};
    case Method::roll_reversal:
      return {false, true, true};
  }
  return {false, false, false};
}

std::string_view to_string(Phase phase) {
  switch (phase) {
    case Phase::setup:
      return "setup";
    case Phase::main:
      return "main";
    case Phase::teardown:
      return "teardown";
  }
  return "?";
}

Result<void> check_capture_name(std::string_view name) {
  bool fine = !name.empty() && name.size() <= 64 && name.front() != '.';
  for (char c : name)
    fine =
        fine && (std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.');
  if (fine) return ok();
  return Error(Errc::invalid_argument,
               "capture name " + shown_text(name, 64) +
                   " is not allowed: it names the capture's files in the session, so use 1 to 64 "
                   "letters, digits, '_', '-' or '.' (not first), e.g. roll180 or h${heading}");
}

Result<void> check_procedure_name(std::string_view name) {
  bool fine = !name.empty() && name.size() <= kMaxProcedureNameLength;
  for (char c : name)
    fine = fine && (std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-');
  if (fine) return ok();
  return Error(Errc::invalid_argument, "procedure name " +
                                           shown_text(name, kMaxProcedureNameLength) +
                                           " is not allowed: it names the procedure's sessions "
                                           "(YYYYmmddTHHMMSSZ-<name>-<serial>), so use 1 to " +
                                           std::to_string(kMaxProcedureNameLength) +
                                           " letters, digits, '-' or '_', e.g. full-calibration");
}

Result<void> check_until_sigma_deg(double sigma_deg) {
  if (sigma_deg > 0 && sigma_deg <= kMaxUntilSigmaDeg) return ok();
  return Error(Errc::invalid_argument, "until_sigma_deg must be above 0 and at most " +
                                           number_text::significant(kMaxUntilSigmaDeg, 6) +
                                           " deg (the 1-sigma of the mean), got " +
                                           number_text::significant(sigma_deg, 12));
}

Result<void> check_capture_min_max(Seconds min, Seconds max) {
  if (min <= max) return ok();
  return Error(Errc::invalid_argument, "min_s " + number_text::significant(min.count(), 12) +
                                           " s is above max_s " +
                                           number_text::significant(max.count(), 12) + " s");
}

Result<void> check_step_count(std::uint64_t steps, std::size_t max_steps) {
  if (steps <= max_steps) return ok();
  return Error(Errc::invalid_argument,
               "procedure has " + number_text::grouped(steps) +
                   " steps after expanding repeat and station (a station is a move, wait_ins, "
                   "settle and capture), more than limits.max_steps " +
                   number_text::grouped(max_steps) +
                   ": split it or raise the limit (limits.max_steps in the rig's configuration)");
}

const std::vector<Step>& Procedure::steps(Phase phase) const {
  switch (phase) {
    case Phase::setup:
      return setup;
    case Phase::main:
      return main;
    case Phase::teardown:
      return teardown;
  }
  return main;
}

nlohmann::json Procedure::parameter_values() const {
  nlohmann::json out = nlohmann::json::object();
  for (const auto& p : parameters)
    out[p.name] = p.value;
  return out;
}

std::string Validation::message() const {
  if (diagnostics.empty()) return procedure ? "valid" : "not loaded";
  return procedure::to_string(diagnostics);
}

namespace loader_detail {

/// A YAML scalar as a number, as YAML::convert<double> reads it (a stream: signs, decimals,
/// exponents, .inf, .nan), with plain decimal text read by std::from_chars: the same value
/// (both round correctly) at a fraction of a stream's cost, which was an eighth of a long
/// procedure's load.
bool decode_number(const YAML::Node& node, double& out) {
  if (!node.IsScalar()) return false;
  const std::string& text = node.Scalar();
  const bool plain = !text.empty() && text.find_first_not_of("0123456789.eE-") == std::string::npos;
  if (plain) {
    double v = 0;
    const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
    if (ec == std::errc() && end == text.data() + text.size()) {
      out = v;
      return true;
    }
  }
  return YAML::convert<double>::decode(node, out);
}

bool is_step_kind(std::string_view kind) {
  return std::find(kStepKinds.begin(), kStepKinds.end(), kind) != kStepKinds.end();
}

/// "power, drives, ..., report": the step kinds for messages.
std::string step_kinds_text() {
  std::string list;
  for (auto k : kStepKinds)
    list += (list.empty() ? "" : ", ") + std::string(k);
  return list;
}

std::string pose_text(const math::Euler& e) {
  return "roll " + number_text::significant(e.roll_deg, 12) + " pitch " +
         number_text::significant(e.pitch_deg, 12) + " heading " +
         number_text::significant(e.heading_deg, 12);
}

namespace {

// Step counts of repeats of repeats: they stop at a number that no limit allows.
constexpr std::uint64_t kCountCeiling = std::uint64_t{1} << 62;
std::uint64_t saturating_add(std::uint64_t a, std::uint64_t b) {
  return a >= kCountCeiling - std::min(b, kCountCeiling) ? kCountCeiling : a + b;
}
std::uint64_t saturating_mul(std::uint64_t a, std::uint64_t b) {
  if (a == 0 || b == 0) return 0;
  return a > kCountCeiling / b ? kCountCeiling : a * b;
}

std::optional<ParameterType> parameter_type(const std::string& text) {
  if (text == "number") return ParameterType::number;
  if (text == "string") return ParameterType::string;
  if (text == "bool") return ParameterType::boolean;
  if (text == "list") return ParameterType::list;
  return std::nullopt;
}

/// The JSON value of a YAML value of a declared type, or why not.
std::optional<std::string> to_json(const YAML::Node& node, ParameterType type,
                                   nlohmann::json& out) {
  switch (type) {
    case ParameterType::number: {
      double v = 0;
      if (!decode_number(node, v) || !std::isfinite(v)) return "is not a number";
      out = v;
      return std::nullopt;
    }
    case ParameterType::boolean: {
      bool v = false;
      if (!node.IsScalar() || !YAML::convert<bool>::decode(node, v)) return "is not true or false";
      out = v;
      return std::nullopt;
    }
    case ParameterType::string:
      if (!node.IsScalar()) return "is not text";
      out = node.Scalar();
      return std::nullopt;
    case ParameterType::list: {
      if (!node.IsSequence()) return "is not a list [a, b, ...]";
      out = nlohmann::json::array();
      for (const auto& item : node) {
        if (!item.IsScalar()) return "has an item that is not a single value";
        double v = 0;
        if (decode_number(item, v) && std::isfinite(v))
          out.push_back(v);
        else
          out.push_back(item.Scalar());
      }
      return std::nullopt;
    }
  }
  return "has an unknown type";
}

}  // namespace

void Parser::parse_parameters(const YAML::Node& node, const Overrides& overrides, Procedure& out) {
  std::set<std::string> declared;
  if (node.IsDefined() && !node.IsNull() && check_map(node, "parameters")) {
    for (auto it = node.begin(); it != node.end(); ++it) {
      Parameter p;
      p.name = it->first.Scalar();
      p.where = {file_, line_of(it->first)};
      const std::string what = "parameter " + shown_text(p.name, 64);
      declared.insert(p.name);
      declared_.insert(p.name);
      unusable_.insert(p.name);  // until its value is accepted below
      const YAML::Node spec = it->second;
      if (!check_map(spec, what)) continue;
      check_keys(spec, what, {"default", "type", "unit", "description", "min", "max"});
      if (auto t = spec["type"]; t.IsDefined()) {
        auto parsed = parameter_type(t.Scalar());
        if (!parsed) {
          error(t, what + ": unknown type " + shown_text(t.Scalar(), 64) +
                       "; use number, string, bool or list");
          continue;
        }
        p.type = *parsed;
      }
      if (auto u = spec["unit"]; u.IsDefined()) p.unit = u.Scalar();
      if (auto d = spec["description"]; d.IsDefined()) p.description = d.Scalar();
      if (auto m = spec["min"]; m.IsDefined()) p.min = as_number(m, what + ": min");
      if (auto m = spec["max"]; m.IsDefined()) p.max = as_number(m, what + ": max");
      if ((p.min || p.max) && p.type != ParameterType::number)
        error(it->first, what + ": min and max apply to numbers only");
      std::string origin = "default";
      const auto o = overrides.find(p.name);
      YAML::Node value;
      if (o == overrides.end()) {
        // (A missing key of a const node is an invalid node: reset() would throw on it.)
        if (auto d = optional(spec, "default"); d.IsDefined()) value.reset(d);
      } else {
        origin = "--set " + shown_text(p.name + "=" + o->second, 80);
        yamlcfg::ParseFailure failure;
        if (p.type == ParameterType::string) {
          value.reset(YAML::Node(o->second));
        } else if (auto parsed = yamlcfg::parse(o->second, "--set", &failure)) {
          value.reset(*parsed);
        } else {
          error(it->first, what + ": " + origin + " is not a valid " +
                               std::string(to_string(p.type)) + " (" + failure.what + ")");
          continue;
        }
        p.overridden = true;
      }
      if (!value.IsDefined() || value.IsNull()) {
        const char* example = p.type == ParameterType::list      ? "[0, 180]"
                              : p.type == ParameterType::boolean ? "false"
                              : p.type == ParameterType::string  ? "unit-a"
                                                                 : "3";
        error(it->first, what + ": has no default; give one (e.g. " + p.name + ": {default: " +
                             example + ", type: " + std::string(to_string(p.type)) +
                             "}) so the procedure runs without --set");
        continue;
      }
      if (auto why = to_json(value, p.type, p.value)) {
        error(p.overridden ? it->first : value, what + ": " + origin + " value " + describe(value) +
                                                    " " + *why + " (type " +
                                                    std::string(to_string(p.type)) + ")");
        continue;
      }
      if (p.type == ParameterType::number) {
        const double v = p.value.get<double>();
        if (p.min && v < *p.min)
          error(p.overridden ? it->first : value,
                what + ": " + origin + " value " + number_text::significant(v, 12) +
                    " is below min " + number_text::significant(*p.min, 12));
        if (p.max && v > *p.max)
          error(p.overridden ? it->first : value,
                what + ": " + origin + " value " + number_text::significant(v, 12) +
                    " is above max " + number_text::significant(*p.max, 12));
      }
      scope_.erase(p.name);
      scope_.emplace(p.name, value);
      unusable_.erase(p.name);
      out.parameters.push_back(std::move(p));
    }
  }
  for (const auto& [name, value] : overrides) {
    if (declared.count(name)) continue;
    error(node.IsDefined() ? line_of(node) : 1,
          "--set " + shown_text(name + "=" + value, 80) + ": the procedure has no parameter " +
              shown_text(name, 64) + " (parameters: " + capped_list(declared) + ")");
  }
}

std::uint64_t Parser::count_steps(const YAML::Node& steps) const {
  if (!steps.IsDefined() || !steps.IsSequence()) return 0;
  std::uint64_t count = 0;
  for (const auto& item : steps) {
    if (!item.IsMap()) continue;
    std::string kind;
    YAML::Node body;
    for (auto it = item.begin(); it != item.end() && kind.empty(); ++it)
      if (it->first.Scalar() != "name" && it->first.Scalar() != "stop_on_failure")
        kind = it->first.Scalar(), body.reset(it->second);
    if (kind == "station") {
      // A move when it has a pose or axes, then wait_ins, settle, capture.
      const bool moves = body.IsMap() && (body["pose"].IsDefined() || body["axes"].IsDefined());
      count = saturating_add(count, moves ? 4 : 3);
    } else if (kind == "repeat") {
      if (!body.IsMap()) continue;
      const YAML::Node over = body["over"];
      std::uint64_t values = 0;
      if (over.IsSequence()) {
        values = over.size();
      } else if (over.IsMap() && over.size() == 1) {
        YAML::Node list = over.begin()->second;
        // A list parameter ("${headings}"): its value.
        const std::string& text = list.IsScalar() ? list.Scalar() : std::string();
        if (text.size() > 3 && text.rfind("${", 0) == 0 && text.back() == '}')
          if (auto found = scope_.find(text.substr(2, text.size() - 3)); found != scope_.end())
            list.reset(found->second);
        if (list.IsSequence()) values = list.size();
      }
      count = saturating_add(count, saturating_mul(values, count_steps(body["steps"])));
    } else if (!kind.empty()) {
      count = saturating_add(count, 1);
    }
  }
  return count;
}

std::vector<Step> Parser::parse_steps(const YAML::Node& node, const std::string& where,
                                      std::uint64_t expected) {
  std::vector<Step> out;
  out.reserve(static_cast<std::size_t>(std::min<std::uint64_t>(expected, max_steps_)));
  if (!node.IsDefined() || node.IsNull()) return out;
  if (!node.IsSequence()) {
    error(node, where + ": expected a list of steps (- move: {...}), got " + describe(node));
    return out;
  }
  for (const auto& item : node)
    parse_step(item, where, out);
  return out;
}

void Parser::parse_step(const YAML::Node& item, const std::string& where, std::vector<Step>& out) {
  const int outer_line = current_line_;
  current_line_ = item.Mark().line >= 0 ? item.Mark().line + 1 : current_line_;
  struct Restore {
    int& line;
    int value;
    ~Restore() { line = value; }
  } restore{current_line_, outer_line};
  if (!item.IsMap()) {
    error(item, where + ": a step is a one-key map such as '- capture: {name: a, duration_s: 5}'" +
                    ", got " + describe(item));
    return;
  }
  std::string kind;
  YAML::Node body;
  std::optional<std::string> name;
  std::optional<bool> stop;
  for (auto it = item.begin(); it != item.end(); ++it) {
    const std::string key = it->first.Scalar();
    if (key == "name") {
      name = as_string(it->second, where + ": step name");
    } else if (key == "stop_on_failure") {
      stop = as_bool(it->second, where + ": stop_on_failure");
    } else if (kind.empty()) {
      kind = key;
      body = it->second;
    } else {
      error(it->first, where + ": one step per list item: found both " + shown_text(kind, 64) +
                           " and " + shown_text(key, 64) + "; put each in its own '- ' item");
    }
  }
  if (kind.empty()) {
    error(item, where + ": the step has no kind (" + step_kinds_text() + ", station, repeat)");
    return;
  }
  if (kind == "repeat") {
    if (name || stop)
      error(item, "repeat: name and stop_on_failure belong on the steps inside the repeat");
    parse_repeat(body, where, out);
    return;
  }
  if (kind == "station") {
    if (name)
      error(item,
            "station: its name goes inside, as the capture's: - station: {name: h0, pose: "
            "{...}}");
    parse_station(body, item, where, stop, out);
    return;
  }
  add_step(kind, body, item, name, stop, out);
}

void Parser::add_step(std::string kind, const YAML::Node& given, const YAML::Node& item,
                      std::optional<std::string> name, std::optional<bool> stop,
                      std::vector<Step>& out) {
  if (!is_step_kind(kind)) {
    error(item,
          "unknown step " + shown_text(kind, 64) + "; steps: " + step_kinds_text() + ", repeat");
    return;
  }
  if (given.IsNull()) {
    Body empty;
    empty.where.reset(given);
    return add_step(kind, std::move(empty), item, std::move(name), stop, out);
  }
  if (!check_map(given, kind)) return;
  add_step(kind, Body::of(given), item, std::move(name), stop, out);
}

void Parser::add_step(const std::string& kind, Body body, const YAML::Node& item,
                      std::optional<std::string> name, std::optional<bool> stop,
                      std::vector<Step>& out) {
  // count_steps said the procedure fits; should the expansion still grow beyond the limit
  // (a count it could not foresee), it stops here.
  if (++added_ > max_steps_) {
    if (added_ == max_steps_ + 1)
      error(item, "procedure: more than limits.max_steps " + number_text::grouped(max_steps_) +
                      " steps after expanding repeat and station: split it or raise the limit");
    return;
  }
  body = with_defaults(kind, std::move(body));
  std::string label;
  auto action = parse_action(kind, body, label);
  if (!action) return;
  Step step;
  step.action = std::move(*action);
  step.name = name ? *name : label;
  step.stop_on_failure = stop;
  step.where = {file_, line_of(item)};
  out.push_back(std::move(step));
}

Body Parser::with_defaults(const std::string& kind, Body body) const {
  const auto d = defaults_.find(kind);
  if (d == defaults_.end()) return body;
  // Keys that are one choice of several (a capture's fixed length or its until-sigma form):
  // a step that makes the choice takes none of the defaults' other choice.
  static const std::map<std::string, std::vector<std::vector<std::string>>> kChoices = {
      {"capture", {{"duration_s"}, {"until_sigma_deg", "max_s", "min_s"}, {"rotate"}}}};
  std::set<std::string> excluded;
  if (auto c = kChoices.find(kind); c != kChoices.end())
    for (const auto& group : c->second) {
      const bool chosen = std::any_of(group.begin(), group.end(),
                                      [&](const std::string& k) { return body.has(k); });
      if (!chosen) continue;
      for (const auto& other : c->second)
        if (&other != &group) excluded.insert(other.begin(), other.end());
    }
  // The defaults first, then the step's own keys (as a merged map lists them).
  Body merged;
  for (auto it = d->second.begin(); it != d->second.end(); ++it) {
    const std::string key = it->first.Scalar();
    if (!body.has(key) && !excluded.count(key))
      merged.entries.push_back({key, it->first, it->second});
  }
  for (auto& e : body.entries)
    merged.entries.push_back(std::move(e));
  return merged;  // (its `where` has no mark: errors about the map point at the step's line)
}

void Parser::parse_defaults(const YAML::Node& node) {
  if (!node.IsDefined() || node.IsNull()) return;
  if (!check_map(node, "defaults")) return;
  for (auto it = node.begin(); it != node.end(); ++it) {
    const std::string kind = it->first.IsScalar() ? it->first.Scalar() : std::string("?");
    if (!is_step_kind(kind)) {
      error(it->first, "defaults: " + shown_text(kind, 64) +
                           " is not a step kind; defaults are given per " +
                           "step kind: " + step_kinds_text());
      continue;
    }
    if (!check_map(it->second, "defaults: " + kind)) continue;
    if (it->second["name"].IsDefined())
      error(it->second["name"], "defaults: " + kind + ": a name cannot be a default (names must " +
                                    "be unique); give it on the step");
    defaults_.erase(kind);
    defaults_.emplace(kind, it->second);
  }
}

void Parser::parse(const YAML::Node& root, const Overrides& overrides, Procedure& out) {
  if (!root.IsMap()) {
    error(root, "a procedure is a map with name, parameters, setup, main and teardown; got " +
                    describe(root));
    return;
  }
  check_keys(root, "procedure",
             {"name", "description", "parameters", "defaults", "setup", "main", "teardown",
              "stop_on_failure"});
  if (auto n = need(root, "name", "procedure"); n.IsDefined()) {
    if (!n.IsScalar())
      error(n, "procedure: name: expected text, got " + describe(n));
    else if (auto named = check_procedure_name(n.Scalar()); !named)
      error(n, "procedure: " + named.error().message());
    else
      out.name = n.Scalar();
  }
  if (auto d = optional(root, "description"); d.IsDefined()) out.description = d.Scalar();
  if (auto s = optional(root, "stop_on_failure"); s.IsDefined())
    if (auto v = as_bool(s, "procedure: stop_on_failure")) out.stop_on_failure = *v;
  parse_parameters(root["parameters"], overrides, out);
  parse_defaults(root["defaults"]);
  // Counted before anything is expanded: a repeat inside a repeat can ask for millions.
  const std::uint64_t counts[3] = {count_steps(root["setup"]), count_steps(root["main"]),
                                   count_steps(root["teardown"])};
  const auto count = saturating_add(saturating_add(counts[0], counts[1]), counts[2]);
  if (auto fits = check_step_count(count, max_steps_); !fits) {
    error(root, fits.error().message());
    return;
  }
  out.setup = parse_steps(root["setup"], "setup", counts[0]);
  out.main = parse_steps(root["main"], "main", counts[1]);
  out.teardown = parse_steps(root["teardown"], "teardown", counts[2]);
  if (!root["main"].IsDefined() || (root["main"].IsSequence() && root["main"].size() == 0))
    error(root, "procedure: 'main' needs at least one step");
}

}  // namespace loader_detail

namespace {

/// Offset of the first byte that is not part of a well-formed UTF-8 sequence, if any.
std::optional<std::size_t> first_invalid_utf8(std::string_view text) {
  std::size_t i = 0;
  while (i < text.size()) {
    const auto c = static_cast<unsigned char>(text[i]);
    std::size_t n = c < 0x80           ? 1
                    : (c >> 5) == 0x6  ? 2
                    : (c >> 4) == 0xE  ? 3
                    : (c >> 3) == 0x1E ? 4
                                       : 0;
    if (n == 0 || (n == 2 && c < 0xC2) || i + n > text.size()) return i;
    for (std::size_t k = 1; k < n; ++k)
      if ((static_cast<unsigned char>(text[i + k]) & 0xC0) != 0x80) return i;
    i += n;
  }
  return std::nullopt;
}

}  // namespace

Loaded parse_procedure(std::string_view text, const std::string& file, const Overrides& overrides,
                       std::size_t max_steps) {
  Loaded loaded;
  loaded.procedure.file = file;
  loaded.procedure.source_text = std::string(text);
  // The run record is JSON, which carries UTF-8 only: refuse other text here, with its line.
  if (auto bad = first_invalid_utf8(text)) {
    const auto line = 1 + std::count(text.begin(), text.begin() + *bad, '\n');
    char byte[8];
    std::snprintf(byte, sizeof byte, "0x%02X", static_cast<unsigned char>(text[*bad]));
    loaded.diagnostics.push_back(
        {file, static_cast<int>(line),
         std::string("not UTF-8 text (byte ") + byte + "); save the procedure as UTF-8"});
    return loaded;
  }
  for (const auto& [name, value] : overrides)
    if (first_invalid_utf8(name) || first_invalid_utf8(value)) {
      loaded.diagnostics.push_back(
          {file, 0,
           "--set " + shown_text(name, 40) + ": not UTF-8 text; give names and values as UTF-8"});
      return loaded;
    }
  yamlcfg::ParseFailure failure;
  auto parsed = yamlcfg::parse(text, file, &failure);
  if (!parsed) {
    loaded.diagnostics.push_back({file, failure.line, failure.what});
    return loaded;
  }
  try {
    // Node access can still throw (a map used as a list and the like): report it at its mark.
    loader_detail::Parser parser(file, loaded.diagnostics, max_steps);
    parser.parse(*parsed, overrides, loaded.procedure);
  } catch (const YAML::Exception& e) {
    loaded.diagnostics.push_back(
        {file, e.mark.line >= 0 ? e.mark.line + 1 : 0, "not valid YAML: " + e.msg});
  }
  // A repeat reports the same mistake once per iteration: keep the first.
  keep_first_of_each(loaded.diagnostics);
  return loaded;
}

Result<Procedure> load_procedure(const std::string& path, const Overrides& overrides,
                                 std::size_t max_steps) {
  auto text = read_text_file(path, file_kind::procedure);
  if (!text) return text.error();
  auto loaded = parse_procedure(*text, path, overrides, max_steps);
  if (!loaded.ok()) return Error(Errc::invalid_argument, to_string(loaded.diagnostics));
  return std::move(loaded.procedure);
}

Validation validate_text(std::string_view text, const std::string& file, const Overrides& overrides,
                         const RigLimits& limits) {
  Validation out;
  auto loaded = parse_procedure(text, file, overrides, limits.max_steps);
  out.diagnostics = std::move(loaded.diagnostics);
  // Steps with mistakes are kept with what could be read, so the rig checks still run.
  auto more = validate(loaded.procedure, limits);
  for (auto& d : more)
    out.diagnostics.push_back(std::move(d));
  keep_first_of_each(out.diagnostics);
  std::stable_sort(out.diagnostics.begin(), out.diagnostics.end(),
                   [](const Diagnostic& a, const Diagnostic& b) { return a.line < b.line; });
  out.procedure = std::move(loaded.procedure);
  return out;
}

Validation validate_file(const std::string& path, const Overrides& overrides,
                         const RigLimits& limits) {
  auto text = read_text_file(path, file_kind::procedure);
  if (!text) {
    Validation out;
    out.diagnostics.push_back({path, 0, text.error().message()});
    return out;
  }
  return validate_text(*text, path, overrides, limits);
}

}  // namespace rig::procedure
