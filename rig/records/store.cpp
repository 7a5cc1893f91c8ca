#include "rig/records/store.hpp"

#include <fmt/chrono.h>
#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>

namespace rig::records {

namespace {

// Each step is applied once, in order, in its own transaction. Never edit a step that has been
// released: add one.
const std::vector<std::string>& migrations() {
  static const std::vector<std::string> steps = {
      R"(CREATE TABLE sessions (
           session_id TEXT PRIMARY KEY,
           path TEXT NOT NULL,
           ins_serial BIGINT, ins_vendor BIGINT, ins_product BIGINT, ins_revision BIGINT,
           rig_id TEXT NOT NULL,
           reference_model TEXT NOT NULL, reference_serial TEXT NOT NULL,
           reference_calibration_due TEXT NOT NULL, reference_override TEXT NOT NULL,
           procedure TEXT NOT NULL, procedure_sha256 TEXT NOT NULL,
           software_version TEXT NOT NULL, operator TEXT NOT NULL,
           started TEXT NOT NULL, finished TEXT NOT NULL,
           outcome TEXT NOT NULL, reason TEXT NOT NULL,
           final_method TEXT NOT NULL,
           roll_deg DOUBLE PRECISION, pitch_deg DOUBLE PRECISION, yaw_deg DOUBLE PRECISION,
           u_roll_deg DOUBLE PRECISION, u_pitch_deg DOUBLE PRECISION, u_yaw_deg DOUBLE PRECISION,
           verify_pass INTEGER,
           manifest_sha256 TEXT NOT NULL,
           recorded_at TEXT NOT NULL);
         CREATE INDEX sessions_by_serial ON sessions (ins_serial, started);
         CREATE TABLE method_results (
           session_id TEXT NOT NULL REFERENCES sessions (session_id) ON DELETE CASCADE,
           name TEXT NOT NULL, method TEXT NOT NULL,
           roll_deg DOUBLE PRECISION, pitch_deg DOUBLE PRECISION, yaw_deg DOUBLE PRECISION,
           u_roll_deg DOUBLE PRECISION, u_pitch_deg DOUBLE PRECISION, u_yaw_deg DOUBLE PRECISION,
           PRIMARY KEY (session_id, name));
         CREATE TABLE uploads (
           session_id TEXT NOT NULL REFERENCES sessions (session_id) ON DELETE CASCADE,
           seq INTEGER NOT NULL, source TEXT NOT NULL,
           before_roll_deg DOUBLE PRECISION, before_pitch_deg DOUBLE PRECISION,
           before_yaw_deg DOUBLE PRECISION, before_enabled INTEGER,
           written_roll_deg DOUBLE PRECISION, written_pitch_deg DOUBLE PRECISION,
           written_yaw_deg DOUBLE PRECISION, written_enabled INTEGER,
           after_roll_deg DOUBLE PRECISION, after_pitch_deg DOUBLE PRECISION,
           after_yaw_deg DOUBLE PRECISION, after_enabled INTEGER,
           crc BIGINT, expected_crc BIGINT, stored INTEGER NOT NULL, pass INTEGER NOT NULL,
           message TEXT NOT NULL,
           PRIMARY KEY (session_id, seq));
         CREATE TABLE verifications (
           session_id TEXT NOT NULL REFERENCES sessions (session_id) ON DELETE CASCADE,
           seq INTEGER NOT NULL, name TEXT NOT NULL, capture TEXT NOT NULL,
           residual_roll_deg DOUBLE PRECISION, residual_pitch_deg DOUBLE PRECISION,
           residual_yaw_deg DOUBLE PRECISION,
           tolerance_roll_deg DOUBLE PRECISION, tolerance_pitch_deg DOUBLE PRECISION,
           tolerance_yaw_deg DOUBLE PRECISION,
           pass INTEGER NOT NULL,
           PRIMARY KEY (session_id, seq)))",
      // 2: the estimates of the sensors' own errors (issue #27), one row per estimate and one
      // per parameter, generic over the parameter's kind.
      R"(CREATE TABLE imu_estimates (
           session_id TEXT NOT NULL REFERENCES sessions (session_id) ON DELETE CASCADE,
           seq INTEGER NOT NULL, name TEXT NOT NULL, model TEXT NOT NULL,
           captures INTEGER NOT NULL,
           chi2 DOUBLE PRECISION, dof BIGINT, sigma0 DOUBLE PRECISION,
           worst_residual TEXT NOT NULL, worst_residual_sigma DOUBLE PRECISION,
           max_residual_sigma DOUBLE PRECISION, pass INTEGER,
           PRIMARY KEY (session_id, seq));
         CREATE TABLE imu_parameters (
           session_id TEXT NOT NULL, estimate_seq INTEGER NOT NULL, seq INTEGER NOT NULL,
           parameter TEXT NOT NULL, sensor TEXT NOT NULL, kind TEXT NOT NULL, term TEXT NOT NULL,
           value DOUBLE PRECISION NOT NULL, unit TEXT NOT NULL,
           sigma DOUBLE PRECISION NOT NULL, expanded DOUBLE PRECISION NOT NULL,
           tolerance DOUBLE PRECISION, pass INTEGER, near_limit INTEGER NOT NULL,
           PRIMARY KEY (session_id, estimate_seq, seq),
           FOREIGN KEY (session_id, estimate_seq) REFERENCES imu_estimates (session_id, seq)
             ON DELETE CASCADE);
         CREATE INDEX imu_parameters_by_kind ON imu_parameters (sensor, kind, term))",
  };
  return steps;
}

Value v(const std::optional<double>& d) {
  return d ? Value(*d) : Value(nullptr);
}
Value v(const std::optional<std::int64_t>& n) {
  return n ? Value(*n) : Value(nullptr);
}
Value v(const std::optional<bool>& b) {
  return b ? Value(std::int64_t{*b ? 1 : 0}) : Value(nullptr);
}
Value v(bool b) {
  return Value(std::int64_t{b ? 1 : 0});
}
Value v(const std::string& s) {
  return Value(s);
}

void push_axes(std::vector<Value>& out, const Axes& a) {
  for (int k = 0; k < 3; ++k)
    out.push_back(v(a[k]));
}
void push_set(std::vector<Value>& out, const std::optional<ParameterSet>& s) {
  push_axes(out, s ? s->deg : Axes{});
  out.push_back(s ? v(s->enabled) : Value(nullptr));
}

std::optional<double> d(const std::optional<std::string>& t) {
  if (!t) return std::nullopt;
  try {
    return std::stod(*t);
  } catch (...) {
    return std::nullopt;
  }
}
std::optional<std::int64_t> n(const std::optional<std::string>& t) {
  if (!t) return std::nullopt;
  std::int64_t out = 0;
  auto [p, ec] = std::from_chars(t->data(), t->data() + t->size(), out);
  if (ec != std::errc()) return std::nullopt;
  return out;
}
std::optional<bool> b(const std::optional<std::string>& t) {
  auto x = n(t);
  if (!x) return std::nullopt;
  return *x != 0;
}
std::string s(const std::optional<std::string>& t) {
  return t.value_or("");
}
Axes axes_at(const Row& row, std::size_t at) {
  return {d(row[at]), d(row[at + 1]), d(row[at + 2])};
}
std::optional<ParameterSet> set_at(const Row& row, std::size_t at) {
  Axes a = axes_at(row, at);
  auto enabled = b(row[at + 3]);
  if (!a.roll && !a.pitch && !a.yaw && !enabled) return std::nullopt;
  return ParameterSet{a, enabled};
}

std::string now_text() {
  auto now = std::chrono::floor<std::chrono::milliseconds>(std::chrono::system_clock::now());
  return fmt::format("{:%Y-%m-%dT%H:%M:%S}Z", now);
}

}  // namespace

int schema_version() {
  return static_cast<int>(migrations().size());
}

Result<Store> Store::open(const Target& target) {
  auto db = Database::open(target);
  if (!db) return db.error();
  Store store(std::move(*db), target);
  if (auto m = store.migrate(); !m) return m.error();
  return store;
}

Result<void> Store::migrate() {
  if (auto r = db_->exec("CREATE TABLE IF NOT EXISTS schema_version (version INTEGER PRIMARY KEY, "
                         "applied TEXT NOT NULL)");
      !r)
    return r.error();
  const auto& steps = migrations();
  for (std::size_t i = 0; i < steps.size(); ++i) {
    const auto version = static_cast<std::int64_t>(i + 1);
    if (auto r = db_->exec("BEGIN"); !r) return r.error();
    // Two rigds starting at once against one PostgreSQL database: the second waits here.
    if (db_->kind() == Target::Kind::postgresql)
      if (auto r = db_->exec("LOCK TABLE schema_version IN EXCLUSIVE MODE"); !r) {
        (void)db_->exec("ROLLBACK");
        return r.error();
      }
    auto have = db_->query("SELECT version FROM schema_version WHERE version = ?", {version});
    if (!have) {
      (void)db_->exec("ROLLBACK");
      return have.error();
    }
    if (!have->empty()) {
      if (auto r = db_->exec("COMMIT"); !r) return r.error();
      continue;
    }
    auto applied = db_->exec(steps[i]);
    if (applied)
      applied = db_->execute("INSERT INTO schema_version (version, applied) VALUES (?, ?)",
                             {version, now_text()});
    if (!applied) {
      (void)db_->exec("ROLLBACK");
      return applied.error().context(
          fmt::format("migrating the results database to schema {}", version));
    }
    if (auto r = db_->exec("COMMIT"); !r) return r.error();
  }
  auto newest = db_->query("SELECT MAX(version) FROM schema_version");
  if (!newest) return newest.error();
  if (auto got = n((*newest)[0][0]); got && *got > schema_version())
    return Error(Errc::failed, fmt::format("results database {} has schema {}, newer than this "
                                           "build's {}: update rigd/rigctl",
                                           target_.describe(), *got, schema_version()));
  return ok();
}

Result<void> Store::record(const SessionRecord& r) {
  if (auto b = db_->exec("BEGIN"); !b) return b.error();
  auto rollback = [this](Error e) {
    (void)db_->exec("ROLLBACK");
    return e.context("recording a session in " + target_.describe());
  };
  for (const char* table : {"imu_parameters", "imu_estimates", "method_results", "uploads",
                            "verifications", "sessions"})
    if (auto del =
            db_->execute(fmt::format("DELETE FROM {} WHERE session_id = ?", table), {r.session_id});
        !del)
      return rollback(del.error());
  std::vector<Value> p = {r.session_id,
                          r.path,
                          v(r.ins_serial),
                          v(r.ins_vendor),
                          v(r.ins_product),
                          v(r.ins_revision),
                          r.rig.id,
                          r.rig.reference_model,
                          r.rig.reference_serial,
                          r.rig.calibration_due,
                          r.reference_override,
                          r.procedure,
                          r.procedure_sha256,
                          r.software_version,
                          r.operator_name,
                          r.started,
                          r.finished,
                          r.outcome,
                          r.reason,
                          r.final_method};
  push_axes(p, r.misalignment_deg);
  push_axes(p, r.uncertainty_deg);
  p.push_back(v(r.verify_pass));
  p.push_back(r.manifest_sha256);
  p.push_back(now_text());
  auto ins = db_->execute(
      "INSERT INTO sessions (session_id, path, ins_serial, ins_vendor, ins_product, ins_revision, "
      "rig_id, reference_model, reference_serial, reference_calibration_due, reference_override, "
      "procedure, procedure_sha256, software_version, operator, started, finished, outcome, "
      "reason, final_method, roll_deg, pitch_deg, yaw_deg, u_roll_deg, u_pitch_deg, u_yaw_deg, "
      "verify_pass, manifest_sha256, recorded_at) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, "
      "?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
      p);
  if (!ins) return rollback(ins.error());
  for (const auto& m : r.methods) {
    std::vector<Value> q = {r.session_id, m.name, m.method};
    push_axes(q, m.misalignment_deg);
    push_axes(q, m.uncertainty_deg);
    if (auto e = db_->execute("INSERT INTO method_results VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)", q);
        !e)
      return rollback(e.error());
  }
  for (std::size_t i = 0; i < r.uploads.size(); ++i) {
    const auto& u = r.uploads[i];
    std::vector<Value> q = {r.session_id, static_cast<std::int64_t>(i), u.from};
    push_set(q, u.before);
    push_set(q, u.written);
    push_set(q, u.after);
    for (Value x : {v(u.crc), v(u.expected_crc), v(u.stored), v(u.pass), v(u.message)})
      q.push_back(x);
    if (auto e = db_->execute("INSERT INTO uploads VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, "
                              "?, ?, ?, ?, ?, ?, ?)",
                              q);
        !e)
      return rollback(e.error());
  }
  for (std::size_t i = 0; i < r.verifications.size(); ++i) {
    const auto& c = r.verifications[i];
    std::vector<Value> q = {r.session_id, static_cast<std::int64_t>(i), c.name, c.capture};
    push_axes(q, c.residual_deg);
    push_axes(q, c.tolerance_deg);
    q.push_back(v(c.pass));
    if (auto e =
            db_->execute("INSERT INTO verifications VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)", q);
        !e)
      return rollback(e.error());
  }
  for (std::size_t i = 0; i < r.imu_estimates.size(); ++i) {
    const auto& e = r.imu_estimates[i];
    const auto seq = static_cast<std::int64_t>(i);
    if (auto x = db_->execute(
            "INSERT INTO imu_estimates VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
            {r.session_id, seq, e.name, e.model, e.captures, v(e.chi2), v(e.dof), v(e.sigma0),
             e.worst_residual, v(e.worst_residual_sigma), v(e.max_residual_sigma), v(e.pass)});
        !x)
      return rollback(x.error());
    for (std::size_t j = 0; j < e.parameters.size(); ++j) {
      const auto& p = e.parameters[j];
      if (auto x = db_->execute(
              "INSERT INTO imu_parameters VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
              {r.session_id, seq, static_cast<std::int64_t>(j), p.parameter, p.sensor, p.kind,
               p.term, p.value, p.unit, p.sigma, p.expanded, v(p.tolerance), v(p.pass),
               v(p.near_limit)});
          !x)
        return rollback(x.error());
    }
  }
  if (auto c = db_->exec("COMMIT"); !c) return rollback(c.error());
  return ok();
}

Result<std::vector<ImuEstimate>> Store::imu_estimates_of_session(const std::string& session_id) {
  auto estimates = db_->query(
      "SELECT name, model, captures, chi2, dof, sigma0, worst_residual, worst_residual_sigma, "
      "max_residual_sigma, pass FROM imu_estimates WHERE session_id = ? ORDER BY seq",
      {session_id});
  if (!estimates) return estimates.error();
  std::vector<ImuEstimate> out;
  if (estimates->empty()) return out;
  for (const auto& e : *estimates)
    out.push_back({s(e[0]),
                   s(e[1]),
                   n(e[2]).value_or(0),
                   d(e[3]),
                   d(e[5]),
                   d(e[7]),
                   d(e[8]),
                   n(e[4]),
                   s(e[6]),
                   b(e[9]),
                   {}});
  auto parameters = db_->query(
      "SELECT estimate_seq, parameter, sensor, kind, term, unit, value, sigma, expanded, "
      "tolerance, pass, near_limit FROM imu_parameters WHERE session_id = ? "
      "ORDER BY estimate_seq, seq",
      {session_id});
  if (!parameters) return parameters.error();
  for (const auto& p : *parameters) {
    auto at = n(p[0]);
    if (!at || *at < 0 || static_cast<std::size_t>(*at) >= out.size()) continue;
    out[static_cast<std::size_t>(*at)].parameters.push_back(
        {s(p[1]), s(p[2]), s(p[3]), s(p[4]), s(p[5]), d(p[6]).value_or(0), d(p[7]).value_or(0),
         d(p[8]).value_or(0), d(p[9]), b(p[10]), b(p[11]).value_or(false)});
  }
  return out;
}

bool Store::contains(const std::string& session_id) {
  auto rows = db_->query("SELECT 1 FROM sessions WHERE session_id = ?", {session_id});
  return rows && !rows->empty();
}

Result<std::vector<SessionRecord>> Store::history(std::optional<std::int64_t> serial) {
  std::string where = serial ? " WHERE ins_serial = ?" : "";
  std::vector<Value> params;
  if (serial) params.push_back(*serial);
  auto rows = db_->query(
      "SELECT session_id, path, ins_serial, ins_vendor, ins_product, ins_revision, rig_id, "
      "reference_model, reference_serial, reference_calibration_due, reference_override, "
      "procedure, procedure_sha256, software_version, operator, started, finished, outcome, "
      "reason, final_method, roll_deg, pitch_deg, yaw_deg, u_roll_deg, u_pitch_deg, u_yaw_deg, "
      "verify_pass, manifest_sha256 FROM sessions" +
          where + " ORDER BY started DESC, session_id DESC",
      params);
  if (!rows) return rows.error();
  std::vector<SessionRecord> out;
  for (const auto& row : *rows) {
    SessionRecord r;
    r.session_id = s(row[0]);
    r.path = s(row[1]);
    r.ins_serial = n(row[2]);
    r.ins_vendor = n(row[3]);
    r.ins_product = n(row[4]);
    r.ins_revision = n(row[5]);
    r.rig = {s(row[6]), s(row[7]), s(row[8]), s(row[9])};
    r.reference_override = s(row[10]);
    r.procedure = s(row[11]);
    r.procedure_sha256 = s(row[12]);
    r.software_version = s(row[13]);
    r.operator_name = s(row[14]);
    r.started = s(row[15]);
    r.finished = s(row[16]);
    r.outcome = s(row[17]);
    r.reason = s(row[18]);
    r.final_method = s(row[19]);
    r.misalignment_deg = axes_at(row, 20);
    r.uncertainty_deg = axes_at(row, 23);
    r.verify_pass = b(row[26]);
    r.manifest_sha256 = s(row[27]);

    auto methods = db_->query(
        "SELECT name, method, roll_deg, pitch_deg, yaw_deg, u_roll_deg, "
        "u_pitch_deg, u_yaw_deg FROM method_results WHERE session_id = ? "
        "ORDER BY name",
        {r.session_id});
    if (!methods) return methods.error();
    for (const auto& m : *methods)
      r.methods.push_back({s(m[0]), s(m[1]), axes_at(m, 2), axes_at(m, 5)});
    auto uploads = db_->query(
        "SELECT source, before_roll_deg, before_pitch_deg, before_yaw_deg, "
        "before_enabled, written_roll_deg, written_pitch_deg, "
        "written_yaw_deg, written_enabled, after_roll_deg, after_pitch_deg, "
        "after_yaw_deg, after_enabled, crc, expected_crc, stored, pass, "
        "message FROM uploads WHERE session_id = ? ORDER BY seq",
        {r.session_id});
    if (!uploads) return uploads.error();
    for (const auto& u : *uploads)
      r.uploads.push_back({s(u[0]), set_at(u, 1), set_at(u, 5), set_at(u, 9), n(u[13]), n(u[14]),
                           b(u[15]).value_or(false), b(u[16]).value_or(false), s(u[17])});
    auto checks = db_->query(
        "SELECT name, capture, residual_roll_deg, residual_pitch_deg, "
        "residual_yaw_deg, tolerance_roll_deg, tolerance_pitch_deg, "
        "tolerance_yaw_deg, pass FROM verifications WHERE session_id = ? "
        "ORDER BY seq",
        {r.session_id});
    if (!checks) return checks.error();
    for (const auto& c : *checks)
      r.verifications.push_back(
          {s(c[0]), s(c[1]), axes_at(c, 2), axes_at(c, 5), b(c[8]).value_or(false)});
    RIG_ASSIGN(auto imu, imu_estimates_of_session(r.session_id));
    r.imu_estimates = std::move(imu);
    out.push_back(std::move(r));
  }
  return out;
}

std::vector<Drift> drift(std::vector<SessionRecord> history) {
  std::sort(history.begin(), history.end(), [](const auto& a, const auto& b) {
    return a.started != b.started ? a.started < b.started : a.session_id < b.session_id;
  });
  std::vector<Drift> out;
  const SessionRecord* last_left = nullptr;
  for (const auto& r : history) {
    bool measured = r.misalignment_deg.roll || r.misalignment_deg.pitch || r.misalignment_deg.yaw;
    if (measured && last_left) {
      Drift d;
      d.session = r.session_id;
      d.previous_session = last_left->session_id;
      d.started = r.started;
      d.measured_deg = r.misalignment_deg;
      d.previous_left_deg = last_left->as_left()->deg;
      for (int k = 0; k < 3; ++k) {
        if (!d.measured_deg[k] || !d.previous_left_deg[k]) continue;
        d.drift_deg[k] = *d.measured_deg[k] - *d.previous_left_deg[k];
        // The as-left set is the previous measurement as written: its uncertainty is that
        // measurement's.
        double u_now = r.uncertainty_deg[k].value_or(0);
        double u_before = last_left->uncertainty_deg[k].value_or(0);
        d.bound_deg[k] = 2 * std::sqrt(u_now * u_now + u_before * u_before);
        if (std::abs(*d.drift_deg[k]) > *d.bound_deg[k]) d.flagged = true;
      }
      if (const auto* found = r.as_found())
        for (int k = 0; k < 3; ++k)
          if (found->deg[k] && d.previous_left_deg[k] &&
              std::abs(*found->deg[k] - *d.previous_left_deg[k]) > 1e-6)
            d.set_changed = true;
      out.push_back(std::move(d));
    }
    if (r.as_left()) last_left = &r;
  }
  return out;
}

}  // namespace rig::records
