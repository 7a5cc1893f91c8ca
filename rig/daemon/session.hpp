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
  /// (the directory is created if needed; a clash adds "-2", "-3", ...).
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
  /// Ends the session: syncs the logs, removes the `running` marker, writes the manifest last.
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

/// The sessions under `sessions_dir`, oldest first.
std::vector<SessionInfo> list_sessions(const fs::path& sessions_dir);

/// At daemon start: every session still marked `running` whose process is gone is marked
/// interrupted (an `interrupted` file with the time and reason, an event, and a manifest). It is
/// never resumed: the table is not moved on its behalf. Returns the sessions it marked.
std::vector<fs::path> mark_interrupted_sessions(const fs::path& sessions_dir);

/// "2026-12-13T00:47:25.123Z"
std::string iso_time(std::chrono::system_clock::time_point t);

}  // namespace rig::daemon
