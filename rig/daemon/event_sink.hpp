#pragma once
// How a part of the daemon reports what happened: a kind ("ins", "capture", ...), a message a
// person can act on, and how much it matters to whoever reads rigd's log. The daemon's
// `Daemon::event` is the one sink: it logs the event, publishes it on the API `events` stream
// and appends it to the recording session. A component gets the sink at construction and never
// logs or publishes itself.
//
//   rig::daemon::EventSink sink = [](const std::string& kind, const std::string& message,
//                                    rig::daemon::Severity s) { /* log, publish, record */ };
//   sink("ins", "INS power on", rig::daemon::Severity::info);
#include <functional>
#include <string>

namespace rig::daemon {

/// How much an event matters to whoever reads rigd's log (the API stream carries them all).
enum class Severity { info, warn, error };

using EventSink =
    std::function<void(const std::string& kind, const std::string& message, Severity severity)>;

}  // namespace rig::daemon
