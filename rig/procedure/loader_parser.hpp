// The step loader's parser, shared by its files: loader.cpp reads the document (name,
// parameters, defaults, the phases' step lists), loader_station.cpp the station and repeat
// forms, and loader_steps*.cpp the steps, one reader per step kind in Parser::readers().
// Internal to rig/procedure: nothing outside includes it.
//
// A step kind's reader is Parser::read_<kind> (read_capture, read_upload, ...; power and
// drives share read_switch). A new kind: its type in StepAction and its name in kStepKinds
// (procedure.hpp), a read_<kind> here and in loader_steps*.cpp, its entry in readers() (a
// static_assert keeps the table in kStepKinds' order), the validator's checks, the engine's
// action and the plan's time.
#pragma once

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "drivers/table/axes.hpp"
#include "rig/base/name_list.hpp"
#include "rig/base/number_text.hpp"
#include "rig/base/shown_text.hpp"
#include "rig/procedure/procedure.hpp"

namespace rig::procedure::loader_detail {

/// A YAML scalar as a number, as YAML::convert<double> reads it (a stream: signs, decimals,
/// exponents, .inf, .nan), with plain decimal text read by std::from_chars: the same value
/// (both round correctly) at a fraction of a stream's cost, which was an eighth of a long
/// procedure's load.
bool decode_number(const YAML::Node& node, double& out);

bool is_step_kind(std::string_view kind);

/// "power, drives, ..., report": the step kinds for messages.
std::string step_kinds_text();

/// "roll 0 pitch 0 heading 90": a pose in step labels.
std::string pose_text(const math::Euler& e);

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
  /// The step of `kind` from its keys, its label (the step's name when it gives none) set;
  /// nothing when the kind has no reader. Dispatches through readers().
  std::optional<StepAction> parse_action(const std::string& kind, const Body& body,
                                         std::string& label);

  // The step readers, one per step kind (loader_steps.cpp: the table and the steps that move,
  // wait, capture and ask; loader_steps_results.cpp: those that compute, write to the INS and
  // report). `w` is the kind, the start of each message; `label` comes in as the kind.
  using Reader = std::optional<StepAction> (Parser::*)(const std::string& w, const Body& body,
                                                       std::string& label);
  struct ReaderEntry {
    std::string_view kind;
    Reader read;
  };
  static const std::array<ReaderEntry, kStepKinds.size()>& readers();
  template <class S>
  std::optional<StepAction> read_switch(const std::string& w, const Body& body, std::string& label);
  std::optional<StepAction> read_wait_ins(const std::string& w, const Body& body,
                                          std::string& label);
  std::optional<StepAction> read_move(const std::string& w, const Body& body, std::string& label);
  std::optional<StepAction> read_settle(const std::string& w, const Body& body, std::string& label);
  std::optional<StepAction> read_capture(const std::string& w, const Body& body,
                                         std::string& label);
  std::optional<StepAction> read_prompt(const std::string& w, const Body& body, std::string& label);
  std::optional<StepAction> read_power_cycle(const std::string& w, const Body& body,
                                             std::string& label);
  std::optional<StepAction> read_compute(const std::string& w, const Body& body,
                                         std::string& label);
  std::optional<StepAction> read_estimate(const std::string& w, const Body& body,
                                          std::string& label);
  void read_estimate_tolerance(const std::string& w, const YAML::Node& t, EstimateStep& s);
  std::optional<StepAction> read_upload(const std::string& w, const Body& body, std::string& label);
  void read_upload_blocks(const std::string& w, const YAML::Node& b, UploadStep& s);
  std::optional<StepAction> read_verify(const std::string& w, const Body& body, std::string& label);
  std::optional<StepAction> read_report(const std::string& w, const Body& body, std::string& label);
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

}  // namespace rig::procedure::loader_detail
