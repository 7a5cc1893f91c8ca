// rigctl status and rigctl watch: what the rig is doing, once or as it happens.
#include <fmt/format.h>

#include <iostream>
#include <optional>

#include "rig/cli/daemon_client.hpp"

namespace rig::cli::daemon_cli {

namespace {

using namespace std::chrono_literals;

bool no_fault(const json& f) {
  if (f.is_null() || f == false || f == 0) return true;
  return f.is_string() &&
         (f.get<std::string>().empty() || f.get<std::string>().rfind("no fault", 0) == 0);
}

void print_status(const json& s) {
  std::cout << "rigd " << text(field(s, "version")) << '\n';
  const json& t = field(s, "table");
  if (field(t, "present") == false) {
    std::cout << "table      none (table: none in rigd's configuration: a bench without a "
                 "table; procedures on manual fixtures run)\n";
  } else if (field(t, "connected") == true) {
    std::cout << fmt::format(
        "table      connected, {}, drives {}, interlock {}, e-stop {}, {}\n",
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
  } else {
    std::cout << fmt::format(
        "table      NOT connected{}; interlock, e-stop, drives and axes "
        "unknown\n",
        unreachable_text(field(t, "unreachable")));
  }
  const json& ins = field(s, "ins");
  std::string ins_line =
      field(ins, "state").is_string() ? text(field(ins, "state")) : text(field(ins, "node_state"));
  if (field(ins, "aligned").is_boolean())
    ins_line += ", " + yes_no(field(ins, "aligned"), "aligned", "not aligned") + ", " +
                yes_no(field(ins, "compensated"), "compensated", "not compensated");
  ins_line += ", node " + text(field(ins, "node_state")) + ", last sample " +
              (field(ins, "last_sample_age_s").is_number()
                   ? num(field(ins, "last_sample_age_s"), 2) + " s ago"
                   : std::string("never"));
  std::cout << "ins        " << ins_line << '\n';
  if (field(ins, "attitude_deg").is_object())
    std::cout << "  attitude " << rpy(field(ins, "attitude_deg")) << '\n';
  else if (field(ins, "last_attitude_deg").is_object())
    std::cout << "  last attitude " << rpy(field(ins, "last_attitude_deg")) << " (not current)\n";
  if (field(ins, "hint").is_string()) std::cout << "  " << text(field(ins, "hint")) << '\n';
  if (const auto& can = field(ins, "can"); field(can, "unreachable").is_object())
    std::cout << fmt::format("  CAN bus {} unreachable{}\n", text(field(can, "bus")),
                             unreachable_text(field(can, "unreachable")));
  const json& p = field(s, "power");
  if (field(p, "connected") == false)
    std::cout << fmt::format("power      relay NOT reachable{}; INS power unknown\n",
                             unreachable_text(field(p, "unreachable")));
  else
    std::cout << fmt::format(
        "power      {}, power good {}, load {} mA\n", yes_no(field(p, "on"), "on", "off"),
        yes_no(field(p, "power_good"), "yes", "no"), num(field(p, "load_current_ma"), 0));
  const json& sup = field(s, "supervisor");
  std::string refusal = field(sup, "refusal").is_string() && !field(sup, "refusal").empty() &&
                                field(sup, "refusal") != ""
                            ? " (" + text(field(sup, "refusal")) + ")"
                            : "";
  std::cout << fmt::format(
      "supervisor motion {}{}; last stop: {}\n",
      yes_no(field(sup, "motion_allowed"), "allowed", "NOT allowed"), refusal,
      field(sup, "last_stop_reason").is_null() ? "none" : text(field(sup, "last_stop_reason")));
  const json& proc = field(s, "procedure");
  const bool running = proc.is_object() && field(proc, "running") != false;
  if (running)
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
    std::cout << fmt::format("motion     owned by client {} ({}, pid {}, uid {}) since {}{}\n",
                             text(field(owner, "client")), text(field(owner, "name")),
                             text(field(owner, "pid")), text(field(owner, "uid")),
                             text(field(owner, "since")),
                             running ? ", and the procedure holds the rig" : "");
  else if (running)
    std::cout << fmt::format("motion     held by procedure {} (rigctl abort to take over)\n",
                             text(field(proc, "name")));
  else
    std::cout << "motion     free\n";
  if (const json& r = field(s, "results"); r.is_object()) {
    const json& reachable = field(r, "reachable");
    const std::string state = reachable == true ? "reachable"
                              : reachable == false
                                  ? "NOT reachable (" + text(field(r, "last_error")) + ")"
                                  : "not tried yet";
    std::cout << fmt::format("results    {} {}, {}; {} session(s) queued to record\n",
                             text(field(r, "backend")), text(field(r, "database")), state,
                             text(field(r, "queued")));
  }
}

int status_command(const Options& o, const NoArgs&) {
  return call_and_print(o, "status", json::object(), 10, print_status);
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
  // --timeout S: watch for S seconds, then stop (exit 0).
  const auto until =
      o.timeout_s > 0 ? std::optional(std::chrono::steady_clock::now() + timeout_or(o, o.timeout_s))
                      : std::nullopt;
  while (!g_interrupted) {
    auto wait = std::chrono::milliseconds(1000);
    if (until) {
      auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          *until - std::chrono::steady_clock::now());
      if (left.count() <= 0) break;
      wait = std::min(wait, left);
    }
    auto n = c->next_notification(wait);
    if (!n) return report(o, n.error());
    if (!*n) continue;
    if (o.json)
      std::cout << json{{"method", (*n)->method}, {"params", (*n)->params}}.dump() << std::endl;
    else
      std::cout << clock_now() << ' ' << notification_line(**n) << std::endl;
  }
  return kOk;
}

struct WatchArgs {
  std::string streams = "attitude,table,events,progress";
};

void watch_options(CLI::App& sub, WatchArgs& a) {
  sub.add_option("--streams", a.streams, "comma-separated: attitude, table, events, progress")
      ->capture_default_str();
}

int watch_command(const Options& o, const WatchArgs& a) {
  return watch(o, a.streams);
}

}  // namespace

std::vector<Command> status_commands() {
  return {
      {"status",
       "Show the table, INS, power, supervisor, procedure "
       "and who owns motion",
       "Examples:\n  rigctl status\n  rigctl status --json | jq .table.axes\n"
       "  RIGD_SOCKET=/tmp/rigd.sock rigctl status",
       bind(status_command)},
      {"watch", "Print the daemon's streams live until Ctrl-C",
       "--timeout S: stop after S seconds (exit 0). With --json: one JSON object per line\n"
       "({method, params}).\n"
       "Examples:\n  rigctl watch\n  rigctl watch --streams attitude --timeout 2\n"
       "  rigctl watch --streams events --json | jq -c .params",
       bind(watch_options, watch_command)},
  };
}

}  // namespace rig::cli::daemon_cli
