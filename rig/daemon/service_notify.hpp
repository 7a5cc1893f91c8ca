#pragma once
// rigd under systemd (Type=notify): tells the service manager when the daemon is ready, what
// the rig is doing, that the event loop is alive, and that it is stopping. Uses libsystemd's
// sd_notify; without NOTIFY_SOCKET (rigd started by hand, from a test) every call does nothing.
//
//   READY=1     once the devices are configured and the control socket listens (`ready()`)
//   STATUS=...  "idle", "running full-calibration step 5/23 (main/3 capture roll180)",
//               "stopped: <reason>" (the table stopped for a fault, a lost link, an e-stop)
//   WATCHDOG=1  from a timer on the daemon's loop, at half of WATCHDOG_USEC: a hung loop stops
//               pinging and systemd restarts rigd (the table's own watchdog has stopped it)
//   STOPPING=1  when SIGTERM/SIGINT arrives (`stopping()`)
//
// Worked example (rigd's main):
//
//   rig::daemon::ServiceNotifier notifier(io, daemon);
//   daemon.start();             // API listening, devices configured
//   notifier.ready();           // READY=1, STATUS=idle, starts the status/watchdog timer
//   ...                         // on SIGTERM: notifier.stopping(); daemon.shutdown(...)
#include <boost/asio/io_context.hpp>
#include <boost/asio/steady_timer.hpp>
#include <chrono>
#include <nlohmann/json.hpp>
#include <string>

namespace rig::daemon {

class Daemon;

/// The STATUS= text for the daemon's `status` and `procedure.status` answers and, while a
/// procedure runs, its step count (`steps`, 0 when unknown):
///   service_status({{"table", {{"connected", true}}}}, {{"running", false}}, 0) == "idle"
std::string service_status(const nlohmann::json& status, const nlohmann::json& procedure,
                           std::size_t steps);

class ServiceNotifier {
 public:
  ServiceNotifier(boost::asio::io_context& io, const Daemon& daemon);
  ~ServiceNotifier();

  /// True when a service manager listens (NOTIFY_SOCKET is set).
  bool enabled() const { return enabled_; }
  /// The watchdog interval systemd asked for (WATCHDOG_USEC), zero when none.
  std::chrono::microseconds watchdog() const { return watchdog_; }
  /// READY=1 with the first STATUS=; starts the timer that sends STATUS= changes and WATCHDOG=1.
  void ready();
  /// STOPPING=1 with STATUS=stopping: <why>; stops the timer.
  void stopping(const std::string& why);

 private:
  void tick();
  void send(const std::string& message);

  boost::asio::io_context& io_;
  const Daemon& daemon_;
  boost::asio::steady_timer timer_;
  bool enabled_ = false;
  bool stopping_ = false;
  std::chrono::microseconds watchdog_{0};
  std::chrono::steady_clock::time_point last_ping_{};
  std::string last_status_;
};

}  // namespace rig::daemon
