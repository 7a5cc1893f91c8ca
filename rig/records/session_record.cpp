#include "rig/records/session_record.hpp"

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
    return Error(Errc::invalid_argument,
                 std::string(key) + ": expected a CRC like \"0x0f744682\", got \"" + **text + "\"");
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

}  // namespace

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
  Fields f(doc, "result.json");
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
  return r;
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
          {"verifications", verifications}};
}

}  // namespace rig::records
