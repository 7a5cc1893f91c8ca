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

/// A step's keys as the parser reads them: those written on the step and those its kind's
/// `defaults:` (or its station) add. The entries refer to the document's nodes: nothing is
/// assigned into a new YAML node, because yaml-cpp then merges the whole document's node set
/// into the new node's, which made every step cost as much as the whole file (validation grew
/// with the square of the steps). Nor is one YAML::Node ever assigned to another here: `a = b`
/// turns the node that `a` refers to into a reference to `b`, which writes into the document
/// (the next iteration of a repeat would read it changed); `a.reset(b)` only makes `a` refer to
/// `b`'s node. So Body and its entries are never assigned member by member.
struct Body {
  struct Entry {
    std::string key;
    YAML::Node key_node, value;
    Entry(std::string k, YAML::Node kn, YAML::Node v)
        : key(std::move(k)), key_node(std::move(kn)), value(std::move(v)) {}
    Entry(const Entry&) = default;
    Entry& operator=(const Entry&) = delete;
  };
  std::vector<Entry> entries;
  /// Where errors about the whole map point; a node without a mark: the step's line.
  YAML::Node where;

  Body() = default;
  Body(const Body&) = default;
  Body& operator=(Body other) {
    entries = std::move(other.entries);  // takes the buffer: no entry is assigned
    where.reset(other.where);
    return *this;
  }

  static Body of(const YAML::Node& map) {
    Body b;
    b.where.reset(map);
    for (auto it = map.begin(); it != map.end(); ++it)
      b.entries.push_back({it->first.Scalar(), it->first, it->second});
    return b;
  }
  /// The value of `key`, or a node that is not defined.
  YAML::Node operator[](std::string_view key) const {
    for (const auto& e : entries)
      if (e.key == key) return e.value;
    static const YAML::Node kUndefined(YAML::NodeType::Undefined);
    return kUndefined;  // one shared node, only ever tested: never assign into it
  }
  bool has(std::string_view key) const {
    return std::any_of(entries.begin(), entries.end(),
                       [&](const Entry& e) { return e.key == key; });
  }
  /// Adds `key` or replaces its value.
  void set(const std::string& key, const YAML::Node& value) {
    for (auto& e : entries)
      if (e.key == key) {
        e.value.reset(value);
        return;
      }
    entries.push_back({key, YAML::Node(key), value});
  }
};

/// Parses YAML text and turns it into the procedure, collecting diagnostics.
class Parser {
 public:
  Parser(std::string file, std::vector<Diagnostic>& diagnostics, std::size_t max_steps)
      : file_(std::move(file)), diagnostics_(diagnostics), max_steps_(max_steps) {}

  void parse(const YAML::Node& root, const Overrides& overrides, Procedure& out);

 private:
  using Scope = std::map<std::string, YAML::Node>;

  // Nodes made by the loader (a station's steps, defaults merged into a step) have no mark:
  // they belong to the step being read.
  int line_of(const YAML::Node& node) const {
    const auto mark = node.Mark();
    return mark.line >= 0 ? mark.line + 1 : current_line_;
  }
  int line_of(const Body& body) const { return line_of(body.where); }
  void error(const YAML::Node& at, std::string message) {
    diagnostics_.push_back({file_, line_of(at), std::move(message)});
  }
  void error(const Body& at, std::string message) {
    diagnostics_.push_back({file_, line_of(at), std::move(message)});
  }
  void error(int line, std::string message) {
    diagnostics_.push_back({file_, line, std::move(message)});
  }

  bool check_map(const YAML::Node& node, const std::string& what) {
    if (node.IsMap()) return true;
    error(node, what + ": expected a map of keys (key: value), got " + describe(node));
    return false;
  }
  static std::string describe(const YAML::Node& node) {
    if (!node.IsDefined() || node.IsNull()) return "nothing";
    if (node.IsSequence()) return "a list";
    if (node.IsMap()) return "a map";
    return shown_text(node.Scalar(), 64);
  }
  void check_keys(const YAML::Node& map, const std::string& what,
                  std::initializer_list<std::string_view> allowed) {
    for (auto it = map.begin(); it != map.end(); ++it)
      check_key(it->first, it->first.Scalar(), what, allowed);
  }
  void check_keys(const Body& body, const std::string& what,
                  std::initializer_list<std::string_view> allowed) {
    for (const auto& e : body.entries)
      check_key(e.key_node, e.key, what, allowed);
  }
  void check_key(const YAML::Node& at, const std::string& key, const std::string& what,
                 std::initializer_list<std::string_view> allowed) {
    if (std::find(allowed.begin(), allowed.end(), key) != allowed.end()) return;
    error(at, what + ": unknown key " + shown_text(key, 64) +
                  "; allowed keys: " + capped_list(allowed, 20));
  }

  /// Resolves `${name}`: a whole-value reference takes the value (number, list, ...), one
  /// inside text is replaced by the value's text.
  std::optional<YAML::Node> resolve(const YAML::Node& node, const std::string& what) {
    if (!node.IsScalar()) return node;
    const std::string& text = node.Scalar();
    if (text.find("${") == std::string::npos) return node;
    std::string out;
    std::size_t pos = 0;
    while (pos < text.size()) {
      const auto start = text.find("${", pos);
      if (start == std::string::npos) {
        out += text.substr(pos);
        break;
      }
      const auto end = text.find('}', start);
      if (end == std::string::npos) {
        error(node, what + ": " + shown_text(text, 64) + " has '${' without a closing '}'");
        return std::nullopt;
      }
      out += text.substr(pos, start - pos);
      const std::string name = text.substr(start + 2, end - start - 2);
      // A parameter whose value was refused is reported once, at its declaration.
      if (unusable_.count(name)) return std::nullopt;
      const auto found = scope_.find(name);
      if (found == scope_.end()) {
        NameList loops;
        for (const auto& [k, v] : scope_)
          if (!declared_.count(k)) loops.add(k);
        error(node, what + ": undefined parameter '${" + name + "}'; define it under " +
                        "'parameters:' (parameters: " + capped_list(declared_) +
                        (loops.count() ? "; repeat variables here: " + loops.text() : "") + ")");
        return std::nullopt;
      }
      if (start == 0 && end + 1 == text.size()) return found->second;
      if (!found->second.IsScalar()) {
        error(node, what + ": '${" + name + "}' is a list and cannot be used inside text");
        return std::nullopt;
      }
      out += found->second.Scalar();
      pos = end + 1;
    }
    return YAML::Node(out);
  }

  /// "name" when the node is exactly "${name}" of a declared parameter, else "".
  std::string whole_reference(const YAML::Node& node) const {
    if (!node.IsDefined() || !node.IsScalar()) return "";
    const std::string& t = node.Scalar();
    if (t.size() < 4 || t.rfind("${", 0) != 0 || t.back() != '}') return "";
    const std::string name = t.substr(2, t.size() - 3);
    return declared_.count(name) ? name : "";
  }

  std::optional<double> as_number(const YAML::Node& raw, const std::string& what) {
    auto node = resolve(raw, what);
    if (!node) return std::nullopt;
    double value = 0;
    if (decode_number(*node, value) && std::isfinite(value)) return value;
    error(raw, what + ": expected a number, got " + describe(*node));
    return std::nullopt;
  }
  std::optional<bool> as_bool(const YAML::Node& raw, const std::string& what) {
    auto node = resolve(raw, what);
    if (!node) return std::nullopt;
    bool value = false;
    if (node->IsScalar() && YAML::convert<bool>::decode(*node, value)) return value;
    error(raw, what + ": expected true or false, got " + describe(*node));
    return std::nullopt;
  }
  std::optional<std::string> as_string(const YAML::Node& raw, const std::string& what) {
    auto node = resolve(raw, what);
    if (!node) return std::nullopt;
    if (node->IsScalar() && !node->Scalar().empty()) return node->Scalar();
    error(raw, what + ": expected text, got " + describe(*node));
    return std::nullopt;
  }
  std::optional<YAML::Node> as_list(const YAML::Node& raw, const std::string& what) {
    auto node = resolve(raw, what);
    if (!node) return std::nullopt;
    if (node->IsSequence()) return node;
    error(raw, what + ": expected a list [a, b, ...], got " + describe(*node));
    return std::nullopt;
  }
  std::optional<std::vector<std::string>> as_string_list(const YAML::Node& raw,
                                                         const std::string& what) {
    auto list = as_list(raw, what);
    if (!list) return std::nullopt;
    std::vector<std::string> out;
    for (const auto& item : *list) {
      // Items of a list from a parameter have no mark of their own: report at the key.
      auto s = as_string(item.Mark().line >= 0 ? item : raw, what);
      if (!s) return std::nullopt;
      out.push_back(*s);
    }
    return out;
  }

  /// Required (or optional) key of a map (a YAML map or a step's Body).
  template <class Map>
  YAML::Node need(const Map& map, const std::string& key, const std::string& what) {
    auto node = map[key];
    if (!node.IsDefined() || node.IsNull()) {
      error(map, what + ": missing required key '" + key + "'");
      return YAML::Node(YAML::NodeType::Undefined);
    }
    return node;
  }
  /// The value of `key` when it is there and not null, else an undefined node (one shared
  /// node: only ask it IsDefined(); it is never written to).
  template <class Map>
  static YAML::Node optional(const Map& map, const std::string& key) {
    auto node = map[key];
    if (node.IsDefined() && !node.IsNull()) return node;
    static const YAML::Node kUndefined(YAML::NodeType::Undefined);
    return kUndefined;
  }
  template <class Map>
  std::optional<double> need_number(const Map& map, const std::string& key,
                                    const std::string& what) {
    auto node = need(map, key, what);
    if (!node.IsDefined()) return std::nullopt;
    return as_number(node, what + ": " + key);
  }
  template <class Map>
  std::optional<double> opt_number(const Map& map, const std::string& key,
                                   const std::string& what) {
    auto node = optional(map, key);
    if (!node.IsDefined()) return std::nullopt;
    return as_number(node, what + ": " + key);
  }
  template <class Map>
  std::optional<std::string> need_string(const Map& map, const std::string& key,
                                         const std::string& what) {
    auto node = need(map, key, what);
    if (!node.IsDefined()) return std::nullopt;
    return as_string(node, what + ": " + key);
  }
  template <class Map>
  std::optional<Seconds> opt_seconds(const Map& map, const std::string& key,
                                     const std::string& what) {
    auto v = opt_number(map, key, what);
    if (!v) return std::nullopt;
    if (*v <= 0) {
      error(map[key],
            what + ": " + key + " must be above 0 s, got " + number_text::significant(*v, 12));
      return std::nullopt;
    }
    return Seconds(*v);
  }

  // Like opt_seconds, and 0 turns the check it sets off.
  template <class Map>
  std::optional<Seconds> opt_seconds_or_off(const Map& map, const std::string& key,
                                            const std::string& what) {
    auto v = opt_number(map, key, what);
    if (!v) return std::nullopt;
    if (*v < 0) {
      error(map[key], what + ": " + key + " must be 0 s (off) or more, got " +
                          number_text::significant(*v, 12));
      return std::nullopt;
    }
    return Seconds(*v);
  }

  // A capture's length: `duration_s`, or `until_sigma_deg` with `max_s` (and `min_s`).
  void parse_capture_length(const Body& body, const std::string& w, CaptureOptions& o) {
    const bool fixed = optional(body, "duration_s").IsDefined();
    const bool until = optional(body, "until_sigma_deg").IsDefined();
    if (fixed && until) {
      error(body["until_sigma_deg"],
            w + ": give duration_s (a fixed length) or until_sigma_deg with max_s (until the "
                "mean is that precise), not both");
      return;
    }
    if (!until) {
      for (const char* key : {"max_s", "min_s"})
        if (optional(body, key).IsDefined())
          error(body[key], w + ": " + key + " applies only with until_sigma_deg (give " +
                               "until_sigma_deg: S, max_s: T, min_s: M, or duration_s alone)");
      if (!fixed) {
        error(body, w + ": missing required key 'duration_s' (or until_sigma_deg with max_s)");
        return;
      }
      if (auto t = opt_seconds(body, "duration_s", w)) o.duration = *t;
      return;
    }
    if (auto v = opt_number(body, "until_sigma_deg", w)) {
      if (auto fine = check_until_sigma_deg(*v); !fine)
        error(body["until_sigma_deg"], w + ": " + fine.error().message());
      else
        o.until_sigma_deg = *v;
    }
    if (!optional(body, "max_s").IsDefined()) {
      error(body, w + ": until_sigma_deg needs max_s, the longest the capture may take (it " +
                      "fails then with the sigma it reached)");
      return;
    }
    auto max = opt_seconds(body, "max_s", w);
    if (max) o.duration = *max;
    if (auto m = optional(body, "min_s"); m.IsDefined()) {
      auto min = opt_seconds_or_off(body, "min_s", w);
      if (auto fine = min && max ? check_capture_min_max(*min, *max) : ok(); !fine)
        error(m, w + ": " + fine.error().message());
      else if (min)
        o.min_duration = *min;
    } else {
      o.min_duration = std::min(kDefaultMinCapture, o.duration);
    }
  }

  // A capture at a constant rate: its window is whole revolutions, so it takes no length.
  void parse_rotation(const Body& body, const YAML::Node& node, const std::string& w,
                      CaptureOptions& o) {
    for (const char* key : {"duration_s", "until_sigma_deg", "max_s", "min_s"})
      if (optional(body, key).IsDefined())
        error(body[key], w + ": " + key + " does not apply with rotate (the capture lasts its " +
                             "revolutions: revolutions * 360 / |rate_dps| s)");
    const std::string what = w + ": rotate";
    if (!check_map(node, what)) return;
    check_keys(node, what, {"axis", "rate_dps", "revolutions", "accel_dps2", "settle_s"});
    CaptureRotation r;
    bool good = true;
    if (auto a = need_string(node, "axis", what)) {
      if (auto axis = table::axis_from_name(*a))
        r.axis = *axis;
      else {
        error(node["axis"], what + ": axis " + shown_text(*a, 64) +
                                " is not a table axis (inner, middle or outer)");
        good = false;
      }
    } else {
      good = false;
    }
    if (auto v = need_number(node, "rate_dps", what)) {
      if (*v == 0) {
        error(node["rate_dps"], what + ": rate_dps must not be 0 (signed deg/s: + or - turns)");
        good = false;
      }
      r.rate_dps = *v;
    } else {
      good = false;
    }
    if (auto v = need_number(node, "revolutions", what)) {
      if (*v < 1 || *v > 1000 || *v != std::floor(*v)) {
        error(node["revolutions"], what + ": revolutions must be a whole number from 1 to " +
                                       "1000 (whole revolutions cancel the Earth rate and " +
                                       "gravity across the axis), got " +
                                       number_text::significant(*v, 12));
        good = false;
      } else {
        r.revolutions = int(*v);
      }
    } else {
      good = false;
    }
    if (auto v = opt_number(node, "accel_dps2", what)) {
      if (*v <= 0) {
        error(node["accel_dps2"], what + ": accel_dps2 must be above 0");
        good = false;
      }
      r.accel_dps2 = *v;
    }
    if (auto t = opt_seconds_or_off(node, "settle_s", what)) r.settle = *t;
    if (!good) return;
    o.rotate = r;
    o.duration = r.window();
  }

  /// A map of numbers (a pose's roll, pitch, heading; a table's axes), or nothing when a value
  /// is not a number (said).
  std::optional<table::TargetValues> target_values(const YAML::Node& target,
                                                   const std::string& what) {
    if (!check_map(target, what)) return std::nullopt;
    table::TargetValues values;
    bool readable = true;
    for (const auto& kv : target) {
      const std::string key = kv.first.IsScalar() ? kv.first.Scalar() : std::string("?");
      auto v = as_number(kv.second, what + ": " + key);
      if (!v) readable = false;
      values.emplace_back(key, v.value_or(0));
    }
    if (!readable) return std::nullopt;
    return values;
  }
  /// A housing pose {roll, pitch, heading} (the table's one rule for them, table::pose_from).
  std::optional<math::Euler> read_pose(const YAML::Node& target, const std::string& what) {
    auto values = target_values(target, what);
    if (!values) return std::nullopt;
    auto e = table::pose_from(*values);
    if (!e) {
      error(target, what + ": " + e.error().message());
      return std::nullopt;
    }
    return *e;
  }

  void parse_parameters(const YAML::Node& node, const Overrides& overrides, Procedure& out);
  std::uint64_t count_steps(const YAML::Node& steps) const;
  std::vector<Step> parse_steps(const YAML::Node& node, const std::string& where,
                                std::uint64_t expected);
  void parse_step(const YAML::Node& node, const std::string& where, std::vector<Step>& out);
  std::optional<StepAction> parse_action(const std::string& kind, const Body& body,
                                         std::string& label);
  void parse_repeat(const YAML::Node& body, const std::string& where, std::vector<Step>& out);
  void parse_defaults(const YAML::Node& node);
  void parse_repeat_records(const YAML::Node& over, const YAML::Node& steps,
                            const std::string& where, std::vector<Step>& out);
  Body with_defaults(const std::string& kind, Body body) const;
  void parse_station(const YAML::Node& body, const YAML::Node& item, const std::string& where,
                     std::optional<bool> stop, std::vector<Step>& out);
  void add_step(std::string kind, const YAML::Node& body, const YAML::Node& item,
                std::optional<std::string> name, std::optional<bool> stop, std::vector<Step>& out);
  void add_step(const std::string& kind, Body body, const YAML::Node& item,
                std::optional<std::string> name, std::optional<bool> stop, std::vector<Step>& out);

  std::string file_;
  std::vector<Diagnostic>& diagnostics_;
  std::size_t max_steps_;
  std::size_t added_ = 0;  ///< steps expanded so far (a guard beside count_steps)
  Scope scope_;
  std::set<std::string> declared_;  ///< parameter names
  std::set<std::string> unusable_;  ///< parameters whose value was refused (reported already)
  std::map<std::string, YAML::Node> defaults_;  ///< step kind -> its `defaults:` map
  int current_line_ = 0;                        ///< of the step being read
};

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

std::string pose_text(const math::Euler& e) {
  return "roll " + number_text::significant(e.roll_deg, 12) + " pitch " +
         number_text::significant(e.pitch_deg, 12) + " heading " +
         number_text::significant(e.heading_deg, 12);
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

void Parser::parse_station(const YAML::Node& body, const YAML::Node& item, const std::string& where,
                           std::optional<bool> stop, std::vector<Step>& out) {
  const std::string w = "station";
  if (!check_map(body, w)) return;
  check_keys(
      body, w,
      {"name", "pose", "axes", "move", "wait_ins", "settle", "capture", "fixture", "prompt"});
  auto name = need_string(body, "name", w);
  if (!name) return;
  const std::string at = w + " " + *name;
  const YAML::Node fixture = optional(body, "fixture");
  if (fixture.IsDefined()) {
    for (const char* key : {"axes", "move"})
      if (body[key].IsDefined())
        error(body[key], at + ": '" + std::string(key) +
                             "' is the table's: a station on a fixture is not moved, the "
                             "operator puts it in its pose (give pose: and prompt:)");
    if (!body["pose"].IsDefined() || !body["prompt"].IsDefined()) {
      error(body, at + ": a station on a fixture needs pose: {roll, pitch, heading} (its pose on "
                       "the fixture) and prompt: \"what to do\"");
      return;
    }
  } else if (body["prompt"].IsDefined()) {
    error(body["prompt"], at + ": prompt: belongs to a station on a fixture (give fixture: NAME); "
                               "on the table, put a prompt step before the station");
  }
  auto overrides = [&](const char* kind, std::initializer_list<std::string_view> forbidden) {
    const YAML::Node o = optional(body, kind);  // const: a look-up adds no key
    if (!o.IsDefined()) return YAML::Node(YAML::NodeType::Map);
    if (!check_map(o, at + ": " + kind)) return YAML::Node(YAML::NodeType::Map);
    for (auto key : forbidden)
      if (o[std::string(key)].IsDefined())
        error(o[std::string(key)], at + ": " + kind + ": '" + std::string(key) +
                                       "' is the station's own (give it on the station)");
    return o;
  };
  const YAML::Node pose = optional(body, "pose"), axes = optional(body, "axes");
  if (pose.IsDefined() && axes.IsDefined()) {
    error(body, at + ": give one of 'pose: {roll, pitch, heading}' and 'axes: {inner, middle, "
                     "outer}' (or neither, to capture where the table is)");
    return;
  }
  // The station's steps: their keys refer to the document's nodes (a Body, never a YAML node
  // assigned into: see Body); errors about a whole step point at the station's line.
  auto step_body = [](const YAML::Node& map) {
    Body b = Body::of(map);
    b.where.reset();
    return b;
  };
  const std::string suffix = " (station " + *name + ")";
  const std::size_t first = out.size();
  if (fixture.IsDefined()) {
    // The prompt, checked against the INS's attitude (PromptStep::fixture); `prompt:` is its
    // text or its map (text, picture, timeout_s, expected_s, tolerance_deg, max_prompts).
    const YAML::Node given = body["prompt"];
    Body prompt;
    if (given.IsMap()) {
      prompt = step_body(overrides("prompt", {"fixture", "pose"}));
    } else {
      prompt.set("text", given);
    }
    prompt.set("fixture", fixture);
    prompt.set("pose", pose);
    add_step("prompt", std::move(prompt), item, std::nullopt, stop, out);
  } else if (pose.IsDefined() || axes.IsDefined()) {
    Body move = step_body(overrides("move", {"pose", "axes"}));
    move.set(pose.IsDefined() ? "pose" : "axes", pose.IsDefined() ? pose : axes);
    add_step("move", std::move(move), item, std::nullopt, stop, out);
  }
  Body wait = step_body(overrides("wait_ins", {}));
  const auto& defaults = defaults_;  // const: a look-up must not add the key to the document
  const auto wait_defaults = defaults.find("wait_ins");
  if (!wait.has("until") &&
      !(wait_defaults != defaults.end() && wait_defaults->second["until"].IsDefined()))
    wait.set("until", YAML::Node("aligned"));
  add_step("wait_ins", std::move(wait), item, std::nullopt, stop, out);
  add_step("settle", step_body(overrides("settle", {})), item, std::nullopt, stop, out);
  // The fixture's check waits for the INS, and for it to hold still, as the station does.
  if (fixture.IsDefined() && out.size() == first + 3)
    if (auto* p = std::get_if<PromptStep>(&out[first].action); p && p->fixture) {
      if (const auto* wait = std::get_if<WaitInsStep>(&out[first + 1].action))
        p->fixture->until = wait->until, p->fixture->wait_timeout = wait->timeout;
      if (const auto* settle = std::get_if<SettleStep>(&out[first + 2].action))
        p->fixture->settle = settle->options;
    }
  for (std::size_t i = first; i < out.size(); ++i)
    out[i].name += suffix;
  Body capture = step_body(overrides("capture", {"name"}));
  capture.set("name", body["name"]);
  add_step("capture", std::move(capture), item, std::nullopt, stop, out);
  (void)where;
}

void Parser::parse_repeat(const YAML::Node& body, const std::string& where,
                          std::vector<Step>& out) {
  if (!check_map(body, "repeat")) return;
  check_keys(body, "repeat", {"over", "steps"});
  auto over = need(body, "over", "repeat");
  auto steps = need(body, "steps", "repeat");
  if (!over.IsDefined() || !steps.IsDefined()) return;
  if (!steps.IsSequence()) {
    error(steps, "repeat: steps: expected a list of steps, got " + describe(steps));
    return;
  }
  if (over.IsSequence()) {
    parse_repeat_records(over, steps, where, out);
    return;
  }
  if (!check_map(over, "repeat: over")) return;
  if (over.size() != 1) {
    error(over, "repeat: over takes exactly one variable, e.g. over: {heading: [0, 90, 180]}");
    return;
  }
  const std::string var = over.begin()->first.Scalar();
  auto values = as_list(over.begin()->second, "repeat: over: " + var);
  if (!values) return;
  if (values->size() == 0) {
    error(over, "repeat: over: " + var + " has no values");
    return;
  }
  // (yaml-cpp's Node assignment rebinds the node it refers to: erase and emplace instead.)
  std::optional<YAML::Node> saved;
  if (auto found = scope_.find(var); found != scope_.end()) saved = found->second;
  for (const auto& value : *values) {
    if (!value.IsScalar()) {
      error(over, "repeat: over: " + var + ": every value must be a single value");
      break;
    }
    scope_.erase(var);
    scope_.emplace(var, YAML::Node(value));
    for (const auto& item : steps)
      parse_step(item, where + ": repeat " + var + "=" + value.Scalar(), out);
  }
  scope_.erase(var);
  if (saved) scope_.emplace(var, *saved);
}

void Parser::parse_repeat_records(const YAML::Node& over, const YAML::Node& steps,
                                  const std::string& where, std::vector<Step>& out) {
  if (over.size() == 0) {
    error(over, "repeat: over has no records");
    return;
  }
  for (const auto& record : over) {
    if (!record.IsMap() || record.size() == 0) {
      error(record.Mark().line >= 0 ? record : over,
            "repeat: over: each record is a map of variables, e.g. over: [{name: h0, heading: "
            "0}, {name: h180, heading: 180}]");
      return;
    }
    std::map<std::string, std::optional<YAML::Node>> saved;
    std::string text;
    bool fine = true;
    for (auto it = record.begin(); it != record.end(); ++it) {
      const std::string var = it->first.Scalar();
      if (!it->second.IsScalar()) {
        error(it->second, "repeat: over: " + var + ": every value must be a single value");
        fine = false;
        break;
      }
      if (!saved.count(var)) {
        const auto found = scope_.find(var);
        saved[var] = found == scope_.end() ? std::nullopt : std::optional(found->second);
      }
      scope_.erase(var);
      scope_.emplace(var, YAML::Node(it->second));
      text += (text.empty() ? "" : ", ") + var + "=" + it->second.Scalar();
    }
    if (fine)
      for (const auto& item : steps)
        parse_step(item, where + ": repeat " + text, out);
    for (auto& [var, value] : saved) {
      scope_.erase(var);
      if (value) scope_.emplace(var, *value);
    }
    if (!fine) return;
  }
}

std::optional<InsCondition> ins_condition(const std::string& text) {
  if (text == "booted") return InsCondition::booted;
  if (text == "operational") return InsCondition::operational;
  if (text == "aligned") return InsCondition::aligned;
  return std::nullopt;
}

std::optional<Method> method_named(const std::string& text) {
  for (auto m : {Method::rate_table, Method::level_reversal, Method::standing_reversal,
                 Method::roll_reversal})
    if (to_string(m) == text) return m;
  return std::nullopt;
}

std::optional<StepAction> Parser::parse_action(const std::string& kind, const Body& body,
                                               std::string& label) {
  const std::string& w = kind;
  label = kind;

  if (kind == kStepKindOf<PowerStep>) {
    check_keys(body, w, {"on"});
    PowerStep s;
    if (auto n = need(body, "on", w); n.IsDefined())
      if (auto v = as_bool(n, w + ": on")) s.on = *v;
    label = s.on ? "power on" : "power off";
    return s;
  }
  if (kind == kStepKindOf<DrivesStep>) {
    check_keys(body, w, {"on"});
    DrivesStep s;
    if (auto n = need(body, "on", w); n.IsDefined())
      if (auto v = as_bool(n, w + ": on")) s.on = *v;
    label = s.on ? "drives on" : "drives off";
    return s;
  }
  if (kind == kStepKindOf<WaitInsStep>) {
    check_keys(body, w, {"until", "timeout_s"});
    WaitInsStep s;
    if (auto u = need_string(body, "until", w)) {
      if (auto c = ins_condition(*u)) {
        s.until = *c;
        label = "wait_ins " + *u;
      } else {
        error(body["until"],
              w + ": until " + shown_text(*u, 64) + " is not one of booted, operational, aligned");
      }
    }
    if (auto t = opt_seconds(body, "timeout_s", w)) s.timeout = *t;
    return s;
  }
  if (kind == kStepKindOf<MoveStep>) {
    check_keys(body, w, {"pose", "axes", "speed_dps", "accel_dps2", "timeout_s"});
    MoveStep s;
    const auto pose = optional(body, "pose");
    const auto axes = optional(body, "axes");
    if (pose.IsDefined() == axes.IsDefined()) {
      error(body, w + ": give exactly one of 'pose: {roll, pitch, heading}' and "
                      "'axes: {inner, middle, outer}'");
    } else {
      // The numbers as YAML gives them, then the table's one rule for targets.
      const bool is_pose = pose.IsDefined();
      const YAML::Node& target = is_pose ? pose : axes;
      const std::string what = w + (is_pose ? ": pose" : ": axes");
      if (is_pose) {
        if (auto e = read_pose(target, what)) s.pose = *e, label = "move pose " + pose_text(*e);
      } else if (auto values = target_values(target, what)) {
        if (auto a = table::axes_from(*values); !a) {
          error(target, what + ": " + a.error().message());
        } else {
          s.axes = *a;
          label = "move axes inner " + number_text::significant(a->inner_deg, 12) + " middle " +
                  number_text::significant(a->middle_deg, 12) + " outer " +
                  number_text::significant(a->outer_deg, 12);
        }
      }
    }
    s.options.speed_dps = opt_number(body, "speed_dps", w);
    s.options.accel_dps2 = opt_number(body, "accel_dps2", w);
    s.speed_parameter = whole_reference(optional(body, "speed_dps"));
    s.accel_parameter = whole_reference(optional(body, "accel_dps2"));
    if (auto t = opt_seconds(body, "timeout_s", w)) s.options.timeout = *t;
    return s;
  }
  if (kind == kStepKindOf<SettleStep>) {
    check_keys(body, w, {"spread_deg", "window_s", "timeout_s", "stale_after_s", "frozen_after_s"});
    SettleStep s;
    if (auto v = opt_number(body, "spread_deg", w)) s.options.spread_deg = *v;
    if (auto t = opt_seconds(body, "window_s", w)) s.options.window = *t;
    if (auto t = opt_seconds(body, "timeout_s", w)) s.options.timeout = *t;
    if (auto t = opt_seconds(body, "stale_after_s", w)) s.options.stale_after = *t;
    if (auto t = opt_seconds_or_off(body, "frozen_after_s", w)) s.options.frozen_after = *t;
    return s;
  }
  if (kind == kStepKindOf<CaptureStep>) {
    check_keys(
        body, w,
        {"name", "duration_s", "until_sigma_deg", "max_s", "min_s", "max_lost_fraction",
         "max_spread_deg", "stale_after_s", "frozen_after_s", "require_aligned", "imu", "rotate"});
    CaptureStep s;
    if (auto n = need_string(body, "name", w)) {
      s.options.name = *n;
      if (auto named = check_capture_name(*n); !named)
        error(body["name"], w + ": " + named.error().message());
    }
    if (auto r = optional(body, "rotate"); r.IsDefined())
      parse_rotation(body, r, w, s.options);
    else
      parse_capture_length(body, w, s.options);
    if (auto v = opt_number(body, "max_lost_fraction", w)) s.options.max_lost_fraction = *v;
    if (auto v = opt_number(body, "max_spread_deg", w)) s.max_spread_deg = *v;
    if (auto t = opt_seconds(body, "stale_after_s", w)) s.options.stale_after = *t;
    if (auto t = opt_seconds_or_off(body, "frozen_after_s", w)) s.options.frozen_after = *t;
    if (auto b = optional(body, "require_aligned"); b.IsDefined())
      if (auto v = as_bool(b, w + ": require_aligned")) s.options.require_aligned = *v;
    if (auto b = optional(body, "imu"); b.IsDefined())
      if (auto v = as_bool(b, w + ": imu")) s.options.imu = *v;
    if (s.options.rotate && !s.options.imu)
      error(body["rotate"], w + ": rotate averages the raw IMU stream: give the capture imu: true");
    label = "capture " + s.options.name;
    return s;
  }
  if (kind == kStepKindOf<ComputeStep>) {
    check_keys(body, w, {"method", "name", "capture", "before", "after", "x_up"});
    ComputeStep s;
    if (auto n = need_string(body, "name", w)) s.name = *n;
    if (auto m = need_string(body, "method", w)) {
      if (auto parsed = method_named(*m)) {
        s.method = *parsed;
        if (s.method == Method::rate_table) {
          if (auto c = need_string(body, "capture", w + " " + *m)) s.capture = *c;
          for (const char* k : {"before", "after", "x_up"})
            if (optional(body, k).IsDefined())
              error(body[k], w + ": '" + k + "' does not apply to rate-table (it takes 'capture')");
        } else {
          if (auto c = need_string(body, "before", w + " " + *m)) s.before = *c;
          if (auto c = need_string(body, "after", w + " " + *m)) s.after = *c;
          if (optional(body, "capture").IsDefined())
            error(body["capture"],
                  w + ": 'capture' does not apply to " + *m + " (it takes 'before' and 'after')");
          if (auto x = optional(body, "x_up"); x.IsDefined()) {
            if (s.method != Method::standing_reversal)
              error(x, w + ": 'x_up' applies to standing-reversal only");
            else if (auto v = as_bool(x, w + ": x_up"))
              s.x_up = *v;
          }
        }
      } else {
        error(body["method"], w + ": unknown method " + shown_text(*m, 64) +
                                  "; methods: rate-table, level-reversal, standing-reversal, "
                                  "roll-reversal");
      }
    }
    label = "compute " + s.name;
    return s;
  }
  if (kind == kStepKindOf<EstimateStep>) {
    check_keys(body, w, {"name", "captures", "model", "tolerance", "max_residual_sigma"});
    EstimateStep s;
    if (auto n = need_string(body, "name", w)) s.name = *n;
    if (auto c = need(body, "captures", w); c.IsDefined())
      if (auto list = as_string_list(c, w + ": captures")) s.captures = *list;
    if (auto m = optional(body, "model"); m.IsDefined()) {
      if (auto text = as_string(m, w + ": model")) {
        if (*text == to_string(EstimateModel::imu_multiposition))
          s.model = EstimateModel::imu_multiposition;
        else if (*text == to_string(EstimateModel::gyro_rate_transfer))
          s.model = EstimateModel::gyro_rate_transfer;
        else if (*text != to_string(EstimateModel::misalignment))
          error(m, w + ": unknown model '" + *text +
                       "'; models: misalignment (the default), imu-multiposition, "
                       "gyro-rate-transfer");
      }
    }
    const bool imu = is_imu_model(s.model);
    const std::string groups = capped_list(kImuToleranceGroups, 20);
    if (auto t = optional(body, "tolerance"); t.IsDefined()) {
      if (!imu) {
        error(t, w + ": 'tolerance' applies to the models imu-multiposition and "
                     "gyro-rate-transfer only");
      } else if (!t.IsMap()) {
        error(t, w + ": tolerance must be a map of group: limit (" + groups + ")");
      } else {
        for (auto it = t.begin(); it != t.end(); ++it) {
          const auto key = it->first.Scalar();
          if (std::find(kImuToleranceGroups.begin(), kImuToleranceGroups.end(), key) ==
              kImuToleranceGroups.end()) {
            error(it->first, w + ": tolerance: unknown group '" + key + "'; groups: " + groups);
            continue;
          }
          if (auto v = as_number(it->second, w + ": tolerance " + key)) {
            if (!(*v > 0))
              error(it->second, w + ": tolerance " + key + " must be above 0");
            else
              s.tolerance[key] = *v;
          }
        }
      }
    }
    if (auto r = optional(body, "max_residual_sigma"); r.IsDefined()) {
      if (!imu)
        error(r, w + ": 'max_residual_sigma' applies to the models imu-multiposition and "
                     "gyro-rate-transfer only");
      else if (auto v = as_number(r, w + ": max_residual_sigma"); v && !(*v > 0))
        error(r, w + ": max_residual_sigma must be above 0");
      else if (v)
        s.max_residual_sigma = *v;
    }
    label = "estimate " + s.name;
    return s;
  }
  if (kind == kStepKindOf<UploadStep>) {
    check_keys(
        body, w,
        {"from", "disable", "sensors", "set", "blocks", "off_s", "boot_timeout_s", "limit_deg"});
    UploadStep s;
    if (auto d = optional(body, "disable"); d.IsDefined())
      if (auto v = as_bool(d, w + ": disable")) s.disable = *v;
    if (auto d = optional(body, "sensors"); d.IsDefined()) {
      if (!s.disable)
        error(d,
              w + ": 'sensors' applies with disable: true (the sensor calibrations neutral too)");
      else if (auto v = as_bool(d, w + ": sensors"))
        s.disable_sensors = *v;
    }
    // Blocks written as given, {gyro: {values: [..], enabled: true}, ...}: what ins.restore
    // writes back (the wire integers a session recorded).
    if (auto b = optional(body, "blocks"); b.IsDefined() && check_map(b, w + ": blocks")) {
      if (s.disable) error(b, w + ": give 'blocks' or 'disable: true', not both");
      for (auto it = b.begin(); it != b.end(); ++it) {
        const std::string key = it->first.Scalar();
        const auto* block = ins::parameter_block(key);
        if (!block || key == "misalignment") {
          error(it->first, w + ": blocks: unknown block '" + key + "'; blocks: gyro, accel");
          continue;
        }
        const std::string what = w + ": blocks: " + key;
        if (!check_map(it->second, what)) continue;
        check_keys(it->second, what, {"values", "enabled"});
        BlockWrite bw{key, ins::default_values(*block)};
        const auto values = optional(it->second, "values");
        if (!values.IsSequence() || values.size() != block->fields.size()) {
          error(values.IsDefined() ? values : it->second,
                what + ": values must be a list of the block's " +
                    std::to_string(block->fields.size()) + " wire integers");
          continue;
        }
        for (std::size_t i = 0; i < values.size(); ++i)
          if (auto v = as_number(values[i], what + ": values")) {
            if (*v != std::floor(*v) || std::abs(*v) > 2147483647.0)
              error(values[i], what + ": values must be 32-bit integers");
            else
              bw.values.values[i] = static_cast<std::int32_t>(*v);
          }
        if (auto e = optional(it->second, "enabled"); e.IsDefined()) {
          if (auto v = as_bool(e, what + ": enabled")) bw.values.enabled = *v;
        } else {
          error(it->second, what + ": missing required key 'enabled'");
        }
        if (auto problem = ins::range_problem(*block, bw.values))
          error(values, what + ": " + *problem);
        s.blocks.push_back(std::move(bw));
      }
    }
    const auto set = optional(body, "set");
    if (set.IsDefined()) {
      if (s.disable)
        error(set, w + ": give one of 'from: <result>', 'set: {roll, pitch, yaw, enabled}' and "
                       "'disable: true'");
      if (check_map(set, w + ": set")) {
        check_keys(set, w + ": set", {"roll", "pitch", "yaw", "enabled"});
        ins::ParameterSet values;
        values.roll_deg = need_number(set, "roll", w + ": set").value_or(0);
        values.pitch_deg = need_number(set, "pitch", w + ": set").value_or(0);
        values.yaw_deg = need_number(set, "yaw", w + ": set").value_or(0);
        if (auto e = optional(set, "enabled"); e.IsDefined()) {
          if (auto v = as_bool(e, w + ": set: enabled")) values.enabled = *v;
        } else {
          values.enabled = true;
        }
        s.set = values;
      }
      if (auto f = optional(body, "from"); f.IsDefined())
        if (auto label = as_string(f, w + ": from")) s.from = *label;
    } else if (s.disable) {
      if (optional(body, "from").IsDefined())
        error(body["from"], w + ": give either 'from: <result>' or 'disable: true', not both");
    } else if (!s.blocks.empty()) {
      if (auto f = optional(body, "from"); f.IsDefined())
        if (auto label = as_string(f, w + ": from")) s.from = *label;
    } else if (auto f = need_string(body, "from", w)) {
      s.from = *f;
    }
    if (auto t = opt_seconds(body, "off_s", w)) s.off = *t;
    if (auto t = opt_seconds(body, "boot_timeout_s", w)) s.boot_timeout = *t;
    s.limit_deg = opt_number(body, "limit_deg", w);
    label = s.disable                    ? "upload disable"
            : s.set || !s.blocks.empty() ? "upload set"
                                         : "upload " + s.from;
    return s;
  }
  if (kind == kStepKindOf<PowerCycleStep>) {
    check_keys(body, w, {"off_s", "boot_timeout_s"});
    PowerCycleStep s;
    if (auto t = opt_seconds(body, "off_s", w)) s.off = *t;
    if (auto t = opt_seconds(body, "boot_timeout_s", w)) s.boot_timeout = *t;
    label = "power_cycle";
    return s;
  }
  if (kind == kStepKindOf<VerifyStep>) {
    check_keys(body, w, {"name", "capture", "tolerance_deg"});
    VerifyStep s;
    if (auto n = need_string(body, "name", w)) s.name = *n;
    if (auto c = need_string(body, "capture", w)) s.capture = *c;
    if (auto t = optional(body, "tolerance_deg"); t.IsDefined()) {
      auto resolved = resolve(t, w + ": tolerance_deg");
      if (resolved && resolved->IsScalar()) {
        if (auto v = as_number(t, w + ": tolerance_deg"))
          s.tolerance_deg = Eigen::Vector3d::Constant(*v);
      } else if (resolved && check_map(t, w + ": tolerance_deg")) {
        check_keys(t, w + ": tolerance_deg", {"roll", "pitch", "yaw"});
        auto r = need_number(t, "roll", w + ": tolerance_deg");
        auto p = need_number(t, "pitch", w + ": tolerance_deg");
        auto y = need_number(t, "yaw", w + ": tolerance_deg");
        if (r && p && y) s.tolerance_deg = Eigen::Vector3d(*r, *p, *y);
      }
    }
    label = "verify " + s.name;
    return s;
  }
  if (kind == kStepKindOf<PromptStep>) {
    check_keys(body, w,
               {"text", "picture", "timeout_s", "expected_s", "fixture", "pose", "tolerance_deg",
                "max_prompts"});
    PromptStep s;
    if (auto f = optional(body, "fixture"); f.IsDefined()) {
      FixtureCheck check;
      if (auto name = as_string(f, w + ": fixture")) check.fixture = *name;
      if (auto pose = need(body, "pose", w + " on fixture " + shown_text(check.fixture, 64));
          pose.IsDefined())
        if (auto e = read_pose(pose, w + ": pose")) check.pose = *e;
      if (auto t = opt_number(body, "tolerance_deg", w)) {
        if (!(*t > 0 && *t <= 90))
          error(body["tolerance_deg"], w + ": tolerance_deg " + number_text::significant(*t, 6) +
                                           " must be above 0 and at most 90 deg");
        else
          check.tolerance_deg = *t;
      }
      if (auto n = opt_number(body, "max_prompts", w)) {
        if (!(*n >= 1 && *n <= 100 && std::floor(*n) == *n))
          error(body["max_prompts"], w + ": max_prompts must be a whole number 1..100");
        else
          check.max_prompts = static_cast<int>(*n);
      }
      label = "prompt " + check.fixture + " " + pose_text(check.pose);
      s.fixture = std::move(check);
    } else {
      for (const char* key : {"pose", "tolerance_deg", "max_prompts"})
        if (body.has(key))
          error(body[key],
                w + ": " + key + " belongs to a prompt on a fixture (give fixture: NAME)");
    }
    if (auto t = need_string(body, "text", w)) {
      if (t->size() > kMaxPromptTextBytes)
        error(body["text"], w + ": text is " + std::to_string(t->size()) + " bytes, more than " +
                                std::to_string(kMaxPromptTextBytes) +
                                ": say what to do in a few sentences, a picture shows the rest");
      else
        s.text = *t;
    }
    if (auto p = optional(body, "picture"); p.IsDefined())
      if (auto name = as_string(p, w + ": picture")) {
        s.picture = *name;
        if (auto file = resolve_procedure_picture(file_, *name); !file)
          error(p, w + ": " + file.error().message());
        else
          s.picture_path = file->string();
      }
    if (auto t = opt_seconds(body, "timeout_s", w)) {
      if (*t > kMaxPromptTimeout)
        error(body["timeout_s"], w + ": timeout_s " + number_text::significant(t->count(), 12) +
                                     " s is more than " +
                                     number_text::significant(kMaxPromptTimeout.count(), 12) +
                                     " s (a day): a run does not wait longer for its operator");
      else
        s.timeout = *t;
    }
    if (auto e = opt_seconds(body, "expected_s", w)) {
      if (*e > s.timeout)
        error(body["expected_s"], w + ": expected_s " + number_text::significant(e->count(), 12) +
                                      " s is more than its timeout_s " +
                                      number_text::significant(s.timeout.count(), 12) +
                                      " s: the prompt would time out before the operator is done");
      else
        s.expected = *e;
    }
    return s;
  }
  // report (kStepKindOf<ReportStep>), the one kind left
  check_keys(body, w, {"compare", "final"});
  ReportStep s;
  if (auto c = optional(body, "compare"); c.IsDefined())
    if (auto list = as_string_list(c, w + ": compare")) s.compare = *list;
  if (auto f = optional(body, "final"); f.IsDefined())
    if (auto v = as_string(f, w + ": final")) s.final_name = *v;
  return s;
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

}  // namespace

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
    Parser parser(file, loaded.diagnostics, max_steps);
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
