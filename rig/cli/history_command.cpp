#include "rig/cli/history_command.hpp"

#include <fmt/format.h>

#include <iostream>
#include <memory>

#include "rig/base/crc_text.hpp"
#include "rig/base/number_text.hpp"
#include "rig/base/shown_text.hpp"
#include "rig/config/config.hpp"
#include "rig/records/store.hpp"
#include "rig/session/certificate.hpp"
#include "rig/session/recorder.hpp"
#include "rig/session/session.hpp"

namespace rig::cli {

namespace {

using nlohmann::json;
using records::Axes;

struct HistoryOptions {
  std::string serial, db, config, reindex, html;
  bool as_json = false, as_csv = false, drift = false, imu = false;
};

std::string num(const std::optional<double>& v, int digits = 4) {
  return number_text::fixed_or(v, digits, "-");
}
std::string axes_text(const Axes& a, int digits = 4) {
  return num(a.roll, digits) + " " + num(a.pitch, digits) + " " + num(a.yaw, digits);
}
std::string axes_csv(const Axes& a) {
  auto one = [](const std::optional<double>& v) {
    return v ? number_text::shortest(*v) : std::string();
  };
  return one(a.roll) + "," + one(a.pitch) + "," + one(a.yaw);
}
std::string csv_cell(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s)
    out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}
json axes_json(const Axes& a) {
  json j;
  const char* names[3] = {"roll", "pitch", "yaw"};
  for (int k = 0; k < 3; ++k)
    j[names[k]] = a[k] ? json(*a[k]) : json(nullptr);
  return j;
}

Result<records::Target> target_of(const HistoryOptions& o) {
  if (!o.db.empty()) return records::parse_target(o.db);
  if (!o.config.empty()) {
    auto cfg = config::load_config(o.config);
    if (!cfg) return cfg.error();
    return cfg->results_target();
  }
  if (!o.reindex.empty())
    return records::Target{records::Target::Kind::sqlite,
                           (std::filesystem::path(o.reindex) / "results.sqlite").string()};
  return Error(Errc::invalid_argument,
               "history: say which results database: --db PATH|URL or --config RIG.yaml");
}

int reindex(records::Store& store, const std::string& dir) {
  int recorded = 0, skipped = 0;
  if (!std::filesystem::is_directory(dir)) {
    std::cerr << "rigctl: history --reindex: " << dir << " is not a directory\n";
    return 2;
  }
  for (const auto& info : daemon::list_sessions(dir)) {
    if (info.outcome == "running") {
      std::cerr << "skipped " << info.id << ": still running\n";
      ++skipped;
      continue;
    }
    auto rec = daemon::load_session_record(info.path);
    if (!rec) {
      std::cerr << "skipped " << info.id << ": " << rec.error().message() << '\n';
      ++skipped;
      continue;
    }
    if (auto r = store.record(*rec); !r) {
      std::cerr << "rigctl: " << r.error().message() << '\n';
      return 2;
    }
    ++recorded;
  }
  std::cout << fmt::format("reindexed {}: {} session(s) recorded in {}, {} skipped\n", dir,
                           recorded, store.target().describe(), skipped);
  return skipped ? 1 : 0;
}

void print_history(const std::vector<records::SessionRecord>& rows, const HistoryOptions& o) {
  if (o.as_json) {
    json out = json::array();
    for (const auto& r : rows)
      out.push_back(records::to_json(r));
    std::cout << out.dump(2) << '\n';
    return;
  }
  auto set_axes = [](const records::ParameterSet* s) { return s ? s->deg : Axes{}; };
  if (o.as_csv) {
    std::cout << "started,session,serial,procedure,outcome,reason,as_found_roll_deg,"
                 "as_found_pitch_deg,as_found_yaw_deg,as_left_roll_deg,as_left_pitch_deg,"
                 "as_left_yaw_deg,as_left_crc,result_roll_deg,result_pitch_deg,result_yaw_deg,"
                 "u_roll_deg,u_pitch_deg,u_yaw_deg,rig,operator\n";
    for (const auto& r : rows)
      std::cout << csv_cell(r.started) << ',' << csv_cell(r.session_id) << ','
                << (r.ins_serial ? std::to_string(*r.ins_serial) : "") << ','
                << csv_cell(r.procedure) << ',' << csv_cell(r.outcome) << ',' << csv_cell(r.reason)
                << ',' << axes_csv(set_axes(r.as_found())) << ',' << axes_csv(set_axes(r.as_left()))
                << ','
                << (r.as_left_crc() ? format_crc(static_cast<std::uint32_t>(*r.as_left_crc())) : "")
                << ',' << axes_csv(r.misalignment_deg) << ',' << axes_csv(r.uncertainty_deg) << ','
                << csv_cell(r.rig.id) << ',' << csv_cell(r.operator_name) << '\n';
    return;
  }
  if (rows.empty()) {
    std::cout << "no calibrations recorded" << (o.serial.empty() ? "" : " for " + o.serial) << '\n';
    return;
  }
  std::cout << fmt::format("{:<24} {:>10} {:<18} {:<11} {:<26} {:<26} {:<10} {:<26} {:<22} {}\n",
                           "date", "serial", "procedure", "outcome", "as-found r/p/y deg",
                           "as-left r/p/y deg", "crc", "result r/p/y deg", "1σ r/p/y deg", "rig");
  for (const auto& r : rows)
    std::cout << fmt::format(
        "{:<24} {:>10} {:<18} {:<11} {:<26} {:<26} {:<10} {:<26} {:<22} {}\n", r.started,
        r.ins_serial ? std::to_string(*r.ins_serial) : "-", r.procedure, r.outcome,
        r.as_found() ? axes_text(r.as_found()->deg) : "-",
        r.as_left() ? axes_text(r.as_left()->deg) : "-",
        r.as_left_crc() ? format_crc(static_cast<std::uint32_t>(*r.as_left_crc())) : "-",
        axes_text(r.misalignment_deg), axes_text(r.uncertainty_deg),
        r.rig.id.empty() ? "-" : r.rig.id);
}

// Text from the database for a terminal column: control characters and non-ASCII as '?', cut.
std::string column_text(std::string_view text, std::size_t max) {
  const std::string quoted = shown_text(text, max);
  return quoted.substr(1, quoted.size() - 2);
}

std::string decision_text(const records::ImuParameter& p) {
  if (!p.pass) return "not judged";
  if (!*p.pass) return "FAIL";
  return p.near_limit ? "pass (near limit)" : "pass";
}

// The estimates of the sensors' own errors, one line (CSV: one row) per parameter, the sessions
// newest first as the history is.
void print_imu(const std::vector<records::SessionRecord>& rows, const HistoryOptions& o) {
  if (o.as_csv) {
    std::cout << "started,session,serial,estimate,model,parameter,sensor,kind,term,value,unit,"
                 "sigma,expanded,tolerance,decision\n";
    for (const auto& r : rows)
      for (const auto& e : r.imu_estimates)
        for (const auto& p : e.parameters)
          std::cout << csv_cell(r.started) << ',' << csv_cell(r.session_id) << ','
                    << (r.ins_serial ? std::to_string(*r.ins_serial) : "") << ','
                    << csv_cell(e.name) << ',' << csv_cell(e.model) << ',' << csv_cell(p.parameter)
                    << ',' << csv_cell(p.sensor) << ',' << csv_cell(p.kind) << ','
                    << csv_cell(p.term) << ',' << number_text::shortest(p.value) << ','
                    << csv_cell(p.unit) << ',' << number_text::shortest(p.sigma) << ','
                    << number_text::shortest(p.expanded) << ','
                    << (p.tolerance ? number_text::shortest(*p.tolerance) : "") << ','
                    << (p.pass ? (*p.pass ? "pass" : "fail") : "") << '\n';
    return;
  }
  std::size_t count = 0;
  for (const auto& r : rows)
    count += r.imu_estimates.size();
  if (count == 0) {
    std::cout << "no estimates of the sensors' own errors recorded"
              << (o.serial.empty() ? "" : " for " + o.serial)
              << " (an imu-multiposition or gyro-rate-transfer run records them)\n";
    return;
  }
  std::cout << fmt::format("{:<24} {:>10} {:<12} {:<26} {:>14} {:<7} {:>10} {:>10} {:>10} {}\n",
                           "date", "serial", "estimate", "parameter", "value", "unit", "1σ",
                           "U (k=2)", "tolerance", "decision");
  for (const auto& r : rows)
    for (const auto& e : r.imu_estimates)
      for (const auto& p : e.parameters)
        std::cout << fmt::format(
            "{:<24} {:>10} {:<12} {:<26} {:>14} {:<7} {:>10} {:>10} {:>10} {}\n", r.started,
            r.ins_serial ? std::to_string(*r.ins_serial) : "-", column_text(e.name, 12),
            column_text(p.parameter, 26), number_text::significant(p.value, 7),
            column_text(p.unit, 7), number_text::significant(p.sigma, 3),
            number_text::significant(p.expanded, 3),
            p.tolerance ? number_text::significant(*p.tolerance, 6) : "-", decision_text(p));
}

int print_drift(const std::vector<records::SessionRecord>& rows, const HistoryOptions& o,
                std::int64_t serial, const records::Target& target) {
  auto drifts = records::drift(rows);
  bool flagged = false;
  for (const auto& d : drifts)
    flagged = flagged || d.flagged;
  if (!o.html.empty()) {
    auto page = daemon::drift_html(serial, rows, target.describe());
    if (!page) {
      std::cerr << "rigctl: history --drift --html: " << page.error().message() << '\n';
      return 2;
    }
    if (auto w = daemon::write_file_atomic(std::filesystem::absolute(o.html), *page); !w) {
      std::cerr << "rigctl: history --drift --html: " << w.error().message() << '\n';
      return 2;
    }
    std::cerr << "wrote " << o.html << " (" << rows.size() << " calibration(s), " << drifts.size()
              << " compared)\n";
  }
  if (o.as_json) {
    json out = json::array();
    for (const auto& d : drifts)
      out.push_back({{"session", d.session},
                     {"previous_session", d.previous_session},
                     {"started", d.started},
                     {"measured_deg", axes_json(d.measured_deg)},
                     {"previous_as_left_deg", axes_json(d.previous_left_deg)},
                     {"drift_deg", axes_json(d.drift_deg)},
                     {"bound_deg", axes_json(d.bound_deg)},
                     {"flagged", d.flagged},
                     {"set_changed", d.set_changed}});
    std::cout << out.dump(2) << '\n';
  } else if (o.as_csv) {
    std::cout << "started,session,previous_session,drift_roll_deg,drift_pitch_deg,drift_yaw_deg,"
                 "bound_roll_deg,bound_pitch_deg,bound_yaw_deg,flagged,set_changed\n";
    for (const auto& d : drifts)
      std::cout << csv_cell(d.started) << ',' << csv_cell(d.session) << ','
                << csv_cell(d.previous_session) << ',' << axes_csv(d.drift_deg) << ','
                << axes_csv(d.bound_deg) << ',' << (d.flagged ? "true" : "false") << ','
                << (d.set_changed ? "true" : "false") << '\n';
  } else if (drifts.empty()) {
    std::cout << "no drift to show: serial " << o.serial
              << " needs a calibration after one that left a set in the INS\n";
  } else {
    std::cout << "drift = this calibration's result - the previous calibration's as-left; bound "
                 "= 2 * combined 1σ uncertainty of the two (k = 2)\n";
    std::cout << fmt::format("{:<24} {:<26} {:<26} {:<8} {}\n", "date", "drift r/p/y deg",
                             "bound r/p/y deg", "", "session (previous)");
    for (const auto& d : drifts) {
      std::string mark = d.flagged ? "DRIFTED" : "ok";
      std::cout << fmt::format(
          "{:<24} {:<26} {:<26} {:<8} {} ({}){}\n", d.started, axes_text(d.drift_deg),
          axes_text(d.bound_deg), mark, d.session, d.previous_session,
          d.set_changed ? "; the INS's set was changed since that as-left" : "");
    }
  }
  return flagged ? 1 : 0;
}

}  // namespace

void add_history_command(CLI::App& app, CommandStatus& status) {
  auto o = std::make_shared<HistoryOptions>();
  auto* sub = app.add_subcommand(
      "history",
      "The calibrations of a unit from the results database, newest first (no daemon needed)");
  sub->footer(
      "Examples:\n"
      "  rigctl history 12345 --config config/rig-sim.yaml\n"
      "  rigctl history 12345 --drift --db /var/lib/rig/sessions/results.sqlite\n"
      "  rigctl history 12345 --drift --html drift-12345.html --config /etc/rig/rig.yaml\n"
      "  rigctl history --db \"host=db.lab dbname=rig\" --csv > all.csv\n"
      "  rigctl history 12345 --imu --config /etc/rig/rig.yaml   # the sensors' errors over time\n"
      "  rigctl history --reindex /var/lib/rig/sessions   # rebuild the records from the sessions");
  sub->add_option("serial", o->serial, "the INS serial number (all units when left out)");
  auto* json_flag = sub->add_flag("--json", o->as_json, "print JSON");
  sub->add_flag("--csv", o->as_csv, "print CSV")->excludes(json_flag);
  sub->add_option("--db", o->db,
                  "SQLite file, or PostgreSQL \"host=... dbname=...\" / postgresql:// URL");
  sub->add_option("--config", o->config, "read the database from this rig configuration");
  auto* drift_flag =
      sub->add_flag("--drift", o->drift,
                    "per axis: this calibration's result against the previous as-left, flagged "
                    "beyond 2 x their combined uncertainty (exit 1 when flagged)");
  sub->add_option("--html", o->html,
                  "with --drift: also write the unit's history per axis as a self-contained "
                  "HTML page with plots (as-found, as-left, drift bound, flagged points)");
  sub->add_flag(
         "--imu", o->imu,
         "the estimates of the sensors' own errors (bias, scale factor, non-orthogonality, ...): "
         "one "
         "line per parameter and session (with --csv one row each; --json holds them anyway)")
      ->excludes(drift_flag);
  sub->add_option("--reindex", o->reindex,
                  "record every finished session under DIR again (manifests are checked)");
  sub->callback([o, &status] {
    std::optional<std::int64_t> serial;
    if (!o->serial.empty()) {
      try {
        std::size_t used = 0;
        long long v = std::stoll(o->serial, &used, 0);
        if (used != o->serial.size() || v < 0 || v > 0xffffffffLL) throw std::out_of_range("");
        serial = v;
      } catch (const std::exception&) {
        return status.usage_error("history: serial " + shown_text(o->serial, 64) +
                                  " is not a number from 0 to 4294967295");
      }
    }
    if (o->drift && !serial) return status.usage_error("history --drift: give the unit's SERIAL");
    if (!o->html.empty() && !o->drift)
      return status.usage_error("history --html: the page is the drift's: add --drift");
    auto target = target_of(*o);
    if (!target) return status.usage_error(target.error().message());
    auto store = records::Store::open(*target);
    if (!store) return status.usage_error(store.error().message());
    if (!o->reindex.empty()) {
      status.exit_code = reindex(*store, o->reindex);
      return;
    }
    auto rows = store->history(serial);
    if (!rows) return status.usage_error(rows.error().message());
    if (o->drift) {
      status.exit_code = print_drift(*rows, *o, *serial, store->target());
      return;
    }
    if (o->imu && !o->as_json) return print_imu(*rows, *o);
    print_history(*rows, *o);
  });
}

}  // namespace rig::cli
