#include "rig/api/params.hpp"

#include <fmt/format.h>

namespace rig::api {

json_input::Fields fields(const json& params) {
  return json_input::Fields(params, "", json_input::Naming::parameter,
                            make_error_code(Code::invalid_params));
}

Result<double> require_number(const json& params, std::string_view name, NumberRange range) {
  return fields(params).number(name, range);
}

Result<std::optional<double>> optional_number(const json& params, std::string_view name,
                                              NumberRange range) {
  return fields(params).optional_number(name, range);
}

Result<std::string> require_string(const json& params, std::string_view name) {
  return fields(params).string(name);
}

Result<std::optional<std::string>> optional_string(const json& params, std::string_view name) {
  return fields(params).optional_string(name);
}

Result<bool> require_bool(const json& params, std::string_view name) {
  return fields(params).boolean(name);
}

Result<std::optional<bool>> optional_bool(const json& params, std::string_view name) {
  return fields(params).optional_boolean(name);
}

Result<json> require_object(const json& params, std::string_view name) {
  auto o = fields(params).object(name);
  if (!o) return o.error();
  return json(o->value());
}

Result<std::optional<json>> optional_object(const json& params, std::string_view name) {
  auto o = fields(params).optional_object(name);
  if (!o) return o.error();
  if (!*o) return std::optional<json>{};
  return std::optional<json>{(*o)->value()};
}

Result<std::string> require_choice(const json& params, std::string_view name,
                                   std::initializer_list<std::string_view> choices) {
  return fields(params).choice(name, choices);
}

Result<void> reject_unknown(const json& params, std::initializer_list<std::string_view> known,
                            std::string_view method) {
  return fields(params).only(known, method);
}

}  // namespace rig::api
