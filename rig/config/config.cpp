#include "rig/config/config.hpp"

#include <yaml-cpp/yaml.h>

#include <cctype>
#include <cmath>
#include <ctime>
#include <regex>

#include "drivers/table/table_profile.hpp"
#include "rig/base/install_paths.hpp"
#include "rig/base/number_text.hpp"
#include "rig/base/shown_text.hpp"
#include "rig/base/text_file.hpp"
#include "rig/base/time_text.hpp"
#include "rig/base/yaml_input.hpp"
#include "rig/config/sensor_spec.hpp"

namespace rig::config {

namespace {

using yamlcfg::Section;

template <class T>
Result<void> read(const Section& s, std::string_view key, T& out) {
  auto v = s.require<T>(key);
  if (!v) return v.error();
  out = *v;
  return ok();
}

Result<void> read_ms(const Section& s, std::string_view key, milliseconds& out, int min_ms) {
  auto v = s.require<int>(key);
  if (!v) return v.error();
  if (*v < min_ms)
    return s.error(s[key], std::string(key) + ": must be at least " + std::to_string(min_ms) +
                               " ms, got " + std::to_string(*v));
  out = milliseconds(*v);
  return ok();
}

Result<Section> section(const Section& parent, std::string_view key) {
  if (!parent.has(key)) return parent.error("missing key '" + std::string(key) + "'");
  Section s = parent.child(key);
  if (!s.node().IsMap()) return s.error("expected a mapping of keys to values");
  return s;
}

std::filesystem::path resolve(const std::filesystem::path& p, const std::filesystem::path& file) {
  if (p.is_absolute()) return p;
  return (file.parent_path().empty() ? std::filesystem::path(".") : file.parent_path()) / p;
}

Result<void> load_table(const Section& root, const std::filesystem::path& file, TableConfig& t) {
  auto s = section(root, "table");
  if (!s) return s.error();
  RIG_TRY(s->only({"profile", "endpoint", "watchdog_ms", "heartbeat_ms", "poll_ms", "move",
                   "survey", "in_position_ms", "loop_stall_ms"}));
  std::string profile;
  RIG_TRY(read(*s, "profile", profile));
  auto candidate = resolve(profile, file);
  if (!std::filesystem::exists(candidate) && std::filesystem::exists(profile)) candidate = profile;
  if (!std::filesystem::exists(candidate))
    if (auto installed = find_installed(profile)) candidate = *installed;
  if (!std::filesystem::exists(candidate))
    return s->error((*s)["profile"], "profile: no table profile at " + shown_text(profile, 64) +
                                         " (looked in " + resolve(profile, file).string() +
                                         ", the working directory and the installed share/rig)");
  t.profile = candidate;
  auto loaded = table::TableProfile::load(candidate.string());
  if (!loaded) return s->error((*s)["profile"], "profile: " + loaded.error().message());
  t.axis_count = loaded->axis_count();
  if (!s->has("endpoint")) return s->error("missing key 'endpoint'");
  auto ep = modbus::load_endpoint((*s)["endpoint"], file.string());
  if (!ep) return ep.error();
  t.endpoint = *ep;
  if (!(*s)["endpoint"]["name"]) t.endpoint.name = "table";
  RIG_TRY(read_ms(*s, "watchdog_ms", t.watchdog, 50));
  RIG_TRY(read_ms(*s, "heartbeat_ms", t.heartbeat, 10));
  RIG_TRY(read_ms(*s, "poll_ms", t.poll, 10));
  if (s->has("in_position_ms")) RIG_TRY(read_ms(*s, "in_position_ms", t.in_position, 0));
  if (s->has("loop_stall_ms")) {
    RIG_TRY(read_ms(*s, "loop_stall_ms", t.loop_stall, 1000));
    if (t.loop_stall.count() > 3600000)
      return s->error((*s)["loop_stall_ms"], "loop_stall_ms: at most 3600000 (an hour)");
  }
  if (t.watchdog.count() > 65535)
    return s->error((*s)["watchdog_ms"], "watchdog_ms: at most 65535 (a u16 register)");
  if (t.heartbeat * 2 > t.watchdog)
    return s->error((*s)["heartbeat_ms"], "heartbeat_ms: must be at most half of watchdog_ms (" +
                                              std::to_string(t.watchdog.count()) +
                                              ") so one lost heartbeat is survived");
  auto move = section(*s, "move");
  if (!move) return move.error();
  RIG_TRY(move->only({"speed_dps", "accel_dps2"}));
  RIG_TRY(read(*move, "speed_dps", t.speed_dps));
  RIG_TRY(read(*move, "accel_dps2", t.accel_dps2));
  if (t.speed_dps <= 0 || t.accel_dps2 <= 0)
    return move->error("speed and acceleration must be > 0");
  auto survey = section(*s, "survey");
  if (!survey) return survey.error();
  RIG_TRY(survey->only({"base_azimuth_deg", "base_tilt_roll_deg", "base_tilt_pitch_deg"}));
  RIG_TRY(read(*survey, "base_azimuth_deg", t.base_azimuth_deg));
  RIG_TRY(read(*survey, "base_tilt_roll_deg", t.base_tilt_roll_deg));
  RIG_TRY(read(*survey, "base_tilt_pitch_deg", t.base_tilt_pitch_deg));
  return ok();
}

Result<void> load_can(const Section& root, CanConfig& c) {
  auto s = section(root, "can");
  if (!s) return s.error();
  std::string transport;
  RIG_TRY(read(*s, "transport", transport));
  if (transport == "socketcand") {
    c.transport = CanConfig::Transport::socketcand;
    RIG_TRY(s->only({"transport", "host", "port", "bus"}));
    RIG_TRY(read(*s, "host", c.host));
    RIG_TRY(read(*s, "port", c.port));
    RIG_TRY(read(*s, "bus", c.bus));
    if (c.port < 1 || c.port > 65535) return s->error((*s)["port"], "port: must be 1..65535");
  } else if (transport == "socketcan") {
    c.transport = CanConfig::Transport::socketcan;
    RIG_TRY(s->only({"transport", "interface"}));
    RIG_TRY(read(*s, "interface", c.interface));
  } else {
    return s->error((*s)["transport"],
                    "transport: " + shown_text(transport, 64) + " is not socketcand or socketcan");
  }
  return ok();
}

Result<void> load_ins(const Section& root, InsConfig& i) {
  auto s = section(root, "ins");
  if (!s) return s.error();
  RIG_TRY(s->only({"node_id", "sdo_timeout_ms", "heartbeat_period_ms", "heartbeat_timeout_ms",
                   "boot_ms", "align_ms"}));
  RIG_TRY(read(*s, "node_id", i.node_id));
  if (i.node_id < 1 || i.node_id > 127) return s->error((*s)["node_id"], "node_id: must be 1..127");
  RIG_TRY(read_ms(*s, "sdo_timeout_ms", i.sdo_timeout, 10));
  RIG_TRY(read_ms(*s, "heartbeat_period_ms", i.heartbeat_period, 10));
  RIG_TRY(read_ms(*s, "heartbeat_timeout_ms", i.heartbeat_timeout, 10));
  for (auto [key, out] : {std::pair{"boot_ms", &i.boot}, std::pair{"align_ms", &i.align}})
    if (s->has(key)) {
      milliseconds ms{0};
      RIG_TRY(read_ms(*s, key, ms, 0));
      *out = ms;
    }
  if (i.heartbeat_timeout <= i.heartbeat_period)
    return s->error((*s)["heartbeat_timeout_ms"],
                    "heartbeat_timeout_ms: must be longer than heartbeat_period_ms (" +
                        std::to_string(i.heartbeat_period.count()) + ")");
  return ok();
}

Result<void> load_limits(const Section& root, bool table, LimitsConfig& l) {
  auto s = section(root, "limits");
  if (!s) return s.error();
  RIG_TRY(s->only({"inner", "middle", "outer", "misalignment_limit_deg", "max_steps"}));
  const char* names[3] = {"inner", "middle", "outer"};
  for (int k = 0; k < 3; ++k) {
    if (!table && !s->has(names[k])) continue;  // table: none has no axes to limit
    auto a = section(*s, names[k]);
    if (!a) return a.error();
    RIG_TRY(a->only({"travel_deg", "max_rate_dps", "max_accel_dps2"}));
    auto& axis = l.axes[k];
    if (!a->has("travel_deg")) return a->error("missing key 'travel_deg'");
    YAML::Node travel = (*a)["travel_deg"];
    if (travel.IsScalar() && travel.Scalar() == "continuous") {
      axis.min_deg.reset();
      axis.max_deg.reset();
    } else if (travel.IsSequence() && travel.size() == 2) {
      auto lo = a->as<double>(travel[0], "travel_deg[0]");
      auto hi = a->as<double>(travel[1], "travel_deg[1]");
      if (!lo) return lo.error();
      if (!hi) return hi.error();
      if (*lo >= *hi || *lo < -180 || *hi > 180)
        return a->error(travel, "travel_deg: [min, max] with -180 <= min < max <= 180");
      axis.min_deg = *lo;
      axis.max_deg = *hi;
    } else {
      return a->error(travel, "travel_deg: expected [min, max] in degrees or 'continuous'");
    }
    RIG_TRY(read(*a, "max_rate_dps", axis.max_rate_dps));
    RIG_TRY(read(*a, "max_accel_dps2", axis.max_accel_dps2));
    if (axis.max_rate_dps <= 0 || axis.max_accel_dps2 <= 0)
      return a->error("max_rate_dps and max_accel_dps2 must be > 0");
  }
  RIG_TRY(read(*s, "misalignment_limit_deg", l.misalignment_limit_deg));
  if (l.misalignment_limit_deg <= 0 || l.misalignment_limit_deg > 5)
    return s->error((*s)["misalignment_limit_deg"],
                    "misalignment_limit_deg: must be in (0, 5] (the INS accepts +-5 deg)");
  auto steps = read_max_steps(*s);
  if (!steps) return steps.error();
  l.max_steps = *steps;
  return ok();
}

Result<void> load_api(const Section& root, const std::filesystem::path& file, ApiConfig& a) {
  auto s = section(root, "api");
  if (!s) return s.error();
  RIG_TRY(s->only({"socket", "mode", "group", "allowed_users", "allowed_groups"}));
  std::string socket;
  RIG_TRY(read(*s, "socket", socket));
  a.socket = resolve(socket, file);
  std::string mode;
  RIG_TRY(read(*s, "mode", mode));
  try {
    std::size_t used = 0;
    a.mode = static_cast<unsigned>(std::stoul(mode, &used, 8));
    if (used != mode.size() || a.mode > 0777) throw std::invalid_argument(mode);
  } catch (const std::exception&) {
    return s->error((*s)["mode"], "mode: expected an octal file mode such as \"0660\", got " +
                                      shown_text(mode, 64));
  }
  auto group = s->get<std::string>("group", "");
  if (!group) return group.error();
  a.group = *group;
  for (auto [key, out] : {std::pair{"allowed_users", &a.allowed_users},
                          std::pair{"allowed_groups", &a.allowed_groups}}) {
    if (!s->has(key)) continue;
    YAML::Node list = (*s)[key];
    if (!list.IsSequence()) return s->error(list, std::string(key) + ": expected a list of names");
    for (const auto& item : list) {
      auto name = s->as<std::string>(item, key);
      if (!name) return name.error();
      out->push_back(*name);
      a.positions.emplace(*name, yamlcfg::position(item, file.string()));
    }
  }
  return ok();
}

Result<void> load_procedure_dirs(const Section& root, const std::filesystem::path& file,
                                 std::vector<std::filesystem::path>& dirs) {
  std::error_code ec;
  if (!root.has("procedure_dirs")) {
    for (auto& d : default_procedure_dirs(file))
      if (std::filesystem::is_directory(d, ec)) dirs.push_back(d);
    return ok();
  }
  YAML::Node list = root["procedure_dirs"];
  if (!list.IsSequence() || list.size() == 0)
    return root.error(list,
                      "procedure_dirs: expected a list of directories, such as "
                      "[/srv/rig/procedures]");
  for (const auto& item : list) {
    auto dir = root.as<std::string>(item, "procedure_dirs");
    if (!dir) return dir.error();
    auto path = std::filesystem::absolute(resolve(*dir, file), ec).lexically_normal();
    if (!std::filesystem::is_directory(path, ec))
      return root.error(item, "procedure_dirs: " + shown_text(*dir, 200) + " is not a directory (" +
                                  path.string() + "): create it or correct the path");
    dirs.push_back(path);
  }
  return ok();
}

/// A host name (letters, digits, '-' and '.') or an IP address ("10.0.0.5", "[fe80::1]").
bool is_host_name(const std::string& name) {
  if (name.empty() || name.size() > 253) return false;
  const bool v6 = name.size() > 2 && name.front() == '[' && name.back() == ']';
  for (char c : v6 ? name.substr(1, name.size() - 2) : name) {
    const auto u = static_cast<unsigned char>(c);
    if (!(std::isalnum(u) || c == '-' || c == '.' || (v6 && c == ':'))) return false;
  }
  return name.front() != '-' && name.front() != '.';
}

Result<void> load_web(const Section& top, const std::filesystem::path& file, WebConfig& w) {
  auto web = section(top, "web");
  if (!web) return web.error();
  RIG_TRY(web->only({"listen", "token_file", "hostnames"}));
  w.enabled = true;
  auto listen = web->get<std::string>("listen", w.listen);
  if (!listen) return listen.error();
  w.listen = *listen;
  auto token = web->get<std::string>("token_file", "");
  if (!token) return token.error();
  if (!token->empty()) w.token_file = resolve(*token, file);
  if (!web->has("hostnames")) return ok();
  const YAML::Node list = (*web)["hostnames"];
  if (!list.IsSequence())
    return web->error(list, "hostnames",
                      "expected a list of this computer's names, such as [rig-pc, "
                      "rig-pc.lab.example]");
  for (const auto& item : list) {
    auto name = web->as<std::string>(item, "hostnames");
    if (!name) return name.error();
    if (!is_host_name(*name))
      return web->error(item, "hostnames",
                        shown_text(*name, 100) +
                            " is not a host name: give a name (letters, digits, '-' and '.', "
                            "such as rig-pc.lab.example) or an IP address, without a port");
    w.hostnames.push_back(*name);
  }
  return ok();
}

bool is_date(const std::string& t) {
  static const std::regex date(R"(\d{4}-(0[1-9]|1[0-2])-(0[1-9]|[12]\d|3[01]))");
  return std::regex_match(t, date);
}

Result<void> load_rig(const Section& root, records::RigInfo& rig) {
  if (!root.has("rig")) return ok();
  auto s = section(root, "rig");
  if (!s) return s.error();
  RIG_TRY(s->only({"id", "reference"}));
  RIG_TRY(read(*s, "id", rig.id));
  if (!s->has("reference")) return ok();
  auto r = section(*s, "reference");
  if (!r) return r.error();
  RIG_TRY(r->only({"model", "serial", "calibration_due"}));
  RIG_TRY(read(*r, "model", rig.reference_model));
  RIG_TRY(read(*r, "serial", rig.reference_serial));
  RIG_TRY(read(*r, "calibration_due", rig.calibration_due));
  if (!is_date(rig.calibration_due))
    return r->error((*r)["calibration_due"], "calibration_due: expected a date YYYY-MM-DD, got " +
                                                 shown_text(rig.calibration_due, 64));
  return ok();
}

Result<void> load_results(const Section& root, const std::filesystem::path& file,
                          std::optional<records::Target>& out) {
  if (!root.has("results")) return ok();
  auto s = section(root, "results");
  if (!s) return s.error();
  RIG_TRY(s->only({"sqlite", "postgresql"}));
  if (s->has("sqlite") == s->has("postgresql"))
    return s->error("give exactly one of sqlite: PATH or postgresql: \"host=... dbname=...\"");
  std::string where;
  if (s->has("sqlite")) {
    RIG_TRY(read(*s, "sqlite", where));
    out = records::Target{records::Target::Kind::sqlite, resolve(where, file).string()};
  } else {
    RIG_TRY(read(*s, "postgresql", where));
    out = records::Target{records::Target::Kind::postgresql, where};
  }
  return ok();
}

}  // namespace

Result<std::map<std::string, procedure::FixtureSpec>> read_fixtures(const yamlcfg::Section& root) {
  std::map<std::string, procedure::FixtureSpec> out;
  if (!root.has("fixtures")) return out;
  auto s = section(root, "fixtures");
  if (!s) return s.error();
  for (const auto& kv : s->node()) {
    if (!kv.first.IsScalar())
      return s->error(kv.first, "a fixture's name must be a plain name, such as surface-plate");
    const std::string name = kv.first.Scalar();
    if (name.empty() || name.size() > 64 ||
        name.find_first_not_of(
            "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789-_") !=
            std::string::npos)
      return s->error(kv.first, shown_text(name, 64) +
                                    " is not a fixture name: 1 to 64 letters, digits, '-' or '_' "
                                    "(surface-plate, airframe)");
    if (name == "table")
      return s->error(kv.first,
                      "'table' is the rate table's own name: call the fixture "
                      "something else (surface-plate, airframe)");
    Section f = s->child(name);
    if (!f.node().IsMap())
      return f.error("expected {kind: manual, flatness_sigma_deg: ..., reseat_sigma_deg: ...}");
    RIG_TRY(f.only({"kind", "flatness_sigma_deg", "reseat_sigma_deg"}));
    procedure::FixtureSpec spec;
    RIG_TRY(read(f, "kind", spec.kind));
    if (spec.kind != "manual")
      return f.error(f["kind"], "kind: " + shown_text(spec.kind, 64) +
                                    " is not a fixture kind; the kind there is: manual (the "
                                    "operator moves the INS on it by hand)");
    for (auto [key, value] : {std::pair{"flatness_sigma_deg", &spec.flatness_sigma_deg},
                              std::pair{"reseat_sigma_deg", &spec.reseat_sigma_deg}}) {
      auto v = f.get<double>(key, 0.0);
      if (!v) return v.error();
      if (!(std::isfinite(*v) && *v >= 0 && *v <= 1))
        return f.error(f[key], std::string(key) + ": " + number_text::significant(*v, 6) +
                                   " must be a 1-sigma in degrees, 0 to 1 (0: not known to "
                                   "matter)");
      *value = *v;
    }
    out.emplace(name, spec);
  }
  return out;
}

namespace {

Result<void> load_fixtures(const Section& root,
                           std::map<std::string, procedure::FixtureSpec>& out) {
  auto fixtures = read_fixtures(root);
  if (!fixtures) return fixtures.error();
  out = std::move(*fixtures);
  return ok();
}

}  // namespace

records::Target RigConfig::results_target() const {
  if (results) return *results;
  return {records::Target::Kind::sqlite, (sessions_dir / "results.sqlite").string()};
}

Result<void> reference_in_date(const records::RigInfo& rig, const std::string& today) {
  if (rig.calibration_due.empty() || today <= rig.calibration_due) return ok();
  return Error(Errc::unsafe,
               "the reference equipment (" + rig.reference_model + ", serial " +
                   rig.reference_serial + ") was due for calibration on " + rig.calibration_due +
                   ": have it calibrated and update rig.reference.calibration_due, or run under "
                   "supervision with rigctl run FILE --override-calibration-due \"REASON\" (API: "
                   "override_calibration_due; recorded in the session and the results database)");
}

std::string utc_date_today() {
  return rig::time_text(std::time(nullptr), "%Y-%m-%d");
}

Result<std::size_t> read_max_steps(const yamlcfg::Section& limits) {
  if (!limits.has("max_steps")) return procedure::kDefaultMaxSteps;
  auto steps = limits.within<long long>(limits["max_steps"], "max_steps", 1,
                                        static_cast<long long>(procedure::kMaxStepsCeiling));
  if (!steps) return steps.error();
  return static_cast<std::size_t>(*steps);
}

procedure::RigLimits RigConfig::rig_limits() const {
  procedure::RigLimits l;
  l.geometry = geometry();
  l.max_speed_dps = 1e9;
  l.max_accel_dps2 = 1e9;
  for (table::Axis a : table::table_axes(table.axis_count)) {
    const auto k = static_cast<std::size_t>(a);
    const auto& axis = limits.axes[k];
    l.travel[k] = {axis.min_deg, axis.max_deg, axis.max_rate_dps, axis.max_accel_dps2};
    l.max_speed_dps = std::min(l.max_speed_dps, axis.max_rate_dps);
    l.max_accel_dps2 = std::min(l.max_accel_dps2, axis.max_accel_dps2);
  }
  l.misalignment_limit_deg = limits.misalignment_limit_deg;
  l.max_steps = limits.max_steps;
  l.move_speed_dps = table.speed_dps;
  l.move_accel_dps2 = table.accel_dps2;
  l.has_table = table.present;
  l.fixtures = fixtures;
  return l;
}

procedure::PlanOptions RigConfig::plan_options() const {
  procedure::PlanOptions o;
  o.limits = rig_limits();
  o.sensor = sensor;
  o.against = file.string();
  auto& t = o.timing;
  const std::string in = " in " + file.string();
  auto seconds = [](milliseconds ms) { return static_cast<double>(ms.count()) / 1000.0; };
  if (ins.boot) t.ins_boot_s = seconds(*ins.boot), t.source["ins_boot_s"] = "ins.boot_ms" + in;
  t.ins_align_s = ins.align ? seconds(*ins.align) : sensor.alignment_s;
  t.source["ins_align_s"] = ins.align ? "ins.align_ms" + in : "sensor.alignment_s";
  t.in_position_s = seconds(table.in_position + table.poll);
  t.source["in_position_s"] = "table.in_position_ms + poll_ms" + in;
  return o;
}

math::TableGeometry RigConfig::geometry() const {
  math::TableGeometry g;
  g.axes = table.axis_count;
  g.base_azimuth_deg = table.base_azimuth_deg;
  g.base_tilt_roll_deg = table.base_tilt_roll_deg;
  g.base_tilt_pitch_deg = table.base_tilt_pitch_deg;
  return g;
}

Result<RigConfig> parse_config(const std::string& text, const std::filesystem::path& file) {
  auto parsed = yamlcfg::parse(text, file.string());
  if (!parsed) return parsed.error();
  const YAML::Node root = *parsed;
  RigConfig cfg;
  cfg.file = file;
  cfg.text = text;
  Section top(root, file.string(), "config");
  RIG_TRY(top.only({"table", "relay", "can", "ins", "limits", "sensor", "api", "sessions", "web",
                    "rig", "results", "procedure_dirs", "fixtures"}));
  if (top.has("table") && top["table"].IsScalar()) {
    if (top["table"].Scalar() != "none")
      return top.error(top["table"], "table: " + shown_text(top["table"].Scalar(), 64) +
                                         " is not a table: give its section (profile, endpoint, "
                                         "...) or 'none' for a bench without a table");
    cfg.table.present = false;
  } else {
    RIG_TRY(load_table(top, file, cfg.table));
  }
  {
    auto relay = section(top, "relay");
    if (!relay) return relay.error();
    RIG_TRY(relay->only({"endpoint"}));
    if (!relay->has("endpoint")) return relay->error("missing key 'endpoint'");
    auto ep = modbus::load_endpoint((*relay)["endpoint"], file.string());
    if (!ep) return ep.error();
    cfg.relay.endpoint = *ep;
    if (!(*relay)["endpoint"]["name"]) cfg.relay.endpoint.name = "relay";
  }
  RIG_TRY(load_can(top, cfg.can));
  RIG_TRY(load_ins(top, cfg.ins));
  RIG_TRY(load_limits(top, cfg.table.present, cfg.limits));
  {
    auto sensor = section(top, "sensor");
    if (!sensor) return sensor.error();
    auto spec = parse_sensor_spec(sensor->node(), file.string(), "sensor");
    if (!spec) return spec.error();
    cfg.sensor = *spec;
  }
  RIG_TRY(load_api(top, file, cfg.api));
  if (top.has("web")) RIG_TRY(load_web(top, file, cfg.web));
  {
    auto sessions = section(top, "sessions");
    if (!sessions) return sessions.error();
    RIG_TRY(sessions->only({"dir"}));
    std::string dir;
    RIG_TRY(read(*sessions, "dir", dir));
    cfg.sessions_dir = resolve(dir, file);
  }
  RIG_TRY(load_procedure_dirs(top, file, cfg.procedure_dirs));
  RIG_TRY(load_rig(top, cfg.rig));
  RIG_TRY(load_results(top, file, cfg.results));
  RIG_TRY(load_fixtures(top, cfg.fixtures));
  return cfg;
}

std::vector<std::filesystem::path> default_procedure_dirs(const std::filesystem::path& file) {
  std::vector<std::filesystem::path> dirs;
  if (auto share = installed_data_dir()) dirs.push_back(*share / "procedures");
  dirs.push_back(resolve("..", file) / "procedures");
  std::error_code ec;
  for (auto& d : dirs)
    d = std::filesystem::absolute(d, ec).lexically_normal();
  return dirs;
}

std::string check_summary(const std::filesystem::path& file, const RigConfig& cfg) {
  const std::string table = cfg.table.present
                                ? "table profile " + cfg.table.profile.string() + ", " +
                                      std::to_string(cfg.table.axis_count) + " axes"
                                : std::string("no table");
  std::string out = file.string() + ": valid (" + table + "; socket " + cfg.api.socket.string() +
                    "; sessions " + cfg.sessions_dir.string() + ")\n";
  std::string dirs;
  for (const auto& d : cfg.procedure_dirs)
    dirs += (dirs.empty() ? "" : ", ") + d.string();
  if (!dirs.empty()) return out + "procedure directories: " + dirs + "\n";
  // An empty list in the file is an error, so none means none of the defaults exists.
  const auto defaults = default_procedure_dirs(file);
  std::string looked;
  for (const auto& d : defaults)
    looked += (looked.empty() ? "" : " nor ") + d.string();
  looked = defaults.size() == 1 ? looked + " does not exist" : "neither " + looked + " exists";
  return out + "procedure directories: none: procedure_dirs is not set and " + looked +
         ", so rigd refuses every procedure a client names (procedure.run, "
         "procedure.validate, procedure.plan); add procedure_dirs: [DIR, ...] to " +
         file.string() + "\n";
}

Result<RigConfig> load_config(const std::filesystem::path& path) {
  auto text = read_text_file(path, file_kind::configuration);
  if (!text) return text.error();
  return parse_config(*text, path);
}

}  // namespace rig::config
