// The results database's rows of a session (session_record.hpp): the parameter names' split and
// the record as JSON. Reading a session's files into a record is rig/session's (session_record.hpp
// there).
#include "rig/records/session_record.hpp"

#include <algorithm>

namespace rig::records {

using json = nlohmann::json;

namespace {

constexpr const char* kAxes[] = {"roll", "pitch", "yaw"};

json axes_json(const Axes& a) {
  json j = json::object();
  for (int k = 0; k < 3; ++k)
    j[kAxes[k]] = a[k] ? json(*a[k]) : json(nullptr);
  return j;
}

json set_json(const ParameterSet* s) {
  if (!s) return nullptr;
  json j = axes_json(s->deg);
  j["enabled"] = s->enabled ? json(*s->enabled) : json(nullptr);
  return j;
}

bool is_term(std::string_view t) {
  static constexpr std::string_view kNamed[] = {"roll", "pitch", "yaw", "north", "east"};
  if (std::find(std::begin(kNamed), std::end(kNamed), t) != std::end(kNamed)) return true;
  return !t.empty() && t.size() <= 2 &&
         std::all_of(t.begin(), t.end(), [](char c) { return c >= 'x' && c <= 'z'; });
}

}  // namespace

ImuParameterName split_imu_parameter(std::string_view parameter) {
  std::vector<std::string_view> tokens;
  for (std::size_t at = 0;;) {
    auto end = parameter.find('_', at);
    tokens.push_back(parameter.substr(at, end == std::string_view::npos ? end : end - at));
    if (end == std::string_view::npos) break;
    at = end + 1;
  }
  ImuParameterName out;
  std::size_t first = 0, last = tokens.size();
  if (tokens.size() > 1 && (tokens[0] == "accel" || tokens[0] == "gyro")) {
    out.sensor = tokens[0];
    first = 1;
  }
  if (last - first > 1 && is_term(tokens[last - 1])) out.term = tokens[--last];
  static constexpr std::pair<std::string_view, std::string_view> kKinds[] = {
      {"sf", "scale_factor"},
      {"asym", "scale_factor_asymmetry"},
      {"nonorth", "nonorthogonality"},
      {"box", "housing_misalignment"}};
  for (std::size_t i = first; i < last; ++i) {
    std::string_view t = tokens[i];
    if (i == first && !out.sensor.empty())
      for (const auto& [abbreviation, kind] : kKinds)
        if (t == abbreviation) t = kind;
    if (i > first) out.kind += '_';
    out.kind += t;
  }
  return out;
}

json to_json(const SessionRecord& r) {
  auto opt = [](const std::optional<std::int64_t>& v) { return v ? json(*v) : json(nullptr); };
  json methods = json::array();
  for (const auto& m : r.methods)
    methods.push_back({{"name", m.name},
                       {"method", m.method},
                       {"misalignment_deg", axes_json(m.misalignment_deg)},
                       {"uncertainty_deg", axes_json(m.uncertainty_deg)}});
  json uploads = json::array();
  for (const auto& u : r.uploads)
    uploads.push_back({{"from", u.from},
                       {"before", set_json(u.before ? &*u.before : nullptr)},
                       {"written", set_json(u.written ? &*u.written : nullptr)},
                       {"after", set_json(u.after ? &*u.after : nullptr)},
                       {"crc", opt(u.crc)},
                       {"expected_crc", opt(u.expected_crc)},
                       {"stored", u.stored},
                       {"pass", u.pass},
                       {"message", u.message}});
  json verifications = json::array();
  for (const auto& v : r.verifications)
    verifications.push_back({{"name", v.name},
                             {"capture", v.capture},
                             {"residual_deg", axes_json(v.residual_deg)},
                             {"tolerance_deg", axes_json(v.tolerance_deg)},
                             {"pass", v.pass}});
  auto optd = [](const std::optional<double>& v) { return v ? json(*v) : json(nullptr); };
  auto optb = [](const std::optional<bool>& v) { return v ? json(*v) : json(nullptr); };
  json imu = json::array();
  for (const auto& e : r.imu_estimates) {
    json parameters = json::array();
    for (const auto& p : e.parameters)
      parameters.push_back({{"parameter", p.parameter},
                            {"sensor", p.sensor},
                            {"kind", p.kind},
                            {"term", p.term},
                            {"value", p.value},
                            {"unit", p.unit},
                            {"sigma", p.sigma},
                            {"expanded", p.expanded},
                            {"tolerance", optd(p.tolerance)},
                            {"pass", optb(p.pass)},
                            {"near_limit", p.near_limit}});
    imu.push_back({{"name", e.name},
                   {"model", e.model},
                   {"captures", e.captures},
                   {"chi2", optd(e.chi2)},
                   {"dof", opt(e.dof)},
                   {"sigma0", optd(e.sigma0)},
                   {"worst_residual", e.worst_residual},
                   {"worst_residual_sigma", optd(e.worst_residual_sigma)},
                   {"max_residual_sigma", optd(e.max_residual_sigma)},
                   {"pass", optb(e.pass)},
                   {"parameters", parameters}});
  }
  return {{"session", r.session_id},
          {"path", r.path},
          {"ins",
           {{"serial", opt(r.ins_serial)},
            {"vendor_id", opt(r.ins_vendor)},
            {"product_code", opt(r.ins_product)},
            {"revision", opt(r.ins_revision)}}},
          {"rig",
           {{"id", r.rig.id},
            {"reference",
             {{"model", r.rig.reference_model},
              {"serial", r.rig.reference_serial},
              {"calibration_due", r.rig.calibration_due}}},
            {"reference_override",
             r.reference_override.empty() ? json(nullptr) : json(r.reference_override)}}},
          {"procedure", r.procedure},
          {"procedure_sha256", r.procedure_sha256},
          {"software_version", r.software_version},
          {"operator", r.operator_name},
          {"started", r.started},
          {"finished", r.finished},
          {"outcome", r.outcome},
          {"reason", r.reason},
          {"final", r.final_method},
          {"misalignment_deg", axes_json(r.misalignment_deg)},
          {"uncertainty_deg", axes_json(r.uncertainty_deg)},
          {"as_found", set_json(r.as_found())},
          {"as_left", set_json(r.as_left())},
          {"as_left_crc", opt(r.as_left_crc())},
          {"verify_pass", r.verify_pass ? json(*r.verify_pass) : json(nullptr)},
          {"manifest_sha256", r.manifest_sha256},
          {"methods", methods},
          {"uploads", uploads},
          {"verifications", verifications},
          {"imu_estimates", imu}};
}

}  // namespace rig::records
