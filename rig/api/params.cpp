#include "rig/api/params.hpp"

#include <fmt/format.h>

namespace rig::api {

std::string describe(const json& value) {
  switch (value.type()) {
    case json::value_t::null:
      return "null";
    case json::value_t::boolean:
      return fmt::format("boolean {}", value.get<bool>());
    case json::value_t::number_integer:
    case json::value_t::number_unsigned:
    case json::value_t::number_float:
      return "number " + value.dump();
    case json::value_t::string: {
      auto text = value.dump();
      if (text.size() > 40) text = text.substr(0, 37) + "...";
      return "string " + text;
    }
    case json::value_t::array:
      return fmt::format("an array of {}", value.size());
    case json::value_t::object:
      return "an object";
    default:
      return "a " + std::string(value.type_name());
  }
}

namespace {

const json* find(const json& params, std::string_view name) {
  if (!params.is_object()) return nullptr;
  auto it = params.find(name);
  return it == params.end() ? nullptr : &*it;
}

Error missing(std::string_view name, std::string_view expected) {
  return bad_params(fmt::format("parameter '{}' is missing: give {}", name, expected));
}

Error wrong_type(std::string_view name, std::string_view expected, const json& got) {
  return bad_params(
      fmt::format("parameter '{}' must be {}, got {}", name, expected, describe(got)));
}

Result<double> check_number(std::string_view name, const json& v, NumberRange range) {
  if (!v.is_number()) return wrong_type(name, "a number", v);
  double x = v.get<double>();
  if (x < range.min)
    return bad_params(fmt::format("parameter '{}' must be >= {}, got {}", name, range.min, x));
  if (x > range.max)
    return bad_params(fmt::format("parameter '{}' must be <= {}, got {}", name, range.max, x));
  return x;
}

}  // namespace

Result<double> require_number(const json& params, std::string_view name, NumberRange range) {
  const json* v = find(params, name);
  if (!v) return missing(name, "a number");
  return check_number(name, *v, range);
}

Result<std::optional<double>> optional_number(const json& params, std::string_view name,
                                              NumberRange range) {
  const json* v = find(params, name);
  if (!v || v->is_null()) return std::optional<double>{};
  auto x = check_number(name, *v, range);
  if (!x) return x.error();
  return std::optional<double>{*x};
}

Result<std::string> require_string(const json& params, std::string_view name) {
  const json* v = find(params, name);
  if (!v) return missing(name, "a string");
  if (!v->is_string()) return wrong_type(name, "a string", *v);
  return v->get<std::string>();
}

Result<std::optional<std::string>> optional_string(const json& params, std::string_view name) {
  const json* v = find(params, name);
  if (!v || v->is_null()) return std::optional<std::string>{};
  if (!v->is_string()) return wrong_type(name, "a string", *v);
  return std::optional<std::string>{v->get<std::string>()};
}

Result<bool> require_bool(const json& params, std::string_view name) {
  const json* v = find(params, name);
  if (!v) return missing(name, "true or false");
  if (!v->is_boolean()) return wrong_type(name, "true or false", *v);
  return v->get<bool>();
}

Result<std::optional<bool>> optional_bool(const json& params, std::string_view name) {
  const json* v = find(params, name);
  if (!v || v->is_null()) return std::optional<bool>{};
  if (!v->is_boolean()) return wrong_type(name, "true or false", *v);
  return std::optional<bool>{v->get<bool>()};
}

Result<json> require_object(const json& params, std::string_view name) {
  const json* v = find(params, name);
  if (!v) return missing(name, "an object");
  if (!v->is_object()) return wrong_type(name, "an object", *v);
  return json(*v);
}

Result<std::optional<json>> optional_object(const json& params, std::string_view name) {
  const json* v = find(params, name);
  if (!v || v->is_null()) return std::optional<json>{};
  if (!v->is_object()) return wrong_type(name, "an object", *v);
  return std::optional<json>{*v};
}

Result<std::string> require_choice(const json& params, std::string_view name,
                                   std::initializer_list<std::string_view> choices) {
  auto s = require_string(params, name);
  if (!s) return s.error();
  for (auto c : choices)
    if (c == *s) return s;
  return bad_params(fmt::format("parameter '{}' must be one of {}, got \"{}\"", name,
                                fmt::join(choices, ", "), *s));
}

Result<void> reject_unknown(const json& params, std::initializer_list<std::string_view> known,
                            std::string_view method) {
  if (!params.is_object()) return bad_params("parameters must be an object (named parameters)");
  for (auto it = params.begin(); it != params.end(); ++it) {
    bool found = false;
    for (auto k : known)
      found = found || k == it.key();
    if (found) continue;
    std::string takes = known.size() ? fmt::format("{}", fmt::join(known, ", ")) : "no parameters";
    if (method.empty())
      return bad_params(fmt::format("unknown parameter '{}'; known: {}", it.key(), takes));
    return bad_params(fmt::format("unknown parameter '{}'; {} takes: {}", it.key(), method, takes));
  }
  return ok();
}

}  // namespace rig::api
