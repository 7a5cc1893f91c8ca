#pragma once
// The results database: one row per finished session (the session id is the key) with its
// method results, uploads, verification checks and the estimates of the sensors' own errors
// (one row per estimated parameter), under a schema that is migrated in numbered steps
// (schema_version holds the steps applied). The same SQL serves SQLite and PostgreSQL.
//
// Worked example:
//
//   auto store = rig::records::Store::open(*rig::records::parse_target("results.sqlite"));
//   if (!store) return store.error();   // unreachable, or a migration failed
//   store->record(rec);                  // one transaction; recording again replaces, never
//                                        // duplicates
//   auto rows = store->history(12345);   // newest first
//   auto drift = rig::records::drift(*rows);   // oldest first, one entry per later calibration
//   (*rows)[0].imu_estimates[0].parameters[0].value;   // 152.125 (accel_bias_x, ug)
#include <memory>
#include <optional>
#include <vector>

#include "rig/records/database.hpp"
#include "rig/records/session_record.hpp"

namespace rig::records {

/// The schema version this build writes and reads (the number of migration steps).
int schema_version();

class Store {
 public:
  /// Connects and applies the migrations this database lacks (each step in its transaction).
  static Result<Store> open(const Target& target);

  /// Records a session in one transaction (replacing an earlier record of the same id).
  Result<void> record(const SessionRecord& r);
  bool contains(const std::string& session_id);
  /// Every recorded session of `serial` (all sessions when empty), newest first.
  Result<std::vector<SessionRecord>> history(std::optional<std::int64_t> serial);
  bool healthy() const { return db_ && db_->healthy(); }
  const Target& target() const { return target_; }

 private:
  Store(std::unique_ptr<Database> db, Target target)
      : db_(std::move(db)), target_(std::move(target)) {}
  Result<void> migrate();
  Result<std::vector<ImuEstimate>> imu_estimates_of_session(const std::string& session_id);
  std::unique_ptr<Database> db_;
  Target target_;
};

/// How far the misalignment measured by a calibration moved from the set the previous one left
/// in the INS (its as-left), per axis, against the expanded (k = 2) combined uncertainty of the
/// two measurements.
struct Drift {
  std::string session, previous_session;
  std::string started;
  Axes measured_deg;         ///< this session's result
  Axes previous_left_deg;    ///< the previous session's as-left set
  Axes drift_deg;            ///< measured - previous as-left
  Axes bound_deg;            ///< 2 * sqrt(u_this^2 + u_previous^2)
  bool flagged = false;      ///< some axis beyond its bound
  bool set_changed = false;  ///< the as-found set differs from the previous as-left
};

/// From a unit's history (any order): each session with a result, compared with the latest
/// earlier session that left a set in the INS. Oldest first.
std::vector<Drift> drift(std::vector<SessionRecord> history);

}  // namespace rig::records
