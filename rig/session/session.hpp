#pragma once
// A session: the directory that records one procedure run so that it can be audited and
// recomputed from its files alone (docs/sessions.md describes the layout).
//
//   <sessions>/20261213T004725Z-full-calibration-12345678/
//     running            marker while the run is in progress (pid, start time)
//     procedure.yaml     config.yaml     version.txt     ins.dbc     ins.eds
//     can.log            modbus.log      events.jsonl          (append-only raw logs)
//     captures/<name>.csv  captures/<name>.json
//     result.json        report.md       report.html     MANIFEST.sha256 (written last)
//
// Files other than the raw logs are written atomically: a temporary file in the same directory,
// fsync, rename, fsync of the directory. A reader therefore sees the old file or the new one,
// never half of one. Raw logs are only appended and are fsynced at the end of each capture and
// at the end of the run. Raw data is never rewritten. Raw logs are buffered in memory (a write(2)
// per CAN frame cost a quarter of the daemon's CPU at 40k frames/s): a clean end loses nothing,
// a crash loses at most the last second of each log (events.jsonl is written at once).
//
// Worked example:
//
//   auto s = rig::daemon::Session::create("/var/lib/rig/sessions", "full-calibration", "12345678",
//                                         std::chrono::system_clock::now());
//   if (!s) return fail(s.error());
//   (*s)->write_file("procedure.yaml", procedure_text);
//   (*s)->log("can.log").append("(1700000000.000100) vcan0 190#0102\n");
//   (*s)->append_event({{"kind", "procedure_started"}, {"message", "full-calibration"}});
//   (*s)->write_json("result.json", result);
//   (*s)->finish();                      // syncs the logs, removes `running`, writes the manifest
//   rig::daemon::verify_manifest((*s)->path());   // ok: every file hashes as listed
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "rig/base/result.hpp"

namespace rig::daemon {

namespace fs = std::filesystem;

/// Writes `content` to `path` atomically (temp file in the same directory, fsync, rename, fsync
/// of the directory).
///   write_file_atomic("/s/result.json", "{}\n");   // /s/result.json is "{}\n" or untouched
Result<void> write_file_atomic(const fs::path& path, std::string_view content);

/// SHA-256 of a file as lowercase hex (OpenSSL EVP).
///   sha256_file("empty")  // "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855"
Result<std::string> sha256_file(const fs::path& path);

/// Writes `MANIFEST.sha256` of every regular file under `dir` (except the manifest itself and
/// the `running` marker), in `sha256sum` format ("<hex>  <relative path>"), sorted by path.
Result<void> write_manifest(const fs::path& dir);

/// Checks a session's manifest: every listed file exists and hashes as listed, and no file is
/// missing from the list. The error message names the first files that differ.
///   verify_manifest(dir);   // ok, or Errc::failed "captures/a.csv: hash differs; ..."
Result<void> verify_manifest(const fs::path& dir);

/// A raw log in a session: appended line by line from any thread, fsynced on `sync()`.
/// Appends are buffered: the text reaches the file once 64 KiB are pending or the oldest pending
/// text is a second old (both checked on append), on `flush()`, `sync()` and destruction.
///   auto log = AppendLog::open(dir / "can.log");
///   (*log)->append("(1700000000.000100) vcan0 190#0102\n");   // in memory
///   (*log)->flush();                                            // in the file (not fsynced)
class AppendLog {
 public:
  static Result<std::unique_ptr<AppendLog>> open(const fs::path& path);
  ~AppendLog();
  AppendLog(const AppendLog&) = delete;
  AppendLog& operator=(const AppendLog&) = delete;

  /// Appends `text` as is (callers end lines with '\n'). Errors are remembered: see `error()`.
  void append(std::string_view text);
  /// Writes what is buffered to the file (no fsync).
  Result<void> flush();
  /// Flushes and fsyncs the file.
  Result<void> sync();
  /// The first write error, if any happened (a full disk must not pass silently).
  std::optional<Error> error() const;

 private:
  friend class Session;
  explicit AppendLog(int fd, fs::path path) : fd_(fd), path_(std::move(path)) {}
  void write_buffer();  // with mutex_ held
  mutable std::mutex mutex_;
  int fd_ = -1;
  fs::path path_;
  std::string buffer_;
  std::chrono::steady_clock::time_point oldest_{};  // when buffer_ got its first text
  bool unsynced_ = false;                           // written to the file since the last sync began
  std::optional<Error> error_;
};

/// One entry of `list_sessions`.
struct SessionInfo {
  std::string id;  ///< the directory name
  fs::path path;
  std::string procedure;
  std::string outcome;  ///< "running", "interrupted", or result.json's outcome ("pass", ...)
  std::string started;  ///< ISO 8601 UTC, from the directory name
};

class Session {
 public:
  /// Creates `<sessions_dir>/<YYYYmmddTHHMMSSZ>-<procedure>-<tag>` with its `running` marker
  /// (the directory is created if needed; a clash adds "-2", "-3", ...), entered first in the
  /// list of unfinished sessions `<sessions_dir>/.running/<id>`.
  static Result<std::unique_ptr<Session>> create(const fs::path& sessions_dir,
                                                 std::string_view procedure, std::string_view tag,
                                                 std::chrono::system_clock::time_point started);

  const fs::path& path() const { return path_; }
  const std::string& id() const { return id_; }
  std::chrono::system_clock::time_point started() const { return started_; }

  /// Atomic write of a file relative to the session (sub-directories are created).
  Result<void> write_file(const fs::path& relative, std::string_view content) const;
  Result<void> write_json(const fs::path& relative, const nlohmann::json& value) const;

  /// The append-only log `relative` (opened on first use; the same object on later calls).
  /// If it cannot be opened the error is recorded and appends are dropped; `finish` reports it.
  AppendLog& log(const fs::path& relative);
  /// Appends one JSON line to events.jsonl (adds "time" if missing) and returns the event.
  nlohmann::json append_event(nlohmann::json event);

  /// Fsyncs every raw log (end of a capture, end of the run).
  Result<void> sync_logs();
  /// Ends the session: syncs the logs, removes the `running` marker (and the session from the
  /// list of unfinished sessions), writes the manifest last.
  /// Returns the first error of any log or of the manifest.
  Result<void> finish();
  bool finished() const { return finished_; }

 private:
  Session() = default;
  fs::path path_;
  std::string id_;
  std::chrono::system_clock::time_point started_;
  std::mutex logs_mutex_;
  std::map<fs::path, std::unique_ptr<AppendLog>> logs_;
  std::vector<Error> open_errors_;
  bool finished_ = false;
};

/// What one session directory says of itself: its id and start time (from the name), and its
/// outcome ("running" while the marker is there, "interrupted", result.json's outcome, or
/// "unknown" when that is missing or damaged) and procedure (result.json's, else from the name).
/// Reads at most result.json.
///   read_session_info(dir / "20261213T004725Z-full-calibration-12345678").outcome  // "pass"
SessionInfo read_session_info(const fs::path& session_dir);

/// The sessions under `sessions_dir`, oldest first: every directory read (an offline tool's
/// full scan, `rigctl history --reindex`). rigd pages through a SessionIndex instead.
std::vector<SessionInfo> list_sessions(const fs::path& sessions_dir);

/// The ids of the session directories under `sessions_dir`, oldest first, from the directory's
/// listing alone (no file inside a session is opened).
std::vector<std::string> session_ids(const fs::path& sessions_dir);

/// At daemon start: every session still marked `running` whose process is gone is marked
/// interrupted (an `interrupted` file with the time and reason, an event, and a manifest). It is
/// never resumed: the table is not moved on its behalf. Returns the sessions it marked.
/// It looks only at the sessions in `<sessions>/.running/`, the list of unfinished sessions
/// (Session::create enters a session there before its marker, finish() takes it out), so a start
/// costs what the unfinished sessions do, not what the directory holds. A directory without the
/// list (kept since 2026-12-24) has every session looked at once, and the list then begins.
std::vector<fs::path> mark_interrupted_sessions(const fs::path& sessions_dir);

/// One page of sessions.
struct SessionPage {
  std::vector<SessionInfo> sessions;  ///< oldest first, at most the limit asked for
  std::size_t total = 0;              ///< sessions in the directory
  std::size_t older = 0;              ///< sessions older than the page's first
  /// The id to pass as `before` for the page of older sessions; empty when there are none.
  std::string next_before;
};

/// sessions.list's page: `limit` sessions (default kDefaultSessionPage, at most
/// kMaxSessionPage), older than the session id `before` if given.
inline constexpr std::size_t kDefaultSessionPage = 50;
inline constexpr std::size_t kMaxSessionPage = 1000;
struct SessionPageRequest {
  std::size_t limit = kDefaultSessionPage;
  std::string before;  ///< empty: the latest
};
/// The page asked for by sessions.list's params {limit?, before?} (the method's schema checked
/// their types and bounds): `before` must have the form of a session id (it need not exist).
///   session_page_request({{"limit", 10}})          // {10, ""}
///   session_page_request({{"before", "../etc"}})   // Errc::invalid_argument "parameter
///                                                  //  'before': '../etc' is not a session id..."
Result<SessionPageRequest> session_page_request(const nlohmann::json& params);
/// A page as sessions.list answers it:
///   {"sessions": [{"id", "path", "procedure", "outcome", "started"}, ...],   (oldest first)
///    "total": 5000, "older": 4950, "more": true,
///    "next_before": "20261213T004725Z-..."}          (null when there are no older ones)
nlohmann::json to_json(const SessionPage& page);

/// The sessions of a directory as rigd lists them, a page at a time, at the cost of the page
/// and not of the directory (a lab's directory holds thousands of sessions; the dashboard asks
/// every 2 s). In memory: the ids, from the directory's listing, read again only when the
/// directory's mtime changes (a session created or removed); and what each session says of
/// itself (read_session_info), read when a page first shows it and again when its own
/// directory's mtime changes (a run finishing removes `running` and writes result.json: both
/// change it). A page costs one stat of the sessions directory and one of each session on it.
/// An mtime within the last 2 s is not trusted (the file system's clock is coarse, a change in
/// the same tick would not show): such an entry is read again next time. Thread-safe: any
/// thread may ask (rigd answers off its event loop); nothing of the loop is inside.
///
///   SessionIndex index("/var/lib/rig/sessions");
///   auto page = index.page(50, "");               // the latest 50, oldest first
///   auto older = index.page(50, page.next_before);  // the 50 before them
///   index.find("20261213T004725Z-full-calibration-12345678");  // one, or nullopt
class SessionIndex {
 public:
  explicit SessionIndex(fs::path sessions_dir);
  SessionIndex(const SessionIndex&) = delete;
  SessionIndex& operator=(const SessionIndex&) = delete;

  /// The latest `limit` sessions whose id sorts before `before` (all sessions when it is
  /// empty), oldest first. Ids begin with their UTC start time, so id order is start order.
  SessionPage page(std::size_t limit, std::string_view before);
  /// The session `id`, if the directory holds it.
  std::optional<SessionInfo> find(std::string_view id);
  /// How many sessions the directory holds.
  std::size_t size();

 private:
  struct Entry {
    SessionInfo info;
    std::int64_t mtime_ns = 0;
    bool settled = false;  ///< the mtime was old enough to trust when it was read
  };
  void refresh_ids();                               // with mutex_ held
  const SessionInfo& entry(const std::string& id);  // with mutex_ held

  const fs::path dir_;
  std::mutex mutex_;
  std::vector<std::string> ids_;  ///< sorted
  std::map<std::string, Entry, std::less<>> entries_;
  std::int64_t dir_mtime_ns_ = -1;
  bool dir_settled_ = false;
};

/// "2026-12-13T00:47:25.123Z"
std::string iso_time(std::chrono::system_clock::time_point t);

}  // namespace rig::daemon
