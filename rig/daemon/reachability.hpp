#pragma once
// Whether a device (the table, the relay, the CAN bus) can be reached, and since when not: what
// the `status` answer shows as `unreachable`, and the words of the events. The first failure is
// worth a warning that says what to check; a retry that fails again only a debug line; the
// device back says how long it was gone. Loop thread only.
//
// Worked example (the relay's poll):
//
//   rig::daemon::Reachability relay;
//   if (auto warn = relay.failed("INS power relay", "timeout", "its cable"))
//     event("relay", *warn, Severity::warn);  // "INS power relay unreachable: timeout; check
//                                             //  its cable (rigd keeps retrying)"
//   relay.failed("INS power relay", "timeout", "its cable");  // nothing: still unreachable
//   event("relay", relay.reached("INS power relay connected"));
//   // "INS power relay connected (unreachable since 2026-12-25T12:00:00.000Z)"
//   relay.to_json();  // null: reachable
#include <chrono>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

namespace rig::daemon {

class Reachability {
 public:
  /// `device` failed with `error`: the warning to emit on the first failure (what to `check`),
  /// nothing on a retry.
  std::optional<std::string> failed(const std::string& device, const std::string& error,
                                    const std::string& check);
  /// The link was lost with `error` (since now unless already down), without a message.
  void lost(const std::string& error);
  /// Reachable again: `message`, with since when it was not when it was not.
  std::string reached(const std::string& message);
  /// Reachable, without a message (the table's link restored).
  void clear() { *this = Reachability{}; }

  bool down() const { return since_.has_value(); }
  /// The last error ("" when none yet).
  const std::string& error() const { return error_; }
  /// {since, for_s, error}, or null when reachable.
  nlohmann::json to_json() const;

 private:
  std::string error_;
  std::optional<std::chrono::system_clock::time_point> since_;
};

}  // namespace rig::daemon
