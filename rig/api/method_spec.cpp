#include "rig/api/method_spec.hpp"

#include <fmt/format.h>

#include <cmath>

namespace rig::api {

std::string_view to_string(Access access) {
  switch (access) {
    case Access::read:
      return "read";
    case Access::answer:
      return "answer";
    case Access::motion:
      return "motion";
    case Access::safety:
      return "safety";
  }
  return "read";
}

std::string_view to_string(ParamType type) {
  switch (type) {
    case ParamType::number:
      return "number";
    case ParamType::integer:
      return "integer";
    case ParamType::string:
      return "string";
    case ParamType::boolean:
      return "boolean";
    case ParamType::object:
      return "object";
    case ParamType::strings:
      return "array of strings";
    case ParamType::values:
      return "object of values";
  }
  return "number";
}

namespace {

Param named(std::string name, ParamType type) {
  Param p;
  p.name = std::move(name);
  p.type = type;
  return p;
}

}  // namespace

Param Param::number(std::string name, NumberRange range) {
  Param p = named(std::move(name), ParamType::number);
  p.range = range;
  return p;
}
Param Param::integer(std::string name, NumberRange range) {
  Param p = number(std::move(name), range);
  p.type = ParamType::integer;
  return p;
}
Param Param::string(std::string name, std::size_t max_length) {
  Param p = named(std::move(name), ParamType::string);
  p.max_length = max_length;
  return p;
}
Param Param::choice(std::string name, std::vector<std::string> choices) {
  Param p = string(std::move(name), 64);
  p.choices = std::move(choices);
  return p;
}
Param Param::boolean(std::string name) {
  return named(std::move(name), ParamType::boolean);
}
Param Param::object(std::string name, std::vector<Param> fields) {
  Param p = named(std::move(name), ParamType::object);
  p.fields = std::move(fields);
  return p;
}
Param Param::strings(std::string name, std::vector<std::string> choices, std::size_t max_items) {
  Param p = named(std::move(name), ParamType::strings);
  p.choices = std::move(choices);
  p.max_items = max_items;
  return p;
}
Param Param::values(std::string name) {
  return named(std::move(name), ParamType::values);
}
Param Param::required() && {
  is_required = true;
  return std::move(*this);
}
Param Param::doc(std::string t) && {
  text = std::move(t);
  return std::move(*this);
}

namespace {

std::string list(const std::vector<std::string>& names) {
  return names.empty() ? std::string("nothing") : fmt::format("{}", fmt::join(names, ", "));
}

bool scalar(const json& v) {
  return v.is_string() || v.is_number() || v.is_boolean();
}

Result<void> check_string(const json_input::Fields& where, const Param& p, const json& v) {
  const auto& s = v.get_ref<const json::string_t&>();
  if (s.size() > p.max_length)
    return where.error(
        p.name, fmt::format("is {} bytes long; at most {} are allowed", s.size(), p.max_length));
  if (!p.choices.empty()) {
    for (const auto& c : p.choices)
      if (c == s) return ok();
    return where.error(p.name, fmt::format("must be one of {}, got {}", list(p.choices),
                                           json_input::dump(json(s.substr(0, 40)))));
  }
  return ok();
}

Result<void> check_object(const json_input::Fields& where, const std::vector<Param>& fields,
                          std::string_view owner);

Result<void> check_param(const json_input::Fields& where, const Param& p) {
  const json* v = where.find(p.name);
  if (!v) {
    if (!p.is_required) return ok();
    switch (p.type) {
      case ParamType::number:
        return where.number(p.name).error();
      case ParamType::integer:
        return where.error(p.name, "is missing: give an integer");
      case ParamType::boolean:
        return where.boolean(p.name).error();
      case ParamType::object:
      case ParamType::values:
        return where.object(p.name).error();
      case ParamType::strings:
        return where.error(p.name, "is missing: give an array of strings");
      case ParamType::string:
        return where.string(p.name).error();
    }
  }
  switch (p.type) {
    case ParamType::number:
      if (auto r = where.number(p.name, p.range); !r) return r.error();
      return ok();
    case ParamType::integer: {
      const double lo = std::isfinite(p.range.min) ? p.range.min : -9.0e15;
      const double hi = std::isfinite(p.range.max) ? p.range.max : 9.0e15;
      if (auto r = where.integer(p.name, static_cast<std::int64_t>(std::ceil(lo)),
                                 static_cast<std::int64_t>(std::floor(hi)));
          !r)
        return r.error();
      return ok();
    }
    case ParamType::boolean:
      if (auto r = where.boolean(p.name); !r) return r.error();
      return ok();
    case ParamType::string: {
      auto r = where.string(p.name);
      if (!r) return r.error();
      return check_string(where, p, *v);
    }
    case ParamType::object: {
      auto o = where.object(p.name);
      if (!o) return o.error();
      return check_object(*o, p.fields, {});
    }
    case ParamType::strings: {
      if (!v->is_array())
        return where.error(p.name, "must be an array of strings, got " + json_input::describe(*v));
      if (v->size() > p.max_items)
        return where.error(
            p.name, fmt::format("has {} entries; at most {} are allowed", v->size(), p.max_items));
      for (std::size_t i = 0; i < v->size(); ++i) {
        const json& e = (*v)[i];
        Param element = p;
        element.name = fmt::format("{}[{}]", p.name, i);
        if (!e.is_string())
          return where.error(element.name, "must be a string, got " + json_input::describe(e));
        if (auto r = check_string(where, element, e); !r) return r;
      }
      return ok();
    }
    case ParamType::values: {
      auto o = where.object(p.name);
      if (!o) return o.error();
      if (v->size() > p.max_items)
        return where.error(
            p.name, fmt::format("has {} entries; at most {} are allowed", v->size(), p.max_items));
      for (auto it = v->begin(); it != v->end(); ++it) {
        const std::string key = p.name + "." + it.key();
        if (it.key().empty() || it.key().size() > 64)
          return where.error(
              p.name, "names must be 1 to 64 characters long, got " + json_input::quoted(it.key()));
        const json& e = *it;
        bool fine = scalar(e) &&
                    (!e.is_string() || e.get_ref<const json::string_t&>().size() <= p.max_length);
        if (e.is_array()) {
          fine = e.size() <= p.max_items;
          for (const auto& x : e)
            fine = fine && scalar(x);
        }
        if (!fine)
          return where.error(key,
                             "must be a number, a string, true/false or an array of "
                             "those, got " +
                                 json_input::describe(e));
      }
      return ok();
    }
  }
  return ok();
}

Result<void> check_object(const json_input::Fields& where, const std::vector<Param>& fields,
                          std::string_view owner) {
  const json& value = where.value();
  if (!value.is_object()) return where.only({}, owner);
  for (auto it = value.begin(); it != value.end(); ++it) {
    bool known = false;
    for (const auto& f : fields)
      known = known || f.name == it.key();
    if (known) continue;
    std::vector<std::string> names;
    for (const auto& f : fields)
      names.push_back(f.name);
    const std::string name = json_input::quoted(where.path(it.key()));
    if (owner.empty())
      return Error(make_error_code(Code::invalid_params),
                   fmt::format("unknown parameter {}; known: {}", name, list(names)));
    return Error(make_error_code(Code::invalid_params),
                 fmt::format("unknown parameter {}; {} takes: {}", name, owner, list(names)));
  }
  for (const auto& f : fields)
    if (auto r = check_param(where, f); !r) return r;
  return ok();
}

json param_json(const Param& p) {
  json j = {{"name", p.name}, {"type", to_string(p.type)}, {"required", p.is_required}};
  if (p.type == ParamType::number || p.type == ParamType::integer) {
    if (std::isfinite(p.range.min)) j["min"] = p.range.min;
    if (std::isfinite(p.range.max)) j["max"] = p.range.max;
  }
  if (p.type == ParamType::string || p.type == ParamType::values) j["max_length"] = p.max_length;
  if (p.type == ParamType::strings || p.type == ParamType::values) j["max_items"] = p.max_items;
  if (!p.choices.empty()) j["choices"] = p.choices;
  if (p.type == ParamType::object) {
    json fields = json::array();
    for (const auto& f : p.fields)
      fields.push_back(param_json(f));
    j["fields"] = fields;
  }
  if (!p.text.empty()) j["doc"] = p.text;
  return j;
}

}  // namespace

Result<void> check_params(const MethodSpec& spec, const json& params) {
  json_input::Fields where = fields(params);
  if (auto r = check_object(where, spec.params, spec.name); !r) return r;
  for (const auto& group : spec.exactly_one_of) {
    std::size_t given = 0;
    for (const auto& name : group)
      given += where.has(name) ? 1 : 0;
    if (given != 1)
      return bad_params(
          fmt::format("give exactly one of {} ({} given)", fmt::join(group, " and "), given));
  }
  return ok();
}

json to_json(const MethodSpec& spec) {
  json params = json::array();
  for (const auto& p : spec.params)
    params.push_back(param_json(p));
  json j = {{"name", spec.name},
            {"summary", spec.summary},
            {"access", to_string(spec.access)},
            {"params", params}};
  if (!spec.exactly_one_of.empty()) j["exactly_one_of"] = spec.exactly_one_of;
  return j;
}

}  // namespace rig::api
