#include "rig/procedure/loader_parser.hpp"

namespace rig::procedure::loader_detail {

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

}  // namespace rig::procedure::loader_detail
