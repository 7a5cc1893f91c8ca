#include "rig/session/session_record.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <sstream>
#include <string>

#include "rig/base/crc_text.hpp"
#include "rig/base/json_input.hpp"

namespace rig::records {

using json = nlohmann::json;
using json_input::Fields;

namespace {

Result<Axes> axes_of(const Fields& parent, std::string_view key, const char* const names[3]) {
  Axes a;
  RIG_ASSIGN(auto o, parent.optional_object(key));
  if (!o) return a;
  for (int k = 0; k < 3; ++k) {
    RIG_ASSIGN(auto v, o->optional_number(names[k]));
    a[k] = v;
  }
  return a;
}

const char* const kAxes[3] = {"roll", "pitch", "yaw"};

// A CRC as result.json writes it ("0x0f744682"), or as an integer (sessions written before).
Result<std::optional<std::int64_t>> crc_of(const Fields& upload, std::string_view key) {
  auto number = upload.optional_integer(key, 0, 0xffffffffLL);
  if (number) return number;
  auto text = upload.optional_string(key);
  if (!text) return number.error();
  if (!*text) return std::optional<std::int64_t>();
  auto crc = parse_crc(**text);
  if (!crc)
    return upload.error(key,
                        "expected a CRC like \"0x0f744682\", got " + json_input::quoted(**text));
  return std::optional<std::int64_t>(*crc);
}

Result<std::optional<ParameterSet>> set_of(const Fields& parent, std::string_view key) {
  RIG_ASSIGN(auto o, parent.optional_object(key));
  if (!o) return std::optional<ParameterSet>();
  ParameterSet s;
  RIG_ASSIGN(auto deg, axes_of(parent, key, kAxes));
  s.deg = deg;
  RIG_ASSIGN(auto enabled, o->optional_boolean("enabled"));
  s.enabled = enabled;
  return std::optional<ParameterSet>(s);
}

std::string first_line(const std::string& text) {
  auto end = text.find('\n');
  return text.substr(0, end);
}

// The INS, the rig and its reference equipment, the operator: from result.json, or from run.json
// (what rigd wrote when the run started) for a session that ended without a result.
Result<void> read_identity(const Fields& f, SessionRecord& r) {
  constexpr std::int64_t u32 = 0xffffffffLL;
  RIG_ASSIGN(auto ins, f.optional_object("ins"));
  if (ins) {
    RIG_ASSIGN(auto serial, ins->optional_integer("serial", 0, u32));
    RIG_ASSIGN(auto vendor, ins->optional_integer("vendor_id", 0, u32));
    RIG_ASSIGN(auto product, ins->optional_integer("product_code", 0, u32));
    RIG_ASSIGN(auto revision, ins->optional_integer("revision", 0, u32));
    r.ins_serial = serial;
    r.ins_vendor = vendor;
    r.ins_product = product;
    r.ins_revision = revision;
  }
  RIG_ASSIGN(auto rig, f.optional_object("rig"));
  if (rig) {
    RIG_ASSIGN(auto rig_id, rig->string_or("id", ""));
    r.rig.id = rig_id;
    RIG_ASSIGN(auto reference, rig->optional_object("reference"));
    if (reference) {
      RIG_ASSIGN(auto model, reference->string_or("model", ""));
      RIG_ASSIGN(auto serial, reference->string_or("serial", ""));
      RIG_ASSIGN(auto due, reference->string_or("calibration_due", ""));
      r.rig.reference_model = model;
      r.rig.reference_serial = serial;
      r.rig.calibration_due = due;
    }
    RIG_ASSIGN(auto override_reason, rig->string_or("reference_override", ""));
    r.reference_override = override_reason;
  }
  RIG_ASSIGN(auto op, f.optional_object("operator"));
  if (op) {
    RIG_ASSIGN(auto user, op->string_or("user", ""));
    r.operator_name = user;
  }
  return ok();
}

constexpr std::size_t kMaxImuEstimates = 64;
constexpr std::size_t kMaxImuParameters = 1024;

// A parameter's name as the estimators write it: lower-case letters, digits and _ + - (the
// orientation of a gyro bias, "gyro_bias_o+z_x"), at most 64 characters.
bool is_parameter_name(std::string_view name) {
  return !name.empty() && name.size() <= 64 && std::all_of(name.begin(), name.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' || c == '+' || c == '-';
  });
}

Result<ImuEstimate> imu_estimate_of(const Fields& e) {
  ImuEstimate out;
  RIG_ASSIGN(auto name, e.string_or("name", ""));
  RIG_ASSIGN(auto model, e.string_or("model", ""));
  out.name = name;
  out.model = model;
  if (const json* captures = e.find("captures")) {
    if (!captures->is_array())
      return e.error("captures",
                     "expected an array of capture names, got " + json_input::describe(*captures));
    out.captures = static_cast<std::int64_t>(captures->size());
  }
  RIG_ASSIGN(auto chi2, e.optional_number("chi2", {.min = 0}));
  RIG_ASSIGN(auto sigma0, e.optional_number("sigma0", {.min = 0}));
  RIG_ASSIGN(auto dof, e.optional_integer("dof", 0, 1'000'000'000));
  RIG_ASSIGN(auto worst, e.optional_number("worst_residual_sigma", {.min = 0}));
  RIG_ASSIGN(auto limit, e.optional_number("max_residual_sigma", {.min = 0}));
  RIG_ASSIGN(auto worst_at, e.string_or("worst_residual", ""));
  RIG_ASSIGN(auto pass, e.optional_boolean("pass"));
  out.chi2 = chi2;
  out.sigma0 = sigma0;
  out.dof = dof;
  out.worst_residual_sigma = worst;
  out.max_residual_sigma = limit;
  out.worst_residual = worst_at;
  out.pass = pass;
  RIG_ASSIGN(auto parameters, e.optional_object("parameters"));
  if (!parameters) return out;
  if (parameters->value().size() > kMaxImuParameters)
    return e.error("parameters", fmt::format("{} parameters, more than {}: not an estimate rigd "
                                             "wrote; check the session's manifest",
                                             parameters->value().size(), kMaxImuParameters));
  for (auto it = parameters->value().begin(); it != parameters->value().end(); ++it) {
    if (!is_parameter_name(it.key()))
      return parameters->error("", "key " + json_input::quoted(it.key()) +
                                       " is not a parameter name (lower-case letters, digits "
                                       "and _ + -, at most 64 characters)");
    RIG_ASSIGN(auto p, parameters->object(it.key()));
    ImuParameter ip;
    ip.parameter = it.key();
    auto split = split_imu_parameter(ip.parameter);
    ip.sensor = split.sensor;
    ip.kind = split.kind;
    ip.term = split.term;
    RIG_ASSIGN(auto value, p.number("value"));
    RIG_ASSIGN(auto sigma, p.number("sigma", {.min = 0}));
    RIG_ASSIGN(auto expanded, p.number_or("expanded", 2 * sigma, {.min = 0}));
    RIG_ASSIGN(auto unit, p.string_or("unit", ""));
    RIG_ASSIGN(auto tolerance, p.optional_number("tolerance", {.min = 0}));
    RIG_ASSIGN(auto judged, p.optional_boolean("pass"));
    RIG_ASSIGN(auto near, p.boolean_or("near_limit", false));
    ip.value = value;
    ip.sigma = sigma;
    ip.expanded = expanded;
    ip.unit = unit;
    ip.tolerance = tolerance;
    // Without a tolerance nothing was judged, whatever `pass` says.
    ip.pass = tolerance ? judged : std::nullopt;
    ip.near_limit = tolerance && near;
    out.parameters.push_back(std::move(ip));
  }
  return out;
}

}  // namespace

Result<std::vector<ImuEstimate>> imu_estimates_of(const Fields& result) {
  std::vector<ImuEstimate> out;
  if (const json* list = result.find("imu_estimates");
      list && list->is_array() && list->size() > kMaxImuEstimates)
    return result.error("imu_estimates",
                        fmt::format("{} estimates, more than {}: not a record rigd wrote; check "
                                    "the session's manifest",
                                    list->size(), kMaxImuEstimates));
  RIG_ASSIGN(auto estimates, result.optional_array("imu_estimates"));
  if (!estimates) return out;
  for (const auto& e : *estimates) {
    if (!e.is_object()) return e.error("", "expected an object");
    RIG_ASSIGN(auto estimate, imu_estimate_of(e));
    out.push_back(std::move(estimate));
  }
  return out;
}

Result<SessionRecord> parse_session(const std::string& id, const std::string& path,
                                    const std::string& result_json, const std::string& manifest,
                                    const std::string& version, const std::string& digest,
                                    const std::string& run_json) {
  SessionRecord r;
  r.session_id = id;
  r.path = path;
  r.software_version = first_line(version);
  r.manifest_sha256 = digest;
  std::istringstream lines(manifest);
  for (std::string line; std::getline(lines, line);)
    if (line.size() > 66 && line.compare(66, std::string::npos, "procedure.yaml") == 0)
      r.procedure_sha256 = line.substr(0, 64);
  if (result_json.empty()) {
    r.outcome = "interrupted";
    if (run_json.empty()) return r;
    RIG_ASSIGN(auto start, json_input::parse(run_json, "run.json"));
    Fields run(start, "run.json");
    if (!run.is_object()) return run.error("", "expected an object");
    RIG_ASSIGN(auto procedure, run.string_or("procedure", ""));
    RIG_ASSIGN(auto started, run.string_or("started", ""));
    r.procedure = procedure;
    r.started = started;
    if (auto who = read_identity(run, r); !who) return who.error();
    return r;
  }
  RIG_ASSIGN(auto doc, json_input::parse(result_json, "result.json"));
  RIG_ASSIGN(auto result, from_result_json(doc, "result.json"));
  result.session_id = r.session_id;
  result.path = r.path;
  result.software_version = r.software_version;
  result.manifest_sha256 = r.manifest_sha256;
  result.procedure_sha256 = r.procedure_sha256;
  return result;
}

Result<SessionRecord> from_result_json(const json& doc, std::string_view file) {
  SessionRecord r;
  Fields f(doc, std::string(file));
  if (!f.is_object()) return f.error("", "expected an object");
  RIG_ASSIGN(auto procedure, f.string_or("procedure", ""));
  r.procedure = procedure;
  RIG_ASSIGN(auto outcome, f.string("outcome"));
  r.outcome = outcome;
  RIG_ASSIGN(auto reason, f.string_or("reason", ""));
  r.reason = reason;
  RIG_ASSIGN(auto started, f.string_or("started", ""));
  r.started = started;
  RIG_ASSIGN(auto finished, f.string_or("finished", ""));
  r.finished = finished;
  if (auto who = read_identity(f, r); !who) return who.error();
  RIG_ASSIGN(auto final_method, f.string_or("final", ""));
  r.final_method = final_method;
  RIG_ASSIGN(auto misalignment, axes_of(f, "misalignment_deg", kAxes));
  r.misalignment_deg = misalignment;

  RIG_ASSIGN(auto methods, f.optional_object("methods"));
  if (methods)
    for (auto it = methods->value().begin(); it != methods->value().end(); ++it) {
      RIG_ASSIGN(auto m, methods->object(it.key()));
      MethodResult mr;
      mr.name = it.key();
      RIG_ASSIGN(auto method, m.string_or("method", ""));
      mr.method = method;
      RIG_ASSIGN(auto value, axes_of(m, "misalignment_deg", kAxes));
      RIG_ASSIGN(auto sigma, axes_of(m, "uncertainty_deg", kAxes));
      mr.misalignment_deg = value;
      mr.uncertainty_deg = sigma;
      if (mr.name == r.final_method) r.uncertainty_deg = sigma;
      r.methods.push_back(std::move(mr));
    }

  RIG_ASSIGN(auto uploads, f.optional_array("uploads"));
  if (uploads)
    for (const auto& u : *uploads) {
      UploadResult up;
      RIG_ASSIGN(auto from, u.string_or("from", ""));
      up.from = from;
      RIG_ASSIGN(auto previous, u.optional_object("previous"));
      if (previous) {
        RIG_ASSIGN(auto before, set_of(*previous, "active"));
        up.before = before;
      }
      RIG_ASSIGN(auto written, set_of(u, "written"));
      RIG_ASSIGN(auto after, set_of(u, "active"));
      up.written = written;
      up.after = after;
      RIG_ASSIGN(auto crc, crc_of(u, "crc"));
      RIG_ASSIGN(auto expected, crc_of(u, "expected_crc"));
      up.crc = crc;
      up.expected_crc = expected;
      RIG_ASSIGN(auto stored, u.boolean_or("stored", false));
      RIG_ASSIGN(auto pass, u.boolean_or("pass", false));
      RIG_ASSIGN(auto message, u.string_or("message", ""));
      up.stored = stored;
      up.pass = pass;
      up.message = message;
      r.uploads.push_back(std::move(up));
    }

  RIG_ASSIGN(auto verify, f.optional_object("verify"));
  if (verify) {
    RIG_ASSIGN(auto pass, verify->optional_boolean("pass"));
    r.verify_pass = pass;
    RIG_ASSIGN(auto checks, verify->optional_array("checks"));
    if (checks)
      for (const auto& c : *checks) {
        VerifyResult v;
        RIG_ASSIGN(auto name, c.string_or("name", ""));
        RIG_ASSIGN(auto capture, c.string_or("capture", ""));
        v.name = name;
        v.capture = capture;
        RIG_ASSIGN(auto residual, axes_of(c, "residual_deg", kAxes));
        RIG_ASSIGN(auto tolerance, axes_of(c, "tolerance_deg", kAxes));
        v.residual_deg = residual;
        v.tolerance_deg = tolerance;
        RIG_ASSIGN(auto check_pass, c.boolean_or("pass", false));
        v.pass = check_pass;
        r.verifications.push_back(std::move(v));
      }
  }
  RIG_ASSIGN(auto imu, imu_estimates_of(f));
  r.imu_estimates = std::move(imu);
  return r;
}

}  // namespace rig::records
