#pragma once
// The INS's state as rigd knows it, and what drives it: the power relay's readings and rigd's
// own switching (so that a heartbeat lost after a power-off is expected, and an INS just
// switched on is booting, not silent), its NMT start and stop, its boot-ups, and the waits for
// a condition (booted, operational, aligned) or a boot-up after a re-power. Everything runs on
// the daemon's loop: the waits are timers, nothing blocks. The relay itself (its worker thread)
// and the CAN bus stay the daemon's; it tells the machine what they read.
//
// Worked example (what the daemon does):
//
//   rig::daemon::InsMachine ins(io, *ins_driver, {
//       .bus = "can0",
//       .bus_down = [&]() -> std::optional<std::string> { ... },  // nullopt while open
//       .can_check = "that can0 is up, ...",
//       .aborted = [&] { return runs.abort_reason_if_any(); },
//       .event = sink});
//   ins_driver->add_event_listener([&](const rig::ins::InsEvent& e) { ins.on_event(e); });
//   ins.switched(true, status_read_back);   // rigd switched the relay on: "booting" for 30 s
//   ins.state();                            // {"booting", "the INS was just switched on ...",
//   false} ins.start(true, Seconds(60), [](rig::Result<void> r) { /* aligned, or why not */ });
#include <boost/asio/io_context.hpp>
#include <chrono>
#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "drivers/ins/ins.hpp"
#include "drivers/power/power_switch.hpp"
#include "rig/base/result.hpp"
#include "rig/daemon/event_sink.hpp"
#include "rig/daemon/supervisor.hpp"
#include "rig/procedure/rig_ops.hpp"

namespace rig::daemon {

class InsMachine {
 public:
  using Answer = std::function<void(Result<void>)>;
  struct Options {
    std::string bus;  ///< the CAN bus's name, as messages say it
    /// Nothing while the bus is open; else why it is not ("" before its first attempt).
    std::function<std::optional<std::string>()> bus_down;
    std::string can_check;  ///< what to check when the bus is down
    /// The running procedure's abort reason once an abort is requested: a wait ends with it.
    std::function<std::optional<std::string>()> aborted;
    EventSink event;  ///< "ins" and "power" events
  };
  InsMachine(boost::asio::io_context& io, ins::Ins& ins, Options options);

  /// What the INS is doing, in the operator's words: `word` is one of off, booting,
  /// pre-operational, stopped, silent, not streaming, not aligned, ready; `detail` says what to
  /// do when it is not ready. A manual capture is refused with it unless `ready`.
  ///   auto s = ins.state();  // {"pre-operational", "it does not stream attitude: ...", false}
  struct State {
    std::string word;
    std::string detail;
    bool ready = false;
  };
  State state() const;

  /// The relay answered a poll with `status` (rigd did not switch it).
  ///   ins.relay_read({.on = false});  // state() is now "off"
  void relay_read(const power::PowerStatus& status);
  /// The relay did not answer: what it last said no longer counts.
  void relay_unreachable();
  /// rigd switched the INS on or off, and the relay then read `status`: until the next boot-up
  /// (at most 30 s) a silent INS is booting; after an off a heartbeat loss is expected.
  ///   ins.switched(false, {.on = false});  // emits "power: INS power off"
  void switched(bool on, const power::PowerStatus& status);
  /// An event of the INS driver: counts boot-ups and says what a heartbeat loss means (expected
  /// after rigd switched the power off or with the relay known off, a warning otherwise).
  void on_event(const ins::InsEvent& event);

  std::uint64_t boot_ups() const { return boot_ups_; }
  bool relay_connected() const { return relay_connected_; }
  /// The status answer's `power` object, without `unreachable` (the daemon's to add):
  ///   {"connected": true, "state": "active", "on": true, "power_good": true, ...}
  nlohmann::json power_json() const;

  /// Answers `done` once `condition` holds (starting a pre-operational INS for operational or
  /// aligned, at most once a second), or Errc::timeout saying the node state, or Errc::aborted.
  void wait(procedure::InsCondition condition, procedure::Seconds timeout, Answer done);
  /// Sends NMT start (refused while the relay is known off) and waits until operational, or
  /// aligned with `aligned`.
  void start(bool aligned, procedure::Seconds timeout, Answer done);
  /// Sends NMT enter-pre-operational and answers once the heartbeat says so (within 5 s).
  void stop(Answer done);
  /// Answers once a boot-up newer than `boots_before` (a boot_ups() value) came, or
  /// Errc::timeout: the re-power's wait.
  ///   const auto before = ins.boot_ups();  /* switch off, then on */
  ///   ins.wait_boot(before, Seconds(20), done);
  void wait_boot(std::uint64_t boots_before, procedure::Seconds timeout, Answer done);

 private:
  bool known_off() const { return power_status_ && relay_connected_ && !power_status_->on; }
  /// Runs `check` now and every `period` until it answers true.
  void poll(std::chrono::milliseconds period, std::function<bool()> check);

  boost::asio::io_context& io_;
  ins::Ins& ins_;
  Options options_;
  bool relay_connected_ = false;
  DeviceState relay_state_ = DeviceState::configured;
  std::optional<power::PowerStatus> power_status_;
  bool power_off_intended_ = false;  ///< switched off by rigd (heartbeat loss expected)
  /// When rigd last switched the INS on, and the boot-ups counted then.
  std::optional<std::chrono::steady_clock::time_point> powered_on_at_;
  std::uint64_t boot_ups_at_power_on_ = 0;
  std::uint64_t boot_ups_ = 0;
};

}  // namespace rig::daemon
