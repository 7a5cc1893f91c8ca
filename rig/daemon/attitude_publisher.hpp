#pragma once
// The attitude publisher: what pushes the rig's live state to the API's stream subscribers (a
// rigctl `watch`, the dashboard over its WebSocket): every INS attitude sample on `attitude`,
// the table's axes at each table status on `table`, and each capture's summary on `captures`.
// A notification is built only when a client takes it (api::Server::wants: a client at
// max_rate_hz skips most samples), and an attitude sample is written straight into a reused
// buffer: the same fields and values as iso_time and fmt's "{}" give, non-finite angles as
// null, no allocation per sample (the INS streams at up to 200 Hz). Loop thread only.
//
// Worked example:
//
//   rig::daemon::AttitudePublisher publisher(server);   // the streams are the server's
//   ins.add_sample_listener([&](const rig::ins::AttitudeSample& s) { publisher.sample(s); });
//   publisher.table([&] { return supervisor.status(); });   // read only when someone listens
//   publisher.attitude_text(s);
//   // {"time":"2026-12-19T22:40:41.250Z","roll":1.5,"pitch":0,"heading":90,"status":3,
//   //  "counter":7,"aligned":true,"compensated":true}
#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "drivers/ins/ins.hpp"
#include "drivers/table/rate_table.hpp"
#include "rig/api/server.hpp"

namespace rig::daemon {

class AttitudePublisher {
 public:
  explicit AttitudePublisher(api::Server& server) : server_(server) {}

  /// The sample on `attitude`, when a client takes it now.
  void sample(const ins::AttitudeSample& s);
  /// The table's axes, drives and interlock on `table`; `status` is read only when a client
  /// takes it (nothing without a status: the table is not connected).
  void table(const std::function<std::optional<table::TableStatus>()>& status);
  /// A capture's summary (procedure::to_json of its result) on `captures`.
  void capture(const nlohmann::json& summary);

  /// The `attitude` notification's params for `s`, as JSON text (valid until the next call).
  const std::string& attitude_text(const ins::AttitudeSample& s);

 private:
  api::Server& server_;
  std::string text_;  ///< reused for each notification
  // The sample's time stamp up to the second, formatted once a second.
  std::int64_t second_ = 0;
  std::string second_text_;  ///< "2026-12-19T22:40:41"
};

}  // namespace rig::daemon
