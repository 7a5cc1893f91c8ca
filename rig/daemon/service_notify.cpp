#include "rig/daemon/service_notify.hpp"

#include <systemd/sd-daemon.h>

#include <cstdlib>

#include "rig/daemon/daemon.hpp"

namespace rig::daemon {

using json = nlohmann::json;

namespace {

std::string text(const json& j, const char* key) {
  auto it = j.find(key);
  return it != j.end() && it->is_string() ? it->get<std::string>() : std::string();
}

bool flag(const json& j, const char* key, bool otherwise) {
  auto it = j.find(key);
  return it != j.end() && it->is_boolean() ? it->get<bool>() : otherwise;
}

// "main/3 capture roll180" -> the step's number over the whole run (setup, main, teardown).
std::size_t overall_index(const std::string& step, const procedure::Procedure& p) {
  auto slash = step.find('/');
  if (slash == std::string::npos) return 0;
  std::string phase = step.substr(0, slash);
  std::size_t index = std::strtoul(step.c_str() + slash + 1, nullptr, 10);
  if (phase == "setup") return index;
  if (phase == "main") return p.setup.size() + index;
  if (phase == "teardown") return p.setup.size() + p.main.size() + index;
  return 0;
}

}  // namespace

std::string service_status(const json& status, const json& procedure, std::size_t steps) {
  if (flag(procedure, "running", false)) {
    std::string s = "running " + text(procedure, "name");
    std::string step = text(procedure, "step");
    if (steps > 0 && !step.empty()) {
      s += " step " + std::to_string(procedure.value("index", std::size_t{0})) + "/" +
           std::to_string(steps) + " (" + step + ")";
    } else if (!step.empty()) {
      s += " step " + step;
    }
    return s;
  }
  const json table = status.value("table", json::object());
  const json supervisor = status.value("supervisor", json::object());
  std::string reason = text(supervisor, "last_stop_reason");
  if (!flag(table, "present", true)) return "idle (no table)";  // table: none
  if (!flag(table, "connected", false))
    return "stopped: the table is not connected" + (reason.empty() ? "" : " (" + reason + ")");
  if (flag(table, "fault", false) || !flag(table, "estop_ok", true) ||
      !flag(table, "interlock_closed", true)) {
    if (reason.empty()) reason = text(supervisor, "refusal");
    return "stopped: " + (reason.empty() ? std::string("table fault") : reason);
  }
  return "idle";
}

ServiceNotifier::ServiceNotifier(boost::asio::io_context& io, const Daemon& daemon)
    : io_(io), daemon_(daemon), timer_(io) {
  const char* socket = std::getenv("NOTIFY_SOCKET");
  enabled_ = socket != nullptr && *socket != '\0';
  std::uint64_t usec = 0;
  if (enabled_ && sd_watchdog_enabled(0, &usec) > 0) watchdog_ = std::chrono::microseconds(usec);
}

ServiceNotifier::~ServiceNotifier() {
  timer_.cancel();
}

void ServiceNotifier::send(const std::string& message) {
  if (enabled_) sd_notify(0, message.c_str());
}

void ServiceNotifier::ready() {
  if (!enabled_) return;
  last_status_ = "";
  tick();
}

void ServiceNotifier::stopping(const std::string& why) {
  if (!enabled_ || stopping_) return;
  stopping_ = true;
  timer_.cancel();
  send("STOPPING=1\nSTATUS=stopping: " + why);
}

void ServiceNotifier::tick() {
  if (stopping_) return;
  json procedure = daemon_.runs().status_json();
  std::size_t steps = 0;
  if (const auto* p = daemon_.runs().procedure()) {
    steps = p->setup.size() + p->main.size() + p->teardown.size();
    procedure["index"] = overall_index(text(procedure, "step"), *p);
  }
  std::string status = service_status(daemon_.status_json(), procedure, steps);
  std::string message;
  if (last_status_.empty()) message = "READY=1\n";
  if (status != last_status_) message += "STATUS=" + status + "\n";
  auto now = std::chrono::steady_clock::now();
  if (watchdog_.count() > 0 && now - last_ping_ >= watchdog_ / 2) {
    message += "WATCHDOG=1\n";
    last_ping_ = now;
  }
  last_status_ = status;
  if (!message.empty()) send(message);

  // Status changes are seen within a quarter second; the watchdog is pinged at half its time.
  std::chrono::microseconds period = std::chrono::milliseconds(250);
  if (watchdog_.count() > 0) period = std::min(period, watchdog_ / 2);
  timer_.expires_after(period);
  timer_.async_wait([this](const boost::system::error_code& ec) {
    if (!ec) tick();
  });
}

}  // namespace rig::daemon
