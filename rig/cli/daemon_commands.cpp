#include "rig/cli/daemon_commands.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <csignal>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "drivers/table/axes.hpp"
#include "rig/api/client.hpp"
#include "rig/base/json_input.hpp"
#include "rig/daemon/config.hpp"
#include "rig/procedure/procedure.hpp"

namespace rig::cli {

namespace {

using api::json;
using namespace std::chrono_literals;

constexpr const char* kDefaultSocket = "/run/rig/rigd.sock";

struct Options {
  CommandStatus* status = nullptr;
  std::string socket = kDefaultSocket;
  bool json = false;
  double timeout_s = 0;  ///< 0: the command's own default
};

// --- exit codes and error output -------------------------------------------------------------

enum Exit { kOk = 0, kRunFailed = 1, kBadInput = 2, kRigError = 3 };

int exit_for(const Error& e) {
  if (e.code().category() == api::api_category()) {
    switch (static_cast<api::Code>(e.code().value())) {
      case api::Code::parse_error:
      case api::Code::invalid_request:
      case api::Code::invalid_params:
      case api::Code::not_found:
      case api::Code::procedure_invalid:
        return kBadInput;
      case api::Code::aborted:
        return kRunFailed;
      default:
        return kRigError;
    }
  }
  if (e == Errc::invalid_argument || e == Errc::not_found) return kBadInput;
  return kRigError;
}

int report(const Options& o, const Error& e, const json& data = nullptr) {
  std::cerr << "rigctl: " << e.message() << '\n';
  if (data.is_object() && data.contains("errors") && data["errors"].is_array())
    for (const auto& d : data["errors"]) {
      json_input::Fields f(d, "error");
      std::cerr << "  " << f.string_or("file", "").value_or("") << ':'
                << f.integer("line", 0, 1 << 30).value_or(0) << ": "
                << f.string_or("message", "").value_or("") << '\n';
    }
  if (o.json) {
    json err{{"code", api::rpc_code(e)}, {"message", e.message()}};
    if (!data.is_null()) err["data"] = data;
    std::cout << json{{"error", err}}.dump() << std::endl;
  }
  return exit_for(e);
}

// --- the connection ----------------------------------------------------------------------------

std::chrono::milliseconds timeout_or(const Options& o, double default_s) {
  double s = o.timeout_s > 0 ? o.timeout_s : default_s;
  return std::chrono::milliseconds(static_cast<long long>(s * 1000));
}

Result<api::Client> connect(const Options& o) {
  auto c = api::Client::connect(o.socket, 5s);
  if (!c) {
    const std::string& m = c.error().message();
    auto why = m.find("connect: ");
    std::string reason = why == std::string::npos ? m : m.substr(why);
    if (reason.find("Permission denied") != std::string::npos)
      return Error(Errc::io, fmt::format("no permission to use rigd on {} ({}); join the socket's "
                                         "group or ask the rig's administrator",
                                         o.socket, reason));
    return Error(c.error().code(),
                 fmt::format("rigd is not running on {} ({}); start it with `rigd --config ...` "
                             "or pass --socket",
                             o.socket, reason));
  }
  auto hello = c->call("hello", {{"name", "rigctl"}}, 5s);
  if (!hello) return hello.error();
  return std::move(*c);
}

/// Connects, calls one method, and prints the result (JSON or `human`). Returns the exit code.
int call_and_print(const Options& o, const std::string& method, const json& params,
                   double default_timeout_s, const std::function<void(const json&)>& human) {
  auto c = connect(o);
  if (!c) return report(o, c.error());
  auto r = c->call(method, params, timeout_or(o, default_timeout_s));
  if (!r) return report(o, r.error(), c->last_error_data());
  if (o.json)
    std::cout << r->dump() << std::endl;
  else
    human(*r);
  return kOk;
}

// --- formatting --------------------------------------------------------------------------------

const json& field(const json& j, const char* key) {
  static const json null_value;
  if (!j.is_object()) return null_value;
  auto it = j.find(key);
  return it == j.end() ? null_value : *it;
}

std::string num(const json& v, int decimals = 3) {
  if (!v.is_number()) return v.is_null() ? "-" : v.dump();
  double x = v.get<double>();
  if (std::abs(x) < 0.5 * std::pow(10.0, -decimals)) x = 0;  // no "-0.000"
  return fmt::format("{:.{}f}", x, decimals);
}

std::string text(const json& v) {
  if (v.is_string()) return v.get<std::string>();
  if (v.is_null()) return "-";
  return v.dump();
}

std::string yes_no(const json& v, const char* yes, const char* no) {
  if (!v.is_boolean()) return std::string(no) + "?";
  return v.get<bool>() ? yes : no;
}

std::string rpy(const json& att, const char* third = "heading") {
  return fmt::format("roll {}  pitch {}  {} {} deg", num(field(att, "roll")),
                     num(field(att, "pitch")), third, num(field(att, third)));
}

std::string axes_line(const json& axes) {
  std::string out;
  if (axes.is_object()) {
    for (const char* name : {"inner", "middle", "outer"})
      if (axes.contains(name)) out += fmt::format("{} {}  ", name, num(axes[name]));
    if (!out.empty()) out += "deg";
  } else if (axes.is_array()) {
    for (const json& a : axes)
      out += fmt::format("{} {}  ", text(field(a, "axis")), num(field(a, "position_deg")));
    if (!out.empty()) out += "deg";
  }
  return out.empty() ? axes.dump() : out;
}

bool no_fault(const json& f) {
  if (f.is_null() || f == false || f == 0) return true;
  return f.is_string() &&
         (f.get<std::string>().empty() || f.get<std::string>().rfind("no fault", 0) == 0);
}

void print_status(const json& s) {
  std::cout << "rigd " << text(field(s, "version")) << '\n';
  const json& t = field(s, "table");
  std::cout << fmt::format(
      "table      {}, {}, drives {}, interlock {}, e-stop {}, {}\n",
      yes_no(field(t, "connected"), "connected", "not connected"),
      yes_no(field(t, "remote"), "remote", "local"),
      yes_no(field(t, "drives_enabled"), "enabled", "disabled"),
      yes_no(field(t, "interlock_closed"), "closed", "OPEN"),
      yes_no(field(t, "estop_ok"), "ok", "PRESSED"),
      no_fault(field(t, "fault")) ? "no fault" : "FAULT " + text(field(t, "fault")));
  const json& axes = field(t, "axes");
  if (axes.is_array())
    for (const json& a : axes)
      std::cout << fmt::format(
          "  {:<7} {:>10} deg {:>9} dps  {}{}\n", text(field(a, "axis")),
          num(field(a, "position_deg")), num(field(a, "rate_dps")), text(field(a, "state")),
          no_fault(field(a, "fault")) ? "" : "  FAULT " + text(field(a, "fault")));
  const json& ins = field(s, "ins");
  std::cout << fmt::format("ins        {}, {}, {}, last sample {}\n",
                           text(field(ins, "node_state")),
                           yes_no(field(ins, "aligned"), "aligned", "not aligned"),
                           yes_no(field(ins, "compensated"), "compensated", "not compensated"),
                           field(ins, "last_sample_age_s").is_number()
                               ? num(field(ins, "last_sample_age_s"), 2) + " s ago"
                               : "never");
  if (field(ins, "attitude_deg").is_object())
    std::cout << "  attitude " << rpy(field(ins, "attitude_deg")) << '\n';
  const json& p = field(s, "power");
  std::cout << fmt::format(
      "power      {}, power good {}, load {} mA\n", yes_no(field(p, "on"), "on", "off"),
      yes_no(field(p, "power_good"), "yes", "no"), num(field(p, "load_current_ma"), 0));
  const json& sup = field(s, "supervisor");
  std::string refusal =
      field(sup, "refusal").is_string() ? " (" + text(field(sup, "refusal")) + ")" : "";
  std::cout << fmt::format(
      "supervisor motion {}{}; last stop: {}\n",
      yes_no(field(sup, "motion_allowed"), "allowed", "NOT allowed"), refusal,
      field(sup, "last_stop_reason").is_null() ? "none" : text(field(sup, "last_stop_reason")));
  const json& proc = field(s, "procedure");
  if (proc.is_object() && field(proc, "running") != false)
    std::cout << fmt::format(
        "procedure  {} running, session {}, step {} {}\n", text(field(proc, "name")),
        text(field(proc, "session")), text(field(proc, "step")),
        field(proc, "progress").is_number()
            ? fmt::format("({:.0f}%)", field(proc, "progress").get<double>() * 100)
            : "");
  else
    std::cout << "procedure  none running\n";
  const json& owner = field(s, "owner");
  if (owner.is_object())
    std::cout << fmt::format("motion     owned by client {} ({}, pid {}, uid {}) since {}\n",
                             text(field(owner, "client")), text(field(owner, "name")),
                             text(field(owner, "pid")), text(field(owner, "uid")),
                             text(field(owner, "since")));
  else
    std::cout << "motion     free\n";
}

std::string clock_now() {
  auto now = std::chrono::system_clock::now();
  std::time_t tt = std::chrono::system_clock::to_time_t(now);
  std::tm tm{};
  localtime_r(&tt, &tm);
  auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(now.time_since_epoch()) % 1000;
  return fmt::format("{:02}:{:02}:{:02}.{:03}", tm.tm_hour, tm.tm_min, tm.tm_sec, ms.count());
}

std::string notification_line(const api::Notification& n) {
  const json& p = n.params;
  if (n.method == "attitude")
    return fmt::format("attitude {} {}{}", rpy(p), text(field(p, "status")),
                       std::string(field(p, "aligned") == true ? " aligned" : "") +
                           (field(p, "compensated") == true ? " compensated" : ""));
  if (n.method == "table")
    return fmt::format("table    {} {}", axes_line(field(p, "axes")),
                       field(p, "state").is_null() ? "" : text(field(p, "state")));
  if (n.method == "events")
    return fmt::format("event    {}: {}", text(field(p, "kind")), text(field(p, "message")));
  if (n.method == "progress") {
    std::string pct = field(p, "fraction").is_number()
                          ? fmt::format("{:3.0f}%", field(p, "fraction").get<double>() * 100)
                          : "   ";
    return fmt::format("progress {} {} {}", text(field(p, "step")), pct,
                       field(p, "message").is_string() ? p["message"].get<std::string>() : "");
  }
  if (n.method == "dropped")
    return fmt::format("({} notifications dropped so far: this client read too slowly)",
                       text(field(p, "dropped")));
  return n.method + " " + p.dump();
}

// --- Ctrl-C --------------------------------------------------------------------------------

std::atomic<bool> g_interrupted{false};
std::atomic<int> g_interrupts{0};

extern "C" void on_sigint(int) {
  g_interrupted = true;
  g_interrupts.fetch_add(1);
}

struct SigintGuard {
  struct sigaction previous {};
  SigintGuard() {
    struct sigaction sa {};
    sa.sa_handler = on_sigint;
    sigemptyset(&sa.sa_mask);
    sa.sa_flags = 0;  // no SA_RESTART: poll() returns so the loop sees the flag
    sigaction(SIGINT, &sa, &previous);
    sigaction(SIGTERM, &sa, nullptr);
  }
  ~SigintGuard() { sigaction(SIGINT, &previous, nullptr); }
};

// --- argument parsing ----------------------------------------------------------------------

Result<procedure::Overrides> parse_sets(const std::vector<std::string>& sets) {
  procedure::Overrides out;
  for (const auto& s : sets) {
    auto eq = s.find('=');
    if (eq == std::string::npos || eq == 0)
      return Error(Errc::invalid_argument,
                   fmt::format("--set '{}': write name=value (e.g. --set capture_s=3)", s));
    out[s.substr(0, eq)] = s.substr(eq + 1);
  }
  return out;
}

json to_json(const procedure::Overrides& o) {
  json j = json::object();
  for (const auto& [k, v] : o)
    j[k] = v;
  return j;
}

std::string absolute(const std::string& path) {
  std::error_code ec;
  auto p = std::filesystem::absolute(path, ec);
  return ec ? path : p.lexically_normal().string();
}

// --- the commands ----------------------------------------------------------------------------

int run_procedure(const Options& o, const std::string& file, const std::vector<std::string>& sets,
                  bool no_wait, const std::string& override_calibration_due) {
  auto overrides = parse_sets(sets);
  if (!overrides) return report(o, overrides.error());
  auto c = connect(o);
  if (!c) return report(o, c.error());
  if (!no_wait) {
    auto sub = c->call("subscribe", {{"streams", {"progress", "events"}}}, 5s);
    if (!sub) return report(o, sub.error(), c->last_error_data());
  }
  // From here Ctrl-C means "abort the run", also when it comes while the run is starting.
  std::optional<SigintGuard> guard;
  g_interrupted = false;
  g_interrupts = 0;
  if (!no_wait) guard.emplace();
  json params = {{"path", absolute(file)}, {"set", to_json(*overrides)}};
  if (!override_calibration_due.empty())
    params["override_calibration_due"] = override_calibration_due;
  auto started = c->call("procedure.run", params, timeout_or(o, 60));
  if (!started) return report(o, started.error(), c->last_error_data());
  std::string session = text(field(*started, "session"));
  std::string session_path = text(field(*started, "path"));
  if (no_wait) {
    if (o.json)
      std::cout << started->dump() << std::endl;
    else
      std::cout << fmt::format("started session {}\n  {}\n", session, session_path);
    return kOk;
  }
  if (!o.json) std::cout << fmt::format("session {}\n  {}\n", session, session_path) << std::flush;

  c->set_interrupt(&g_interrupted);
  bool abort_sent = false;
  auto next_poll = std::chrono::steady_clock::now();
  std::string last_line;
  for (;;) {
    if (g_interrupted) {
      g_interrupted = false;
      if (g_interrupts.load() > 1) {
        std::cerr << "rigctl: stopped waiting; the daemon still finishes the run (see `rigctl "
                     "status`)\n";
        return kRunFailed;
      }
      if (!abort_sent) {
        std::cerr << "rigctl: aborting the procedure; waiting for its teardown (Ctrl-C again to "
                     "stop waiting)\n";
        auto a = c->call("procedure.abort", json::object(), 10s);
        if (!a) return report(o, a.error(), c->last_error_data());
        abort_sent = true;
      }
    }
    auto n = c->next_notification(500ms);
    if (!n) return report(o, n.error().context("waiting for the procedure's outcome"));
    bool poll_now = std::chrono::steady_clock::now() >= next_poll;
    if (*n) {
      const auto& note = **n;
      if (o.json) {
        std::cout << json{{"method", note.method}, {"params", note.params}}.dump() << std::endl;
      } else {
        auto line = notification_line(note);
        if (line != last_line) std::cout << "  " << line << std::endl;
        last_line = line;
      }
      poll_now = poll_now || note.method == "events";
    }
    if (!poll_now) continue;
    next_poll = std::chrono::steady_clock::now() + 1s;
    auto st = c->call("procedure.status", json::object(), 10s);
    if (!st) {
      if (st.error() == Errc::aborted) continue;  // Ctrl-C while asking: handled above
      return report(o, st.error(), c->last_error_data());
    }
    bool running = field(*st, "running") == true;
    std::string st_session = text(field(*st, "session"));
    if (running || (st_session != "-" && st_session != session)) continue;
    for (;;) {  // what came before the outcome is printed before it
      auto late = c->next_notification(0ms);
      if (!late || !*late) break;
      if (o.json)
        std::cout << json{{"method", (*late)->method}, {"params", (*late)->params}}.dump()
                  << std::endl;
      else
        std::cout << "  " << notification_line(**late) << std::endl;
    }
    std::string outcome = text(field(*st, "outcome"));
    json final{{"session", session}, {"path", session_path}, {"outcome", outcome}};
    if (const auto& reason = field(*st, "reason"); !reason.is_null() && reason != "")
      final["reason"] = reason;
    if (o.json) {
      std::cout << final.dump() << std::endl;
    } else {
      std::cout << "outcome: " << outcome;
      if (final.contains("reason")) std::cout << " (" << text(final["reason"]) << ")";
      std::cout << "\nsession: " << session_path << std::endl;
    }
    return outcome == "pass" ? kOk : kRunFailed;
  }
}

int watch(const Options& o, const std::string& streams_csv) {
  std::vector<std::string> streams;
  std::size_t start = 0;
  while (start <= streams_csv.size()) {
    auto comma = streams_csv.find(',', start);
    auto s =
        streams_csv.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    if (!s.empty()) streams.push_back(s);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  if (streams.empty())
    return report(o, Error(Errc::invalid_argument,
                           "--streams is empty; give e.g. attitude,table,events,progress"));
  auto c = connect(o);
  if (!c) return report(o, c.error());
  auto sub = c->call("subscribe", {{"streams", streams}}, 5s);
  if (!sub) return report(o, sub.error(), c->last_error_data());
  if (!o.json)
    std::cerr << fmt::format("watching {} on {} (Ctrl-C to stop)\n", fmt::join(streams, ", "),
                             o.socket);
  SigintGuard guard;
  g_interrupted = false;
  c->set_interrupt(&g_interrupted);
  while (!g_interrupted) {
    auto n = c->next_notification(1s);
    if (!n) return report(o, n.error());
    if (!*n) continue;
    if (o.json)
      std::cout << json{{"method", (*n)->method}, {"params", (*n)->params}}.dump() << std::endl;
    else
      std::cout << clock_now() << ' ' << notification_line(**n) << std::endl;
  }
  return kOk;
}

int validate(const Options& o, const std::string& file, const std::vector<std::string>& sets,
             const std::string& config, bool ask_daemon) {
  auto overrides = parse_sets(sets);
  if (!overrides) return report(o, overrides.error());
  if (ask_daemon)
    return call_and_print(
        o, "procedure.validate", {{"path", absolute(file)}, {"set", to_json(*overrides)}}, 30,
        [&](const json& r) {
          std::cout << fmt::format("{}: valid ({}, {} steps; checked by rigd against its rig)\n",
                                   file, text(field(r, "name")), text(field(r, "steps")));
        });
  procedure::RigLimits limits;
  std::string against = "the default limits (pass --config RIG.yaml for a rig's own)";
  if (!config.empty()) {
    auto cfg = daemon::load_config(config);
    if (!cfg) return report(o, cfg.error().context("reading --config " + config));
    limits = cfg->rig_limits();
    against = config;
  }
  auto checked = procedure::validate_file(file, *overrides, limits);
  std::size_t steps = 0;
  std::string name;
  if (checked.procedure) {
    name = checked.procedure->name;
    steps = checked.procedure->setup.size() + checked.procedure->main.size() +
            checked.procedure->teardown.size();
  }
  if (o.json) {
    json out{{"valid", checked.ok()}, {"file", file}, {"limits", against}};
    if (checked.procedure) out["name"] = name, out["steps"] = steps;
    json errors = json::array();
    for (const auto& d : checked.diagnostics)
      errors.push_back({{"file", d.file}, {"line", d.line}, {"message", d.message}});
    out["errors"] = errors;
    std::cout << out.dump() << std::endl;
  } else if (checked.ok()) {
    std::cout << fmt::format("{}: valid ({}, {} steps; checked against {})\n", file, name, steps,
                             against);
  } else {
    for (const auto& d : checked.diagnostics)
      std::cerr << d.to_string() << '\n';
    std::cerr << fmt::format("{}: {} problem{}; nothing was run\n", file,
                             checked.diagnostics.size(),
                             checked.diagnostics.size() == 1 ? "" : "s");
  }
  return checked.ok() ? kOk : kBadInput;
}

// --- wiring ----------------------------------------------------------------------------------

/// Adds --socket, --json and --timeout to a subcommand.
void common(CLI::App* sub, const std::shared_ptr<Options>& o) {
  sub->add_option("--socket", o->socket,
                  "rigd's control socket (default: $RIGD_SOCKET, else "
                  "/run/rig/rigd.sock)");
  sub->add_flag("--json", o->json, "print the result as JSON (one object) for scripts");
  sub->add_option("--timeout", o->timeout_s, "seconds to wait for the answer")
      ->check(CLI::PositiveNumber);
}

std::shared_ptr<Options> g_options;  // the one Options the callbacks share

void on_run(CLI::App* sub, std::function<int()> fn) {
  sub->callback([fn = std::move(fn)] { g_options->status->exit_code = fn(); });
}

void simple(CLI::App& app, const std::shared_ptr<Options>& o, const char* name,
            const char* description, const char* method, const char* done_text,
            const char* example) {
  auto* sub = app.add_subcommand(name, description);
  common(sub, o);
  sub->footer(std::string("Example:\n  ") + example);
  on_run(sub, [o, method, done_text] {
    return call_and_print(*o, method, json::object(), 10,
                          [&](const json&) { std::cout << done_text << '\n'; });
  });
}

}  // namespace

void add_daemon_commands(CLI::App& app, CommandStatus& status) {
  auto o = std::make_shared<Options>();
  o->status = &status;
  g_options = o;
  if (const char* env = std::getenv("RIGD_SOCKET"); env && *env) o->socket = env;
  app.add_option("--socket", o->socket,
                 "rigd's control socket for the daemon commands (default /run/rig/rigd.sock; "
                 "env RIGD_SOCKET)");

  // status
  {
    auto* sub = app.add_subcommand("status",
                                   "Show the table, INS, power, supervisor, procedure "
                                   "and who owns motion");
    common(sub, o);
    sub->footer(
        "Examples:\n  rigctl status\n  rigctl status --json | jq .table.axes\n"
        "  RIGD_SOCKET=/tmp/rigd.sock rigctl status");
    on_run(sub, [o] { return call_and_print(*o, "status", json::object(), 10, print_status); });
  }

  // move
  {
    auto* sub = app.add_subcommand("move",
                                   "Move the table to a housing pose or to axis angles "
                                   "(takes motion ownership)");
    common(sub, o);
    auto pose = std::make_shared<std::string>();
    auto axes = std::make_shared<std::string>();
    auto speed = std::make_shared<double>(0);
    auto accel = std::make_shared<double>(0);
    auto no_wait = std::make_shared<bool>(false);
    auto* p = sub->add_option("--pose", *pose, "housing pose ROLL,PITCH,HEADING in degrees");
    auto* a = sub->add_option("--axes", *axes,
                              "axis angles INNER,MIDDLE,OUTER (or INNER,OUTER) "
                              "in degrees");
    p->excludes(a);
    sub->add_option("--speed", *speed, "axis speed in deg/s (default: the rig's)")
        ->check(CLI::PositiveNumber);
    sub->add_option("--accel", *accel, "axis acceleration in deg/s^2 (default: the rig's)")
        ->check(CLI::PositiveNumber);
    sub->add_flag("--no-wait", *no_wait, "return when the move started, not when in position");
    sub->footer(
        "--timeout S: the table must be in position within S seconds (default 120), else rigd\n"
        "stops it and the move fails. The drives must be on (rigctl enable on): a move never\n"
        "switches them on. A continuous axis takes the shortest way to its target and reads in\n"
        "(-180, 180]: --axes 0,0,350 turns the outer axis -10 deg and ends at -10; to turn the\n"
        "long way, move in steps (e.g. 0,0,120 then 0,0,240 then 0,0,350). The answer prints\n"
        "where the axes are.\n"
        "Examples:\n  rigctl move --pose 180,0,0\n  rigctl move --axes 0,90,0 --speed 10"
        "\n  rigctl move --axes 0,0,350 --speed 1 --timeout 400"
        "\n  rigctl move --pose 0,0,90 --no-wait && rigctl watch --streams table");
    on_run(sub, [=] {
      json params;
      if (pose->empty() == axes->empty())
        return report(*o, Error(Errc::invalid_argument,
                                "move needs --pose ROLL,PITCH,HEADING or --axes "
                                "INNER,MIDDLE,OUTER (INNER,OUTER on a 2-axis table)"));
      const bool is_pose = !pose->empty();
      auto target = table::target_from_text(
          is_pose ? table::TargetKind::pose : table::TargetKind::axes, is_pose ? *pose : *axes);
      if (!target) return report(*o, target.error().context(is_pose ? "--pose" : "--axes"));
      if (target->pose)
        params["pose"] = {{"roll", target->pose->roll_deg},
                          {"pitch", target->pose->pitch_deg},
                          {"heading", target->pose->heading_deg}};
      else if (std::count(axes->begin(), axes->end(), ',') == 1)
        params["axes"] = {{"inner", target->axes->inner_deg}, {"outer", target->axes->outer_deg}};
      else
        params["axes"] = {{"inner", target->axes->inner_deg},
                          {"middle", target->axes->middle_deg},
                          {"outer", target->axes->outer_deg}};
      if (*speed > 0) params["speed_dps"] = *speed;
      if (*accel > 0) params["accel_dps2"] = *accel;
      params["wait"] = !*no_wait;
      Options call = *o;
      if (o->timeout_s > 0 && !*no_wait) {
        // The move's own limit: rigd stops the table and answers the error, which is awaited a
        // little longer than the limit so that it arrives (and the table is not left moving).
        params["timeout_s"] = o->timeout_s;
        call.timeout_s = o->timeout_s + 10;
      }
      return call_and_print(call, "table.move", params, *no_wait ? 10 : 600, [&](const json& r) {
        if (*no_wait)
          std::cout << "moving to " << axes_line(field(r, "target")) << '\n';
        else
          std::cout << "in position: " << axes_line(field(r, "position")) << '\n';
      });
    });
  }

  // enable / power
  for (auto [name, method, what] : {std::tuple{"enable", "table.enable", "table drives"},
                                    std::tuple{"power", "ins.power", "INS power"}}) {
    auto* sub = app.add_subcommand(name, fmt::format("Switch the {} on or off (takes motion "
                                                     "ownership)",
                                                     what));
    common(sub, o);
    auto state = std::make_shared<std::string>();
    sub->add_option("state", *state, "on or off")->required()->check(CLI::IsMember({"on", "off"}));
    sub->footer(fmt::format("Examples:\n  rigctl {} on\n  rigctl {} off", name, name));
    on_run(sub, [o, state, method = std::string(method), what = std::string(what)] {
      return call_and_print(*o, method, {{"on", *state == "on"}}, 30,
                            [&](const json&) { std::cout << what << ' ' << *state << '\n'; });
    });
  }

  // rate
  {
    auto* sub = app.add_subcommand("rate",
                                   "Spin one axis at a constant rate (takes motion "
                                   "ownership)");
    common(sub, o);
    auto axis = std::make_shared<std::string>();
    auto dps = std::make_shared<double>(0);
    auto accel = std::make_shared<double>(0);
    sub->add_option("axis", *axis, "inner, middle or outer")
        ->required()
        ->check(CLI::IsMember({"inner", "middle", "outer"}));
    sub->add_option("dps", *dps, "rate in deg/s (signed)")->required();
    sub->add_option("--accel", *accel, "acceleration in deg/s^2")->check(CLI::PositiveNumber);
    sub->footer(
        "Examples:\n  rigctl rate inner 10\n  rigctl rate outer -5 --accel 2\n"
        "  rigctl hold inner      # back to holding position");
    on_run(sub, [=] {
      json params{{"axis", *axis}, {"rate_dps", *dps}};
      if (*accel > 0) params["accel_dps2"] = *accel;
      return call_and_print(*o, "table.rate", params, 30, [&](const json&) {
        std::cout << fmt::format("{} axis at {} deg/s\n", *axis, *dps);
      });
    });
  }

  // hold
  {
    auto* sub = app.add_subcommand("hold",
                                   "Hold position (one axis or all; takes motion "
                                   "ownership)");
    common(sub, o);
    auto axis = std::make_shared<std::string>();
    sub->add_option("axis", *axis, "inner, middle or outer (default: all)")
        ->check(CLI::IsMember({"inner", "middle", "outer"}));
    sub->footer("Examples:\n  rigctl hold\n  rigctl hold inner");
    on_run(sub, [=] {
      json params = json::object();
      if (!axis->empty()) params["axis"] = *axis;
      return call_and_print(*o, "table.hold", params, 30, [&](const json&) {
        std::cout << (axis->empty() ? std::string("holding") : "holding " + *axis) << '\n';
      });
    });
  }

  simple(app, o, "stop", "Controlled stop of the table (allowed to every client)", "table.stop",
         "stopped", "rigctl stop");
  simple(app, o, "fault-reset", "Reset the table's faults (takes motion ownership)",
         "table.fault_reset", "faults reset", "rigctl fault-reset && rigctl status");
  simple(app, o, "abort",
         "Abort the running procedure; its teardown still runs (allowed to "
         "every client)",
         "procedure.abort", "abort requested", "rigctl abort");
  simple(app, o, "release", "Give up motion ownership so another client may move the table",
         "release", "released", "rigctl release");

  // capture
  {
    auto* sub = app.add_subcommand("capture",
                                   "Average the INS attitude for a while at the "
                                   "current pose (takes motion ownership)");
    common(sub, o);
    auto duration = std::make_shared<double>(0);
    auto name = std::make_shared<std::string>();
    sub->add_option("--duration", *duration, "seconds to average")
        ->required()
        ->check(CLI::PositiveNumber);
    sub->add_option("--name", *name, "the capture's name");
    sub->footer(
        "Examples:\n  rigctl capture --duration 10\n"
        "  rigctl capture --duration 30 --name level --json > level.json");
    on_run(sub, [=] {
      json params{{"duration_s", *duration}};
      if (!name->empty()) params["name"] = *name;
      return call_and_print(*o, "capture", params, *duration + 60, [](const json& r) {
        std::cout << fmt::format("capture {}: mean {}\n", text(field(r, "name")),
                                 rpy(field(r, "mean_deg")));
        const json& sd = field(r, "std_deg");
        std::cout << fmt::format("  spread {} deg, std roll {} pitch {} yaw {} deg\n",
                                 num(field(r, "spread_deg"), 4), num(field(sd, "roll"), 4),
                                 num(field(sd, "pitch"), 4), num(field(sd, "yaw"), 4));
        std::cout << fmt::format("  {} samples, {} lost\n", text(field(r, "samples")),
                                 text(field(r, "lost")));
      });
    });
  }

  // run
  {
    auto* sub = app.add_subcommand("run",
                                   "Run a procedure on the rig, showing its progress, and "
                                   "print the outcome and the session");
    common(sub, o);
    auto file = std::make_shared<std::string>();
    auto sets = std::make_shared<std::vector<std::string>>();
    auto no_wait = std::make_shared<bool>(false);
    sub->add_option("file", *file, "the procedure (YAML)")->required();
    sub->add_option("--set", *sets, "override a parameter: name=value (repeatable)");
    sub->add_flag("--no-wait", *no_wait, "print the session and return at once");
    auto overdue = std::make_shared<std::string>();
    sub->add_option("--override-calibration-due", *overdue,
                    "REASON: run under supervision although the reference equipment is past its "
                    "calibration due date (recorded in the session and the results database)");
    sub->footer(
        "Ctrl-C aborts the run (teardown still runs); Ctrl-C again stops waiting.\n"
        "Exit status: 0 pass, 1 fail/aborted/error, 2 invalid procedure, 3 rig error.\n"
        "Examples:\n  rigctl run procedures/full-calibration.yaml\n"
        "  rigctl run procedures/level-reversal.yaml --set capture_s=3 --set repeats=2\n"
        "  rigctl run procedures/verify.yaml --no-wait --json | jq -r .session");
    on_run(sub, [=] { return run_procedure(*o, *file, *sets, *no_wait, *overdue); });
  }

  // validate
  {
    auto* sub = app.add_subcommand("validate",
                                   "Check a procedure completely without running it "
                                   "(offline: no daemon needed)");
    common(sub, o);
    auto file = std::make_shared<std::string>();
    auto sets = std::make_shared<std::vector<std::string>>();
    auto config = std::make_shared<std::string>();
    auto ask = std::make_shared<bool>(false);
    sub->add_option("file", *file, "the procedure (YAML)")->required();
    sub->add_option("--set", *sets, "override a parameter: name=value (repeatable)");
    sub->add_option("--config", *config,
                    "the rig configuration whose limits apply (default: "
                    "built-in limits)");
    sub->add_flag("--daemon", *ask, "ask the running rigd (procedure.validate) instead");
    sub->footer(
        "Exit status: 0 valid, 2 invalid (every problem printed as file:line).\n"
        "Examples:\n  rigctl validate procedures/full-calibration.yaml\n"
        "  rigctl validate procedures/x.yaml --config config/rig-sim.yaml --set capture_s=3"
        "\n  rigctl validate procedures/x.yaml --daemon");
    on_run(sub, [=] { return validate(*o, *file, *sets, *config, *ask); });
  }

  // sessions
  {
    auto* sub = app.add_subcommand("sessions", "List the recorded sessions, or show one");
    common(sub, o);
    sub->require_subcommand(0, 1);
    auto print_list = [](const json& r) {
      const json& list = field(r, "sessions");
      if (!list.is_array() || list.empty()) {
        std::cout << "no sessions\n";
        return;
      }
      std::cout << fmt::format("{:<24} {:<20} {:<24} {:<8} {}\n", "ID", "STARTED", "PROCEDURE",
                               "OUTCOME", "PATH");
      for (const auto& s : list)
        std::cout << fmt::format("{:<24} {:<20} {:<24} {:<8} {}\n", text(field(s, "id")),
                                 text(field(s, "started")), text(field(s, "procedure")),
                                 text(field(s, "outcome")), text(field(s, "path")));
    };
    auto* list = sub->add_subcommand("list", "List the sessions (the default)");
    common(list, o);
    list->footer(
        "Examples:\n  rigctl sessions\n  rigctl sessions list --json | jq '.sessions[].id'");
    on_run(list, [o, print_list] {
      return call_and_print(*o, "sessions.list", json::object(), 30, print_list);
    });
    auto* show = sub->add_subcommand("show", "Print one session's result");
    common(show, o);
    auto id = std::make_shared<std::string>();
    show->add_option("id", *id, "the session id (from `rigctl sessions`)")->required();
    show->footer("Example:\n  rigctl sessions show 20261213-010203-full-calibration");
    on_run(show, [o, id] {
      return call_and_print(*o, "sessions.show", {{"id", *id}}, 30, [](const json& r) {
        if (r.contains("outcome") || r.contains("procedure"))
          std::cout << fmt::format("procedure {}  outcome {}\n", text(field(r, "procedure")),
                                   text(field(r, "outcome")));
        std::cout << r.dump(2) << '\n';
      });
    });
    sub->footer("Examples:\n  rigctl sessions\n  rigctl sessions show ID");
    sub->callback([sub, o, print_list] {  // `rigctl sessions` alone lists them
      if (sub->get_subcommands().empty())
        o->status->exit_code = call_and_print(*o, "sessions.list", json::object(), 30, print_list);
    });
  }

  // watch
  {
    auto* sub = app.add_subcommand("watch", "Print the daemon's streams live until Ctrl-C");
    common(sub, o);
    auto streams = std::make_shared<std::string>("attitude,table,events,progress");
    sub->add_option("--streams", *streams, "comma-separated: attitude, table, events, progress")
        ->capture_default_str();
    sub->footer(
        "With --json: one JSON object per line ({method, params}).\n"
        "Examples:\n  rigctl watch\n  rigctl watch --streams attitude\n"
        "  rigctl watch --streams events --json | jq -c .params");
    on_run(sub, [o, streams] { return watch(*o, *streams); });
  }

  // ins
  {
    auto* sub = app.add_subcommand("ins", "The INS's compensation parameters");
    sub->require_subcommand(1);
    auto* params = sub->add_subcommand("parameters",
                                       "Show the INS's identity and its pending, "
                                       "active and stored compensation");
    common(params, o);
    params->footer("Example:\n  rigctl ins parameters");
    on_run(params, [o] {
      return call_and_print(*o, "ins.parameters", json::object(), 30, [](const json& r) {
        const json& id = field(r, "identity");
        std::cout << fmt::format("identity  vendor {} product {} revision {} serial {}\n",
                                 text(field(id, "vendor_id")), text(field(id, "product_code")),
                                 text(field(id, "revision")), text(field(id, "serial")));
        for (const char* set : {"pending", "active"}) {
          const json& s = field(r, set);
          std::cout << fmt::format("{:<9} roll {}  pitch {}  yaw {} deg, {}\n", set,
                                   num(field(s, "roll"), 4), num(field(s, "pitch"), 4),
                                   num(field(s, "yaw"), 4),
                                   yes_no(field(s, "enabled"), "enabled", "disabled"));
        }
        std::cout << fmt::format(
            "crc       stored {} expected {}{}\n", text(field(r, "stored_crc")),
            text(field(r, "expected_crc")),
            field(r, "stored_crc") == field(r, "expected_crc") ? " (match)" : " (MISMATCH)");
      });
    });
    auto* restore = sub->add_subcommand("restore",
                                        "Write back the compensation a session "
                                        "replaced (all-or-nothing, verified)");
    common(restore, o);
    auto session = std::make_shared<std::string>();
    auto override_limit = std::make_shared<std::string>();
    restore
        ->add_option("session", *session,
                     "the id of the session whose as-found set to restore (rigctl sessions)")
        ->required();
    restore->add_option("--override-limit", *override_limit,
                        "REASON: restore a set beyond the misalignment limit anyway (supervised; "
                        "the reason is recorded)");
    restore->footer(
        "The restore runs as a session of its own (listed by rigctl sessions): it powers the\n"
        "INS, writes the as-found set the session recorded before its first upload, reads it\n"
        "back, stores it, re-powers the INS and checks the active set and its CRC.\n"
        "Example:\n  rigctl ins restore 20261213T004725Z-full-calibration-12345678");
    on_run(restore, [o, session, override_limit] {
      json params = {{"session", *session}};
      if (!override_limit->empty()) params["override_limit"] = *override_limit;
      return call_and_print(*o, "ins.restore", params, 180, [](const json& r) {
        const json& s = field(r, "restored");
        std::cout << fmt::format(
            "restored roll {}  pitch {}  yaw {} deg ({}), stored CRC {}\n",
            num(field(s, "roll"), 6), num(field(s, "pitch"), 6), num(field(s, "yaw"), 6),
            field(s, "enabled") == true ? "enabled" : "disabled", text(field(r, "stored_crc")));
        std::cout << "session " << text(field(r, "session")) << '\n';
      });
    });
  }
}

}  // namespace rig::cli
