#include "drivers/table/table_profile.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <set>

#include "rig/base/shown_text.hpp"
#include "rig/base/text_file.hpp"
#include "rig/base/yaml_input.hpp"

namespace rig::table {

namespace {

struct Field {
  const char* key;
  int* target;
};

Result<void> read_fields(const yamlcfg::Section& s, std::initializer_list<std::string_view> keys,
                         std::initializer_list<Field> fields) {
  if (auto r = s.only(keys); !r) return r;
  for (const auto& f : fields) {
    auto v = s.require<int>(f.key);
    if (!v) return v.error();
    if (*v < 0 || *v > 65535) return s.error(s[f.key], std::string(f.key) + " must be 0..65535");
    *f.target = *v;
  }
  return ok();
}

// profile, profile_version, word_order, watchdog_ms, command_ack_timeout_ms.
Result<void> read_header(const yamlcfg::Section& s, TableProfile& p) {
  auto name = s.require<std::string>("profile");
  auto version = s.require<int>("profile_version");
  auto order = s.require<std::string>("word_order");
  auto wd = s.get<int>("watchdog_ms", 1000);
  auto ack = s.get<int>("command_ack_timeout_ms", 500);
  if (!name) return name.error();
  if (!version) return version.error();
  if (!order) return order.error();
  if (!wd) return wd.error();
  if (!ack) return ack.error();
  auto wo = rig::modbus::parse_word_order(*order);
  if (!wo) return s.error(s["word_order"], wo.error().message());
  if (*ack <= 0) return s.error(s["command_ack_timeout_ms"], "must be positive");
  p.name = *name;
  p.profile_version = std::uint16_t(*version);
  p.word_order = *wo;
  p.watchdog = std::chrono::milliseconds(*wd);
  p.command_ack_timeout = std::chrono::milliseconds(*ack);
  return ok();
}

// A register section: its own fields, its axis_block {base, stride}, then each axis's fields.
Result<void> read_register_section(const yamlcfg::Section& sec,
                                   std::initializer_list<std::string_view> keys,
                                   std::initializer_list<Field> fields, int& base, int& stride,
                                   std::initializer_list<std::string_view> axis_keys,
                                   std::initializer_list<Field> axis_fields) {
  RIG_TRY(read_fields(sec, keys, fields));
  if (!sec.has("axis_block")) return sec.error("missing key 'axis_block'");
  RIG_TRY(read_fields(sec.child("axis_block"), {"base", "stride"},
                      {{"base", &base}, {"stride", &stride}}));
  if (!sec.has("axis")) return sec.error("missing key 'axis'");
  return read_fields(sec.child("axis"), axis_keys, axis_fields);
}

Result<void> read_input_registers(const yamlcfg::Section& in, TableProfile& p) {
  auto& i = p.input;
  return read_register_section(
      in, {"axis_block", "axis", "heartbeat_echo", "profile_version", "controller_time_ms"},
      {{"heartbeat_echo", &i.heartbeat_echo},
       {"profile_version", &i.profile_version},
       {"controller_time_ms", &i.controller_time_ms}},
      i.base, i.stride,
      {"position_deg", "rate_dps", "state", "fault_code", "ack_seq", "reject_code"},
      {{"position_deg", &i.position_deg},
       {"rate_dps", &i.rate_dps},
       {"state", &i.state},
       {"fault_code", &i.fault_code},
       {"ack_seq", &i.ack_seq},
       {"reject_code", &i.reject_code}});
}

Result<void> read_holding_registers(const yamlcfg::Section& hs, TableProfile& p) {
  auto& h = p.holding;
  RIG_TRY(read_register_section(hs, {"axis_block", "axis", "heartbeat", "watchdog_ms"},
                                {{"heartbeat", &h.heartbeat}, {"watchdog_ms", &h.watchdog_ms}},
                                h.base, h.stride,
                                {"mode", "target_deg", "rate_dps", "accel_dps2", "seq"},
                                {{"mode", &h.mode},
                                 {"target_deg", &h.target_deg},
                                 {"rate_dps", &h.rate_dps},
                                 {"accel_dps2", &h.accel_dps2},
                                 {"seq", &h.seq}}));
  const int span = std::max({h.mode, h.target_deg + 1, h.rate_dps + 1, h.accel_dps2 + 1, h.seq}) -
                   std::min({h.mode, h.target_deg, h.rate_dps, h.accel_dps2, h.seq}) + 1;
  if (span > 16)
    return hs.child("axis").error("the command block must fit in 16 registers (one FC16 write)");
  return ok();
}

// coils, discrete_inputs, input_registers, holding_registers.
Result<void> read_register_map(const yamlcfg::Section& s, TableProfile& p) {
  for (const char* sec : {"coils", "discrete_inputs", "input_registers", "holding_registers"})
    if (!s.has(sec)) return s.error("missing section '" + std::string(sec) + "'");
  auto& c = p.coils;
  RIG_TRY(read_fields(
      s.child("coils"), {"drives_enable", "stop", "fault_reset"},
      {{"drives_enable", &c.drives_enable}, {"stop", &c.stop}, {"fault_reset", &c.fault_reset}}));
  auto& d = p.discretes;
  RIG_TRY(read_fields(s.child("discrete_inputs"),
                      {"interlock_closed", "estop_ok", "drives_enabled", "fault", "remote"},
                      {{"interlock_closed", &d.interlock_closed},
                       {"estop_ok", &d.estop_ok},
                       {"drives_enabled", &d.drives_enabled},
                       {"fault", &d.fault},
                       {"remote", &d.remote}}));
  RIG_TRY(read_input_registers(s.child("input_registers"), p));
  return read_holding_registers(s.child("holding_registers"), p);
}

// An axis's travel: unlimited, or {min_deg, max_deg}.
Result<void> read_travel(const yamlcfg::Section& a, AxisProfile& ap) {
  if (!a.has("travel")) return a.error("missing key 'travel' (unlimited, or {min_deg, max_deg})");
  const YAML::Node travel = a["travel"];
  if (travel.IsScalar() && travel.Scalar() == "unlimited") {
    ap.unlimited = true;
    return ok();
  }
  if (!travel.IsMap()) return a.error(travel, "travel must be 'unlimited' or {min_deg, max_deg}");
  auto t = a.child("travel");
  if (auto r = t.only({"min_deg", "max_deg"}); !r) return r;
  auto lo = t.require<double>("min_deg");
  auto hi = t.require<double>("max_deg");
  if (!lo) return lo.error();
  if (!hi) return hi.error();
  if (!(*lo < *hi)) return t.error("min_deg must be below max_deg");
  ap.unlimited = false;
  ap.min_deg = *lo;
  ap.max_deg = *hi;
  return ok();
}

// One entry of 'axes', after the axes already read (`seen`, in order).
Result<AxisProfile> read_axis(const yamlcfg::Section& a, const TableProfile& p,
                              std::set<int>& seen) {
  if (auto r = a.only({"axis", "block", "travel", "max_rate_dps", "max_accel_dps2"}); !r)
    return r.error();
  AxisProfile ap;
  auto axis = a.require<std::string>("axis");
  if (!axis) return axis.error();
  if (*axis == "inner")
    ap.axis = Axis::inner;
  else if (*axis == "middle")
    ap.axis = Axis::middle;
  else if (*axis == "outer")
    ap.axis = Axis::outer;
  else
    return a.error(a["axis"], "axis " + shown_text(*axis, 64) + " is not inner, middle or outer");
  if (!seen.insert(int(ap.axis)).second)
    return a.error("axis " + shown_text(*axis, 64) + " listed twice");
  if (!p.axes.empty() && int(p.axes.back().axis) > int(ap.axis))
    return a.error("list the axes in the order inner, middle, outer");
  auto blk = a.get<int>("block", int(ap.axis));
  auto rate = a.require<double>("max_rate_dps");
  auto acc = a.require<double>("max_accel_dps2");
  if (!blk) return blk.error();
  if (!rate) return rate.error();
  if (!acc) return acc.error();
  if (*rate <= 0 || *acc <= 0) return a.error("max_rate_dps and max_accel_dps2 must be > 0");
  ap.block = *blk;
  ap.max_rate_dps = *rate;
  ap.max_accel_dps2 = *acc;
  RIG_TRY(read_travel(a, ap));
  return ap;
}

}  // namespace

const AxisProfile* TableProfile::find(Axis axis) const {
  for (const auto& a : axes)
    if (a.axis == axis) return &a;
  return nullptr;
}

std::pair<int, int> TableProfile::input_span() const {
  int lo = 65535, hi = 0;
  auto add = [&](int a, int n) {
    lo = std::min(lo, a);
    hi = std::max(hi, a + n - 1);
  };
  for (const auto& a : axes) {
    add(input_address(a, input.position_deg), 2);
    add(input_address(a, input.rate_dps), 2);
    for (int off : {input.state, input.fault_code, input.ack_seq, input.reject_code})
      add(input_address(a, off), 1);
  }
  add(input.heartbeat_echo, 1);
  add(input.profile_version, 1);
  add(input.controller_time_ms, 2);
  return {lo, hi - lo + 1};
}

Result<TableProfile> TableProfile::load(const std::string& path) {
  auto text = read_text_file(path, file_kind::table_profile);
  if (!text) return text.error();
  return parse(*text, path);
}

Result<TableProfile> TableProfile::parse(const std::string& yaml_text, std::string_view file) {
  auto parsed = yamlcfg::parse(yaml_text, file);
  if (!parsed) return parsed.error();
  const YAML::Node root = *parsed;
  TableProfile p;
  p.file = std::string(file);
  yamlcfg::Section s(root, file, "table profile");
  if (auto r = s.only({"profile", "profile_version", "word_order", "watchdog_ms",
                       "command_ack_timeout_ms", "coils", "discrete_inputs", "input_registers",
                       "holding_registers", "axes"});
      !r)
    return r.error();
  RIG_TRY(read_header(s, p));
  RIG_TRY(read_register_map(s, p));

  if (!s.has("axes") || !s["axes"].IsSequence() || s["axes"].size() < 2 || s["axes"].size() > 3)
    return s.error(s.has("axes") ? s["axes"] : root, "'axes' must list 2 or 3 axes");
  std::set<int> seen;
  for (std::size_t n = 0; n < s["axes"].size(); ++n) {
    auto axis =
        read_axis(yamlcfg::Section(s["axes"][n], file, "axes[" + std::to_string(n) + "]"), p, seen);
    if (!axis) return axis.error();
    p.axes.push_back(*axis);
  }
  if (p.axes.size() == 2 && (p.axes[0].axis != Axis::inner || p.axes[1].axis != Axis::outer))
    return s.error(s["axes"], "a 2-axis table has the inner and outer axes");
  if (p.input_span().second > 125)
    return s.error(s["input_registers"],
                   "the input registers must span at most 125 registers (one read)");
  return p;
}

}  // namespace rig::table
