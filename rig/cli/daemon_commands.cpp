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
#include "rig/base/install_paths.hpp"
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
  const bool listed = data.is_object() && data.contains("errors") && data["errors"].is_array();
  // The message of an invalid procedure lists its problems too: each is printed once, below.
  const std::string& message = e.message();
  std::cerr << "rigctl: " << (listed ? message.substr(0, message.find('\n')) : message) << '\n';
  if (listed)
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
  if (!v.is_boolean()) return "unknown";  // not read: nothing is guessed
  return v.get<bool>() ? yes : no;
}

/// " since 2026-12-19T18:00:00Z (42 s): connect: Connection refused" for a device rigd cannot
/// reach, "" for one it can.
std::string unreachable_text(const json& u) {
  if (!u.is_object()) return "";
  return fmt::format(" since {} ({:.0f} s): {}", text(field(u, "since")),
                     field(u, "for_s").is_number() ? field(u, "for_s").get<double>() : 0.0,
                     text(field(u, "error")));
}

/// "1 step", "3 steps".
std::string plural(const json& count, const std::string& noun) {
  return text(count) + " " + noun + (count == 1 ? "" : "s");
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
  if (field(t, "connected") == true) {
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

/// The computes and estimates of a run (result.json's methods), which one is final, the
/// misalignment, the uploads and the verification: what `run` and `sessions show` print.
void print_results(const json& r) {
  const json& methods = field(r, "methods");
  const std::string final_name = field(r, "final").is_string() ? text(field(r, "final")) : "";
  if (methods.is_object() && !methods.empty()) {
    std::cout << "results (misalignment, deg; - not observable by the method):\n";
    for (auto it = methods.begin(); it != methods.end(); ++it) {
      const json& m = field(*it, "misalignment_deg");
      std::cout << fmt::format("  {:<14} {:<24} roll {:>8}  pitch {:>8}  yaw {:>8}{}\n", it.key(),
                               text(field(*it, "method")), num(field(m, "roll"), 4),
                               num(field(m, "pitch"), 4), num(field(m, "yaw"), 4),
                               it.key() == final_name ? "  <- final" : "");
    }
  } else {
    std::cout << "results: none computed\n";
  }
  const json& mis = field(r, "misalignment_deg");
  if (mis.is_object())
    std::cout << fmt::format(
        "misalignment: roll {}  pitch {}  yaw {} deg (from {}{})\n", num(field(mis, "roll"), 4),
        num(field(mis, "pitch"), 4), num(field(mis, "yaw"), 4), final_name,
        field(r, "misalignment_complete") == false ? "; not every axis is observable by it" : "");
  else
    std::cout << "misalignment: not determined\n";
  if (const json& ups = field(r, "uploads"); ups.is_array())
    for (const auto& u : ups)
      std::cout << fmt::format("upload {}: {}{}\n",
                               field(u, "from") == "(disable)"
                                   ? std::string("of the neutral set (compensation disabled)")
                                   : "from " + text(field(u, "from")),
                               field(u, "pass") == true ? "stored and verified" : "NOT done",
                               field(u, "crc").is_string() ? ", CRC " + text(field(u, "crc")) : "");
  if (const json& v = field(r, "verify"); v.is_object() && field(v, "pass").is_boolean())
    std::cout << "verify: " << (field(v, "pass") == true ? "pass" : "FAIL") << '\n';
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

// A procedure file as given, else the installed one of that name (share/rig/procedures/), so
// `rigctl run procedures/full-calibration.yaml` works from any directory on an installed rig;
// else the name as given, which rigd takes in its first procedure directory.
std::string absolute(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) {
    std::filesystem::path name(path);
    if (auto installed = find_installed(name)) return installed->string();
    if (auto installed = find_installed(std::filesystem::path("procedures") / name.filename()))
      return installed->string();
    return path;
  }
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
  (o.json ? std::cerr : std::cout)
      << fmt::format("session {}\n  {}\n", session, session_path) << std::flush;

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
      // With --json stdout carries the one outcome object; the progress goes to stderr.
      auto& out = o.json ? std::cerr : std::cout;
      auto line = notification_line(note);
      if (line != last_line) out << "  " << line << std::endl;
      last_line = line;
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
      (o.json ? std::cerr : std::cout) << "  " << notification_line(**late) << std::endl;
    }
    std::string outcome = text(field(*st, "outcome"));
    json final{{"session", session}, {"path", session_path}, {"outcome", outcome}};
    if (const auto& reason = field(*st, "reason"); !reason.is_null() && reason != "")
      final["reason"] = reason;
    // The run's results, as its result.json records them.
    auto shown = c->call("sessions.show", {{"id", session}}, 10s);
    const json result = shown ? *shown : json::object();
    for (const char* key : {"misalignment_deg", "misalignment_complete", "final", "methods",
                            "comparison_deg", "verify"})
      final[key] = field(result, key);
    final["uploads"] = json::array();
    if (field(result, "uploads").is_array())
      for (const auto& u : result["uploads"])
        final["uploads"].push_back(
            {{"from", field(u, "from")}, {"pass", field(u, "pass")}, {"crc", field(u, "crc")}});
    if (o.json) {
      std::cout << final.dump() << std::endl;
    } else {
      std::cout << "outcome: " << outcome;
      if (final.contains("reason")) std::cout << " (" << text(final["reason"]) << ")";
      std::cout << '\n';
      print_results(final);
      std::cout << "session: " << session_path << std::endl;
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

int validate(const Options& o, const std::string& file, const std::vector<std::string>& sets,
             const std::string& config, bool ask_daemon) {
  auto overrides = parse_sets(sets);
  if (!overrides) return report(o, overrides.error());
  if (ask_daemon) {
    // The same shape as the offline check: {valid, file, limits, name?, steps?, errors}.
    auto c = connect(o);
    if (!c) return report(o, c.error());
    auto r = c->call("procedure.validate", {{"path", absolute(file)}, {"set", to_json(*overrides)}},
                     timeout_or(o, 30));
    const json data = r ? json(nullptr) : c->last_error_data();
    const bool invalid = !r && field(data, "errors").is_array();
    if (!r && !invalid) return report(o, r.error(), data);
    json out{{"valid", r.ok()}, {"file", file}, {"limits", "rigd's configuration"}};
    if (r) out["name"] = field(*r, "name"), out["steps"] = field(*r, "steps");
    out["errors"] = invalid ? data["errors"] : json::array();
    if (o.json) {
      std::cout << out.dump() << std::endl;
    } else if (r) {
      std::cout << fmt::format("{}: valid ({}, {}; checked by rigd against its rig)\n", file,
                               text(field(*r, "name")), plural(field(*r, "steps"), "step"));
    } else {
      for (const auto& d : data["errors"])
        std::cerr << text(field(d, "file")) << ':' << text(field(d, "line")) << ": "
                  << text(field(d, "message")) << '\n';
      std::cerr << fmt::format("{}: {}; nothing was run\n", file,
                               plural(json(data["errors"].size()), "problem"));
    }
    return r ? kOk : kBadInput;
  }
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
    std::cout << fmt::format("{}: valid ({}, {}; checked against {})\n", file, name,
                             plural(json(steps), "step"), against);
  } else {
    for (const auto& d : checked.diagnostics)
      std::cerr << d.to_string() << '\n';
    std::cerr << fmt::format("{}: {}; nothing was run\n", file,
                             plural(json(checked.diagnostics.size()), "problem"));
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
  app.add_option("--timeout", o->timeout_s,
                 "seconds to wait for the daemon's answer (each command has its own default; "
                 "watch: how long to watch)")
      ->check(CLI::PositiveNumber);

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
      return call_and_print(*o, method, {{"on", *state == "on"}}, 30, [&](const json&) {
        std::cout << what << ' ' << *state << '\n';
        if (method == "ins.power" && *state == "on")
          std::cout << "the INS boots into pre-operational (no attitude yet); start it with "
                       "`rigctl ins start --until aligned`\n";
      });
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
        "Prints the progress, then the outcome, every compute and estimate (the final one\n"
        "marked), the misalignment, the uploads and the session. With --json stdout is one\n"
        "object {session, path, outcome, reason?, misalignment_deg, misalignment_complete,\n"
        "final, methods, comparison_deg, verify, uploads} and the progress goes to stderr.\n"
        "Ctrl-C aborts the run (teardown still runs); Ctrl-C again stops waiting.\n"
        "Exit status: 0 pass, 1 fail/aborted/error, 2 invalid procedure, 3 rig error.\n"
        "Examples:\n  rigctl run procedures/full-calibration.yaml\n"
        "  rigctl run procedures/method2-level-reversal.yaml --set capture_s=3 --set "
        "settle_spread_deg=0.02\n"
        "  rigctl run procedures/method2-level-reversal.yaml --json | jq .misalignment_deg\n"
        "  rigctl run procedures/verify-only.yaml --no-wait --json | jq -r .session");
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
        "  rigctl validate procedures/method1-rate-table.yaml --config config/rig-sim.yaml "
        "--set capture_s=3\n"
        "  rigctl validate procedures/verify-only.yaml --daemon --json");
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
      // Each column as wide as its widest cell, so that the columns line up.
      const char* keys[] = {"id", "started", "procedure", "outcome"};
      std::size_t width[] = {2, 7, 9, 7};
      for (const auto& s : list)
        for (int k = 0; k < 4; ++k)
          width[k] = std::max(width[k], text(field(s, keys[k])).size());
      auto row = [&](const std::string& a, const std::string& b, const std::string& c,
                     const std::string& d, const std::string& e) {
        std::cout << fmt::format("{:<{}}  {:<{}}  {:<{}}  {:<{}}  {}\n", a, width[0], b, width[1],
                                 c, width[2], d, width[3], e);
      };
      row("ID", "STARTED", "PROCEDURE", "OUTCOME", "PATH");
      for (const auto& s : list)
        row(text(field(s, "id")), text(field(s, "started")), text(field(s, "procedure")),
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
    show->footer(
        "--json prints the session's result.json (for a run that did not finish, what it left).\n"
        "Example:\n  rigctl sessions show 20261213T004725Z-full-calibration-12345678");
    on_run(show, [o, id] {
      return call_and_print(*o, "sessions.show", {{"id", *id}}, 30, [id](const json& r) {
        std::cout << fmt::format("session    {}\nprocedure  {}\noutcome    {}{}\n", *id,
                                 text(field(r, "procedure")), text(field(r, "outcome")),
                                 field(r, "reason").is_string() && field(r, "reason") != ""
                                     ? " (" + text(field(r, "reason")) + ")"
                                     : "");
        if (field(r, "started").is_string())
          std::cout << "started    " << text(field(r, "started")) << '\n';
        if (field(r, "finished").is_string())
          std::cout << "finished   " << text(field(r, "finished")) << '\n';
        if (const json& note = field(r, "interrupted"); note.is_object())
          std::cout << "interrupted " << text(field(note, "time")) << ": "
                    << text(field(note, "reason")) << '\n';
        if (field(r, "methods").is_object()) print_results(r);
        if (field(r, "path").is_string())
          std::cout << "path       " << text(field(r, "path")) << '\n';
      });
    });
    sub->footer(
        "Examples:\n  rigctl sessions\n"
        "  rigctl sessions show 20261213T004725Z-full-calibration-12345678");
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
        "--timeout S: stop after S seconds (exit 0). With --json: one JSON object per line\n"
        "({method, params}).\n"
        "Examples:\n  rigctl watch\n  rigctl watch --streams attitude --timeout 2\n"
        "  rigctl watch --streams events --json | jq -c .params");
    on_run(sub, [o, streams] { return watch(*o, *streams); });
  }

  // ins
  {
    auto* sub = app.add_subcommand("ins",
                                   "The INS: start or stop its attitude stream, its "
                                   "compensation parameters, restore a session's set");
    sub->require_subcommand(1);
    auto* start = sub->add_subcommand("start",
                                      "Start the INS's attitude stream (NMT start) and wait "
                                      "until it is operational, or aligned (takes motion "
                                      "ownership)");
    common(start, o);
    auto until = std::make_shared<std::string>("operational");
    start->add_option("--until", *until, "operational or aligned")
        ->check(CLI::IsMember({"operational", "aligned"}))
        ->capture_default_str();
    start->footer(
        "After `rigctl power on` the INS boots into pre-operational and sends no attitude; a\n"
        "capture needs it started and aligned. --timeout S: how long to wait (default 60).\n"
        "Examples:\n  rigctl power on && rigctl ins start --until aligned\n"
        "  rigctl ins start --json");
    on_run(start, [o, until] {
      json params{{"until", *until}};
      if (o->timeout_s > 0) params["timeout_s"] = o->timeout_s;
      Options call = *o;
      call.timeout_s = (o->timeout_s > 0 ? o->timeout_s : 60) + 10;
      return call_and_print(call, "ins.start", params, 70, [](const json& r) {
        std::cout << "INS " << text(field(r, "state")) << " (node " << text(field(r, "node_state"))
                  << ")\n";
      });
    });
    auto* stop = sub->add_subcommand("stop",
                                     "Stop the INS's attitude stream (NMT pre-operational; "
                                     "parameters stay readable; takes motion ownership)");
    common(stop, o);
    stop->footer("Example:\n  rigctl ins stop && rigctl status");
    on_run(stop, [o] {
      return call_and_print(*o, "ins.stop", json::object(), 10, [](const json& r) {
        std::cout << "INS " << text(field(r, "state")) << " (node " << text(field(r, "node_state"))
                  << ")\n";
      });
    });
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
