#pragma once
// Records finished sessions in the results database (rig/records) without ever losing one:
// `submit` first writes the session into a queue on disk (<sessions>/.records-queue/<id>), then
// a worker thread records it in one transaction and removes it from the queue. While the
// database is unreachable the queue waits and is retried every few seconds; a rigd that stops
// finds its queue again at start. The session id is the database's key, so a session recorded
// and then retried (a crash between the commit and the removal) is not recorded twice.
//
// Worked example (what rigd does):
//
//   Recorder recorder({.target = cfg.results_target(), .queue_dir = cfg.sessions_dir /
//                      ".records-queue"});
//   recorder.submit(session->path());   // after the session's manifest is written
//   // later, `rigctl history 12345` shows it
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <filesystem>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <thread>

#include "rig/base/result.hpp"
#include "rig/records/session_record.hpp"
#include "rig/records/store.hpp"

namespace rig::daemon {

/// Reads a finished session's record from its directory. Its manifest must hold (the session
/// directory is the source of truth; a session that does not match it is not recorded).
///   load_session_record(dir);  // Errc::failed "…: does not match its manifest: ..."
Result<records::SessionRecord> load_session_record(const std::filesystem::path& dir);

class Recorder {
 public:
  struct Options {
    records::Target target;
    std::filesystem::path queue_dir;
    std::chrono::milliseconds retry{2000};  ///< between attempts while the database is away
  };
  explicit Recorder(Options options);
  ~Recorder();  ///< stops the worker; what is still queued stays on disk for the next start
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

  /// Queues a finished session (on disk first) and wakes the worker.
  Result<void> submit(const std::filesystem::path& session_dir);
  /// Sessions waiting to be recorded, as the worker last counted them plus those submitted
  /// since (status asks for it every time: it never lists the queue directory).
  std::size_t queued() const;
  /// The results database as `status` reports it, as of the recorder's last attempt (one at
  /// start, then one per queued session):
  ///   {"backend": "sqlite", "database": "/var/lib/rig/sessions/results.sqlite",
  ///    "reachable": false, "last_error": "results database ...: unable to open ...",
  ///    "checked": "2026-12-19T23:01:02.345Z", "queued": 1}
  /// `database` never holds a password; `reachable` and `checked` are null before the first
  /// attempt, `last_error` is null while the database is reachable.
  nlohmann::json status_json() const;

 private:
  void work();
  Options options_;
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  bool stop_ = false;
  bool kick_ = false;
  std::size_t queued_ = 0;       ///< the worker's count of the queue directory, kept up to date
  std::uint64_t submitted_ = 0;  ///< submits so far
  std::uint64_t submitted() const;
  void set_queued(std::size_t listed, std::uint64_t submitted_before);
  void count_recorded();
  std::optional<bool> reachable_;  ///< at the last attempt
  std::string last_error_, checked_;
  void note_attempt(const Result<void>& outcome);
  std::thread worker_;
};

}  // namespace rig::daemon
