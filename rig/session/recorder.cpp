#include "rig/session/recorder.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <optional>

#include "rig/base/json_input.hpp"
#include "rig/base/session_id.hpp"
#include "rig/base/text_file.hpp"
#include "rig/session/session.hpp"
#include "rig/session/session_record.hpp"

namespace rig::daemon {

namespace fs = std::filesystem;

Result<records::SessionRecord> load_session_record(const fs::path& dir) {
  const std::string id = dir.filename().string();
  if (auto good = check_session_id(id); !good) return good.error();
  if (fs::exists(dir / "running"))
    return Error(Errc::busy, dir.string() + ": the session is still running");
  if (auto intact = verify_manifest(dir); !intact)
    return Error(Errc::failed, dir.string() +
                                   ": does not match its manifest, so it is not "
                                   "recorded: " +
                                   intact.error().message());
  auto manifest = read_text_file(dir / "MANIFEST.sha256", file_kind::session_file);
  if (!manifest) return manifest.error();
  auto digest = sha256_file(dir / "MANIFEST.sha256");
  if (!digest) return digest.error();
  auto version = read_text_file(dir / "version.txt", file_kind::session_file);
  std::string result;
  if (fs::exists(dir / "result.json")) {
    auto text = read_text_file(dir / "result.json", file_kind::session_file);
    if (!text) return text.error();
    result = *text;
  }
  std::string run_start;  // run.json: what the run started with (rigd writes it at start)
  if (result.empty() && fs::exists(dir / "run.json")) {
    auto text = read_text_file(dir / "run.json", file_kind::session_file);
    if (!text) return text.error();
    run_start = *text;
  }
  auto rec = records::parse_session(id, fs::absolute(dir).lexically_normal().string(), result,
                                    *manifest, version ? *version : "", *digest, run_start);
  if (!rec) return rec.error().context(dir.string());
  if (result.empty()) {
    // Interrupted: what the directory name (sessions without run.json) and the `interrupted`
    // note say.
    const auto info = read_session_info(dir);
    if (rec->procedure.empty()) rec->procedure = info.procedure;
    if (rec->started.empty()) rec->started = info.started;
    if (auto note = json_input::read_file(dir / "interrupted", file_kind::session_file);
        note && note->is_object()) {
      json_input::Fields f(*note, "interrupted");
      rec->reason = f.string_or("reason", "").value_or("");
      rec->finished = f.string_or("time", "").value_or("");
    }
  }
  return rec;
}

Recorder::Recorder(Options options) : options_(std::move(options)) {
  std::error_code ec;
  fs::create_directories(options_.queue_dir, ec);
  worker_ = std::thread([this] { work(); });
}

Recorder::~Recorder() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  if (worker_.joinable()) worker_.join();
}

Result<void> Recorder::submit(const fs::path& session_dir) {
  const std::string id = session_dir.filename().string();
  if (auto good = check_session_id(id); !good) return good.error();
  if (auto w = write_file_atomic(options_.queue_dir / id,
                                 fs::absolute(session_dir).lexically_normal().string() + "\n");
      !w)
    return w.error().context("queueing session " + id + " for the results database");
  {
    std::lock_guard lock(mutex_);
    kick_ = true;
    ++queued_;  // the worker counts the directory again at its next pass
    ++submitted_;
  }
  wake_.notify_all();
  return ok();
}

std::size_t Recorder::queued() const {
  std::lock_guard lock(mutex_);
  return queued_;
}

nlohmann::json Recorder::status_json() const {
  const auto& t = options_.target;
  nlohmann::json out = {
      {"backend", t.kind == records::Target::Kind::sqlite ? "sqlite" : "postgresql"},
      {"database", t.shown()},
      {"queued", queued()}};
  std::lock_guard lock(mutex_);
  out["reachable"] = reachable_ ? nlohmann::json(*reachable_) : nlohmann::json(nullptr);
  out["last_error"] = last_error_.empty() ? nlohmann::json(nullptr) : nlohmann::json(last_error_);
  out["checked"] = checked_.empty() ? nlohmann::json(nullptr) : nlohmann::json(checked_);
  return out;
}

void Recorder::note_attempt(const Result<void>& outcome) {
  std::lock_guard lock(mutex_);
  reachable_ = outcome.ok();
  last_error_ = outcome.ok() ? std::string() : outcome.error().message();
  checked_ = iso_time(std::chrono::system_clock::now());
}

std::uint64_t Recorder::submitted() const {
  std::lock_guard lock(mutex_);
  return submitted_;
}

void Recorder::set_queued(std::size_t listed, std::uint64_t submitted_before) {
  // What was submitted while the directory was listed may be counted twice until the next
  // pass, never missed: status may say one too many for a moment, never "nothing queued".
  std::lock_guard lock(mutex_);
  queued_ = listed + static_cast<std::size_t>(submitted_ - submitted_before);
}

void Recorder::count_recorded() {
  std::lock_guard lock(mutex_);
  if (queued_ > 0) --queued_;
}

void Recorder::work() {
  std::optional<records::Store> store;
  bool away = false;   // the database was unreachable at the last attempt
  bool tried = false;  // one attempt at start, so that status knows the database at once
  for (;;) {
    std::vector<fs::path> entries;
    std::error_code ec;
    const std::uint64_t submitted_before = submitted();
    for (auto it = fs::directory_iterator(options_.queue_dir, ec); !ec && it != fs::end(it);
         it.increment(ec))
      if (check_session_id(it->path().filename().string())) entries.push_back(it->path());
    std::sort(entries.begin(), entries.end());
    set_queued(entries.size(), submitted_before);
    bool retry_later = false;
    if ((!entries.empty() || !tried) && !store) {
      tried = true;
      auto opened = records::Store::open(options_.target);
      note_attempt(opened ? ok() : Result<void>(opened.error()));
      if (opened) {
        store.emplace(std::move(*opened));
        if (away)
          spdlog::info("results database {} is back: recording {} queued session(s)",
                       options_.target.describe(), entries.size());
        away = false;
      } else {
        if (!away)
          spdlog::warn("{}; {} session(s) stay queued in {} and are recorded when it is back",
                       opened.error().message(), entries.size(), options_.queue_dir.string());
        away = true;
        retry_later = !entries.empty();
      }
    }
    for (const auto& entry : store ? entries : std::vector<fs::path>{}) {
      {
        std::lock_guard lock(mutex_);
        if (stop_) return;
      }
      auto text = read_text_file(entry, file_kind::small_file);
      std::string dir = text ? *text : "";
      while (!dir.empty() && (dir.back() == '\n' || dir.back() == '\r'))
        dir.pop_back();
      auto rec = load_session_record(dir);
      if (!rec) {
        spdlog::error(
            "session {} is not recorded in the results database: {} (fix it, then "
            "rigctl history --reindex {})",
            entry.filename().string(), rec.error().message(), fs::path(dir).parent_path().string());
        fs::remove(entry, ec);
        count_recorded();
        continue;
      }
      auto recorded = store->record(*rec);
      note_attempt(recorded);
      if (!recorded) {
        spdlog::warn("{}; the session stays queued and is recorded when the database is back",
                     recorded.error().message());
        store.reset();
        away = true;
        retry_later = true;
        break;
      }
      spdlog::info("session {} recorded in {}", rec->session_id, options_.target.describe());
      fs::remove(entry, ec);
      count_recorded();
    }
    std::unique_lock lock(mutex_);
    if (stop_) return;
    if (retry_later)
      wake_.wait_for(lock, options_.retry, [this] { return stop_; });
    else
      wake_.wait(lock, [this] { return stop_ || kick_; });
    kick_ = false;
  }
}

}  // namespace rig::daemon
