#include "rig/session/session.hpp"

#include <fcntl.h>
#include <openssl/evp.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <set>
#include <sstream>

#include "rig/base/json_input.hpp"
#include "rig/base/session_id.hpp"
#include "rig/base/shown_text.hpp"
#include "rig/base/text_file.hpp"
#include "rig/base/time_text.hpp"
#include "rig/session/session_record.hpp"

namespace rig::daemon {

namespace {

// The sessions directory's list of unfinished sessions: an empty file per session rigd started
// and has not finished.
constexpr const char* kUnfinished = ".running";

// A path relative to the session directory that stays inside it: not empty, not absolute, no
// ".." and no "." part (capture names and the like end up in file names).
bool inside_session(const fs::path& relative) {
  if (relative.empty() || relative.is_absolute()) return false;
  for (const auto& part : relative)
    if (part == ".." || part == "." || part.empty()) return false;
  return true;
}

Error errno_error(const std::string& what) {
  return Error(Errc::io, what + ": " + std::strerror(errno));
}

Result<void> fsync_dir(const fs::path& dir) {
  int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return errno_error("opening directory " + dir.string() + " to sync it");
  int rc = ::fsync(fd);
  ::close(fd);
  if (rc != 0) return errno_error("syncing directory " + dir.string());
  return ok();
}

Result<void> write_all(int fd, std::string_view data, const fs::path& path) {
  while (!data.empty()) {
    ssize_t n = ::write(fd, data.data(), data.size());
    if (n < 0) {
      if (errno == EINTR) continue;
      return errno_error("writing " + path.string());
    }
    data.remove_prefix(static_cast<std::size_t>(n));
  }
  return ok();
}

std::string compact_time(std::chrono::system_clock::time_point t) {
  return rig::time_text(std::chrono::system_clock::to_time_t(t), "%Y%m%dT%H%M%SZ");
}

std::string sanitize(std::string_view s) {
  std::string out;
  for (char c : s)
    out += (std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_') ? c : '_';
  return out.empty() ? "run" : out;
}

std::vector<fs::path> manifest_files(const fs::path& dir) {
  std::vector<fs::path> files;
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(dir, ec); !ec && it != fs::end(it);
       it.increment(ec)) {
    if (!it->is_regular_file()) continue;
    fs::path rel = fs::relative(it->path(), dir);
    std::string name = rel.string();
    if (name == "MANIFEST.sha256" || name == "running" || name.find(".tmp.") != std::string::npos)
      continue;
    files.push_back(rel);
  }
  std::sort(files.begin(), files.end());
  return files;
}

}  // namespace

std::string iso_time(std::chrono::system_clock::time_point t) {
  const auto ms = std::chrono::floor<std::chrono::milliseconds>(t.time_since_epoch()).count();
  // Floored, so that a moment before 1970 reads 23:59:59.999, not 00:00:00.-01.
  const auto s = ms >= 0 ? ms / 1000 : -((-ms + 999) / 1000);
  const std::string seconds = rig::time_text(static_cast<std::time_t>(s), "%Y-%m-%dT%H:%M:%S");
  char out[64];
  std::snprintf(out, sizeof out, "%s.%03dZ", seconds.c_str(), static_cast<int>(ms - s * 1000));
  return out;
}

Result<void> write_file_atomic(const fs::path& path, std::string_view content) {
  fs::path dir = path.parent_path().empty() ? fs::path(".") : path.parent_path();
  fs::path tmp = dir / (path.filename().string() + ".tmp." + std::to_string(::getpid()));
  int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return errno_error("creating " + tmp.string());
  auto written = write_all(fd, content, tmp);
  if (written && ::fsync(fd) != 0) written = errno_error("syncing " + tmp.string());
  ::close(fd);
  if (!written) {
    ::unlink(tmp.c_str());
    return written;
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    auto e = errno_error("renaming " + tmp.string() + " to " + path.string());
    ::unlink(tmp.c_str());
    return e;
  }
  return fsync_dir(dir);
}

Result<std::string> sha256_file(const fs::path& path) {
  auto file = InputFile::open(path, file_kind::session_data);
  if (!file) return file.error();
  std::unique_ptr<EVP_MD_CTX, decltype(&EVP_MD_CTX_free)> ctx(EVP_MD_CTX_new(), EVP_MD_CTX_free);
  if (!ctx || EVP_DigestInit_ex(ctx.get(), EVP_sha256(), nullptr) != 1)
    return Error(Errc::failed, "OpenSSL could not start a SHA-256 digest");
  char buf[65536];
  for (;;) {
    auto n = file->read(buf, sizeof buf);
    if (!n) return n.error();
    if (*n == 0) break;
    EVP_DigestUpdate(ctx.get(), buf, *n);
  }
  unsigned char md[EVP_MAX_MD_SIZE];
  unsigned int len = 0;
  EVP_DigestFinal_ex(ctx.get(), md, &len);
  static const char* hex = "0123456789abcdef";
  std::string out;
  for (unsigned i = 0; i < len; ++i) {
    out += hex[md[i] >> 4];
    out += hex[md[i] & 15];
  }
  return out;
}

Result<void> write_manifest(const fs::path& dir) {
  std::string manifest;
  for (const auto& rel : manifest_files(dir)) {
    auto h = sha256_file(dir / rel);
    if (!h) return h.error().context("writing the manifest of " + dir.string());
    manifest += *h + "  " + rel.string() + "\n";
  }
  return write_file_atomic(dir / "MANIFEST.sha256", manifest);
}

Result<void> verify_manifest(const fs::path& dir) {
  auto text = read_text_file(dir / "MANIFEST.sha256", file_kind::session_file);
  if (!text && text.error() == Errc::not_found)
    return Error(Errc::not_found,
                 (dir / "MANIFEST.sha256").string() + " is missing: the session was not finished");
  if (!text) return text.error();
  std::set<std::string> listed;
  std::vector<std::string> problems;
  std::istringstream in(*text);
  std::string line;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    if (line.size() < 67 || line.substr(64, 2) != "  ") {
      problems.push_back("MANIFEST.sha256:" + std::to_string(lineno) + ": not sha256sum format");
      continue;
    }
    std::string hash = line.substr(0, 64), rel = line.substr(66);
    // Only names inside the session: the manifest is outside input too.
    const fs::path name(rel);
    if (name.is_absolute() || rel.find('\0') != std::string::npos ||
        std::any_of(name.begin(), name.end(), [](const fs::path& p) { return p == ".."; })) {
      problems.push_back("MANIFEST.sha256:" + std::to_string(lineno) + ": names " +
                         shown_text(rel, 80) + ", outside the session");
      continue;
    }
    listed.insert(rel);
    auto h = sha256_file(dir / rel);
    if (!h && h.error() == Errc::not_found)
      problems.push_back(shown_text(rel, 80) + ": missing");
    else if (!h)
      problems.push_back(h.error().message());
    else if (*h != hash)
      problems.push_back(shown_text(rel, 80) + ": hash differs");
  }
  for (const auto& rel : manifest_files(dir))
    if (!listed.count(rel.string()))
      problems.push_back(shown_text(rel.string(), 80) + ": not in the manifest");
  if (problems.empty()) return ok();
  std::string msg = "session " + dir.string() + " does not match its manifest: ";
  for (std::size_t i = 0; i < problems.size() && i < 5; ++i)
    msg += (i ? "; " : "") + problems[i];
  if (problems.size() > 5) msg += "; and " + std::to_string(problems.size() - 5) + " more";
  return Error(Errc::failed, msg);
}

Result<std::unique_ptr<AppendLog>> AppendLog::open(const fs::path& path) {
  int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fd < 0) return errno_error("opening " + path.string());
  return std::unique_ptr<AppendLog>(new AppendLog(fd, path));
}

AppendLog::~AppendLog() {
  if (fd_ >= 0) {
    write_buffer();
    if (unsynced_) ::fsync(fd_);  // a finished session's logs are synced already
    ::close(fd_);
  }
}

void AppendLog::write_buffer() {
  if (buffer_.empty() || fd_ < 0 || error_) return;
  if (auto r = write_all(fd_, buffer_, path_); !r) error_ = r.error();
  buffer_.clear();
  unsynced_ = true;
}

void AppendLog::append(std::string_view text) {
  constexpr std::size_t kFlushBytes = 64 * 1024;
  constexpr auto kFlushAge = std::chrono::seconds(1);
  std::lock_guard lock(mutex_);
  if (fd_ < 0 || error_) return;
  const auto now = std::chrono::steady_clock::now();
  if (buffer_.empty()) {
    buffer_.reserve(kFlushBytes + 256);
    oldest_ = now;
  }
  buffer_.append(text);
  if (buffer_.size() >= kFlushBytes || now - oldest_ >= kFlushAge) write_buffer();
}

Result<void> AppendLog::flush() {
  std::lock_guard lock(mutex_);
  write_buffer();
  if (error_) return *error_;
  return ok();
}

Result<void> AppendLog::sync() {
  {
    std::lock_guard lock(mutex_);
    write_buffer();
    if (error_) return *error_;
    unsynced_ = false;  // what reaches the file after this is for the next sync
  }
  // The fsync without the lock (fd_ and path_ do not change until the destructor): the loop
  // goes on appending while another thread waits for the disk.
  if (fd_ >= 0 && ::fsync(fd_) != 0) return errno_error("syncing " + path_.string());
  return ok();
}

std::optional<Error> AppendLog::error() const {
  std::lock_guard lock(mutex_);
  return error_;
}

Result<std::unique_ptr<Session>> Session::create(const fs::path& sessions_dir,
                                                 std::string_view procedure, std::string_view tag,
                                                 std::chrono::system_clock::time_point started) {
  std::error_code ec;
  fs::create_directories(sessions_dir, ec);
  if (ec)
    return Error(Errc::io,
                 "creating the sessions directory " + sessions_dir.string() + ": " + ec.message());
  std::string base = compact_time(started) + "-" + sanitize(procedure) + "-" + sanitize(tag);
  std::unique_ptr<Session> s(new Session());
  for (int n = 1; n < 1000; ++n) {
    std::string id = n == 1 ? base : base + "-" + std::to_string(n);
    fs::path p = sessions_dir / id;
    if (fs::create_directory(p, ec)) {
      s->path_ = p;
      s->id_ = id;
      break;
    }
    if (ec) return Error(Errc::io, "creating session " + p.string() + ": " + ec.message());
  }
  if (s->path_.empty()) return Error(Errc::io, "no free session name for " + base);
  s->started_ = started;
  // Entered in the sessions directory's list of unfinished sessions before the marker, so that
  // a session with a marker is always in the list (see mark_interrupted_sessions).
  fs::create_directories(sessions_dir / kUnfinished, ec);
  if (ec)
    return Error(Errc::io,
                 "creating " + (sessions_dir / kUnfinished).string() + ": " + ec.message());
  if (auto r = write_file_atomic(sessions_dir / kUnfinished / s->id_, ""); !r) return r.error();
  nlohmann::json marker = {{"pid", ::getpid()}, {"started", iso_time(started)}};
  if (auto r = write_file_atomic(s->path_ / "running", marker.dump() + "\n"); !r) return r.error();
  return s;
}

Result<void> Session::write_file(const fs::path& relative, std::string_view content) const {
  if (!inside_session(relative))
    return Error(Errc::invalid_argument, "refused to write '" + relative.string() +
                                             "': a session's files stay inside its directory");
  fs::path p = path_ / relative;
  std::error_code ec;
  fs::create_directories(p.parent_path(), ec);
  if (ec) return Error(Errc::io, "creating " + p.parent_path().string() + ": " + ec.message());
  return write_file_atomic(p, content);
}

Result<void> Session::write_json(const fs::path& relative, const nlohmann::json& value) const {
  return write_file(relative, json_input::dump(value, 2) + "\n");
}

AppendLog& Session::log(const fs::path& relative) {
  std::lock_guard lock(logs_mutex_);
  auto& slot = logs_[relative];
  if (!slot && !inside_session(relative)) {
    open_errors_.push_back(
        Error(Errc::invalid_argument, "refused to log to '" + relative.string() +
                                          "': a session's files stay inside its directory"));
    slot = std::unique_ptr<AppendLog>(new AppendLog(-1, path_ / "refused.log"));
  }
  if (!slot) {
    std::error_code ec;
    fs::create_directories((path_ / relative).parent_path(), ec);
    auto opened = AppendLog::open(path_ / relative);
    if (opened) {
      slot = std::move(*opened);
    } else {
      open_errors_.push_back(opened.error());
      slot = std::unique_ptr<AppendLog>(new AppendLog(-1, path_ / relative));
    }
  }
  return *slot;
}

nlohmann::json Session::append_event(nlohmann::json event) {
  if (!event.contains("time")) event["time"] = iso_time(std::chrono::system_clock::now());
  auto& events = log("events.jsonl");
  events.append(event.dump() + "\n");
  (void)events.flush();  // rare, and what tells the story after a crash: never held back
  return event;
}

Result<void> Session::sync_logs() {
  // The logs are listed under the lock and synced without it: `log` and `append_event` on the
  // loop never wait for the disk (a log, once opened, lives as long as the session).
  std::vector<AppendLog*> logs;
  std::optional<Error> first;
  {
    std::lock_guard lock(logs_mutex_);
    if (!open_errors_.empty()) first = open_errors_.front();
    for (auto& [name, log] : logs_)
      logs.push_back(log.get());
  }
  for (auto* log : logs)
    if (auto r = log->sync(); !r && !first) first = r.error();
  if (first) return *first;
  return ok();
}

Result<void> Session::finish() {
  if (finished_) return ok();
  auto synced = sync_logs();
  std::error_code ec;
  fs::remove(path_ / "running", ec);
  fs::remove(path_.parent_path() / kUnfinished / id_, ec);
  auto manifest = write_manifest(path_);
  finished_ = true;
  if (!synced) return synced;
  return manifest;
}

SessionInfo read_session_info(const fs::path& session_dir) {
  SessionInfo info;
  info.id = session_dir.filename().string();
  info.path = session_dir;
  const auto& id = info.id;
  if (id.size() > 17 && id[8] == 'T' && id[15] == 'Z') {
    info.started = id.substr(0, 4) + "-" + id.substr(4, 2) + "-" + id.substr(6, 2) + "T" +
                   id.substr(9, 2) + ":" + id.substr(11, 2) + ":" + id.substr(13, 2) + "Z";
    auto rest = id.substr(17);
    auto dash = rest.rfind('-');
    info.procedure = dash == std::string::npos ? rest : rest.substr(0, dash);
  }
  std::error_code ec;
  if (fs::exists(session_dir / "running", ec)) {
    info.outcome = "running";
  } else if (fs::exists(session_dir / "interrupted", ec)) {
    info.outcome = "interrupted";
  } else {
    // A result.json that is missing, damaged or edited by hand lists as "unknown".
    if (auto j = json_input::read_file(session_dir / "result.json", file_kind::session_file)) {
      if (auto result = records::from_result_json(*j, "result.json")) {
        info.outcome = result->outcome;
        if (!result->procedure.empty()) info.procedure = result->procedure;
      }
    }
    if (info.outcome.empty()) info.outcome = "unknown";
  }
  return info;
}

namespace {

// The entries of `dir` named like sessions, sorted; with `directories`, only real directories
// (a session is a directory rigd made: a symlink to elsewhere is not read, as
// resolve_session_dir refuses it too), else the files of the list of unfinished sessions.
std::vector<std::string> session_ids_in(const fs::path& dir, bool directories) {
  std::vector<std::string> ids;
  std::error_code ec;
  for (auto it = fs::directory_iterator(dir, ec); !ec && it != fs::end(it); it.increment(ec)) {
    std::string name = it->path().filename().string();
    if (!check_session_id(name) || it->is_symlink(ec)) continue;
    if (directories ? it->is_directory(ec) : it->is_regular_file(ec))
      ids.push_back(std::move(name));
  }
  std::sort(ids.begin(), ids.end());
  return ids;
}

}  // namespace

std::vector<std::string> session_ids(const fs::path& sessions_dir) {
  return session_ids_in(sessions_dir, true);
}

std::vector<SessionInfo> list_sessions(const fs::path& sessions_dir) {
  std::vector<SessionInfo> out;
  for (const auto& id : session_ids(sessions_dir))
    out.push_back(read_session_info(sessions_dir / id));
  return out;
}

std::vector<fs::path> mark_interrupted_sessions(const fs::path& sessions_dir) {
  std::vector<fs::path> marked;
  // The sessions that may still have their marker: those in the list of unfinished sessions,
  // or (a sessions directory without the list: rigd kept none before 2026-12-24) every one.
  const fs::path unfinished = sessions_dir / kUnfinished;
  std::error_code ec;
  const bool listed = fs::is_directory(unfinished, ec);
  std::vector<std::string> candidates =
      listed ? session_ids_in(unfinished, false) : session_ids(sessions_dir);
  for (const auto& id : candidates) {
    SessionInfo info;  // (only its path: nothing else of the session is read)
    info.path = sessions_dir / id;
    const auto forget = [&] { fs::remove(unfinished / id, ec); };
    if (fs::is_symlink(info.path, ec) || !fs::exists(info.path / "running", ec)) {
      forget();  // finished (or gone) after it was listed
      continue;
    }
    if (auto marker = json_input::read_file(info.path / "running", file_kind::session_file);
        marker) {
      auto pid = json_input::Fields(*marker, "running").integer("pid", 1, 4194304);
      if (pid && *pid != ::getpid() && (::kill(static_cast<pid_t>(*pid), 0) == 0 || errno == EPERM))
        continue;
    }
    auto now = std::chrono::system_clock::now();
    std::string reason =
        "the daemon that ran this session stopped before it finished; it was not resumed";
    nlohmann::json note = {{"time", iso_time(now)}, {"reason", reason}};
    if (!write_file_atomic(info.path / "interrupted", note.dump(2) + "\n")) continue;
    {
      auto log = AppendLog::open(info.path / "events.jsonl");
      if (log) {
        (*log)->append(
            nlohmann::json(
                {{"time", iso_time(now)}, {"kind", "session_interrupted"}, {"message", reason}})
                .dump() +
            "\n");
        (void)(*log)->sync();
      }
    }
    fs::remove(info.path / "running", ec);
    forget();
    (void)write_manifest(info.path);
    marked.push_back(info.path);
  }
  if (!listed) fs::create_directories(unfinished, ec);  // from now on, the list is kept
  return marked;
}

namespace {

// A path's mtime in ns since the epoch; -1 when it cannot be read.
std::int64_t mtime_ns(const fs::path& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return -1;
  return static_cast<std::int64_t>(st.st_mtim.tv_sec) * 1000000000 + st.st_mtim.tv_nsec;
}

// An mtime old enough that a later change would show as a different one (the file system
// stamps times from a clock that advances in ticks of a few ms).
bool settled(std::int64_t mtime) {
  const auto now = std::chrono::duration_cast<std::chrono::nanoseconds>(
                       std::chrono::system_clock::now().time_since_epoch())
                       .count();
  return mtime >= 0 && now - mtime > std::int64_t{2000000000};
}

}  // namespace

Result<SessionPageRequest> session_page_request(const nlohmann::json& params) {
  SessionPageRequest out;
  if (!params.is_object()) return out;
  if (auto it = params.find("limit"); it != params.end()) {
    if (!it->is_number_integer() || it->get<std::int64_t>() < 1 ||
        it->get<std::int64_t>() > static_cast<std::int64_t>(kMaxSessionPage))
      return Error(Errc::invalid_argument, "parameter 'limit' must be an integer from 1 to " +
                                               std::to_string(kMaxSessionPage));
    out.limit = static_cast<std::size_t>(it->get<std::int64_t>());
  }
  if (auto it = params.find("before"); it != params.end()) {
    if (!it->is_string()) return Error(Errc::invalid_argument, "parameter 'before' must be text");
    out.before = it->get<std::string>();
    if (auto good = check_session_id(out.before); !good)
      return Error(Errc::invalid_argument, "parameter 'before': " + good.error().message());
  }
  return out;
}

nlohmann::json to_json(const SessionPage& page) {
  auto list = nlohmann::json::array();
  for (const auto& info : page.sessions)
    list.push_back({{"id", info.id},
                    {"path", info.path.string()},
                    {"procedure", info.procedure},
                    {"outcome", info.outcome},
                    {"started", info.started}});
  return {{"sessions", std::move(list)},
          {"total", page.total},
          {"older", page.older},
          {"more", !page.next_before.empty()},
          {"next_before",
           page.next_before.empty() ? nlohmann::json(nullptr) : nlohmann::json(page.next_before)}};
}

SessionIndex::SessionIndex(fs::path sessions_dir) : dir_(std::move(sessions_dir)) {}

void SessionIndex::refresh_ids() {
  const auto mtime = mtime_ns(dir_);
  if (mtime == dir_mtime_ns_ && dir_settled_ && mtime >= 0) return;
  ids_ = session_ids(dir_);
  dir_mtime_ns_ = mtime;
  dir_settled_ = settled(mtime);
  // Entries of sessions that are gone.
  for (auto it = entries_.begin(); it != entries_.end();)
    it = std::binary_search(ids_.begin(), ids_.end(), it->first) ? std::next(it)
                                                                 : entries_.erase(it);
}

const SessionInfo& SessionIndex::entry(const std::string& id) {
  const auto path = dir_ / id;
  const auto mtime = mtime_ns(path);
  auto it = entries_.find(id);
  if (it != entries_.end() && it->second.settled && it->second.mtime_ns == mtime)
    return it->second.info;
  Entry e{read_session_info(path), mtime, settled(mtime)};
  if (it == entries_.end())
    it = entries_.emplace(id, std::move(e)).first;
  else
    it->second = std::move(e);
  return it->second.info;
}

SessionPage SessionIndex::page(std::size_t limit, std::string_view before) {
  std::lock_guard lock(mutex_);
  refresh_ids();
  SessionPage out;
  out.total = ids_.size();
  const auto end = before.empty() ? ids_.end()
                                  : std::lower_bound(ids_.begin(), ids_.end(), before,
                                                     [](const std::string& id, std::string_view b) {
                                                       return std::string_view(id) < b;
                                                     });
  const auto count = std::min<std::size_t>(limit, static_cast<std::size_t>(end - ids_.begin()));
  const auto first = end - static_cast<std::ptrdiff_t>(count);
  for (auto it = first; it != end; ++it)
    out.sessions.push_back(entry(*it));
  out.older = static_cast<std::size_t>(first - ids_.begin());
  if (out.older > 0 && !out.sessions.empty()) out.next_before = out.sessions.front().id;
  return out;
}

std::optional<SessionInfo> SessionIndex::find(std::string_view id) {
  std::lock_guard lock(mutex_);
  refresh_ids();
  const auto it = std::lower_bound(ids_.begin(), ids_.end(), id);
  if (it == ids_.end() || *it != id) return std::nullopt;
  return entry(*it);
}

std::size_t SessionIndex::size() {
  std::lock_guard lock(mutex_);
  refresh_ids();
  return ids_.size();
}

}  // namespace rig::daemon
