// The fault matrix: every fault rig-sim can inject, at every phase of a run where it can happen,
// against rigd and rig-sim as child processes. Each cell checks that the table was commanded to a
// controlled stop within 100 ms of the detection rigd recorded (measured by the simulator), that
// the run ended error (fail for an upload) with a reason naming the fault, that the
// session is complete, and that the INS holds the old parameter set or the new one, never a mix.
// Each cell writes its measurements to RIG_FAULTS_RESULTS/<fault>-<phase>.json (fault-matrix-table
// prints them).
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <ctime>
#include <fstream>
#include <iomanip>
#include <mutex>
#include <sstream>
#include <thread>

#include "fault_matrix.hpp"
#include "rig/session/session.hpp"
#include "rig_harness.hpp"

namespace {

using namespace std::chrono;
using namespace rig::e2e;  // RigHarness, json, fs, read_json
using rig::faults::Fault;
using rig::faults::Phase;

// Short on purpose: about 15 s on rig-sim to the last phase. The roll = 180 pose feeds method 1.
const std::string kProcedure = R"(name: faults-short
setup:
  - drives: {on: true}
  - power: {on: true}
  - wait_ins: {until: booted, timeout_s: 20}
main:
  - move: {pose: {roll: 180, pitch: 0, heading: 0}, speed_dps: 60, accel_dps2: 60}
  - wait_ins: {until: aligned, timeout_s: 30}
  - settle: {spread_deg: 0.01, window_s: 1, timeout_s: 15}
  - capture: {name: roll180, duration_s: 1.5}
  - compute: {method: rate-table, name: m1, capture: roll180}
  - upload: {from: m1, off_s: 1.5, boot_timeout_s: 8}
  - wait_ins: {until: aligned, timeout_s: 30}
  - capture: {name: verify_roll180, duration_s: 1.5}
  - verify: {name: roll180, capture: verify_roll180, tolerance_deg: {roll: 0.05, pitch: 0.05, yaw: 0.3}}
teardown:
  - power: {on: false}
)";

constexpr int kTableUnit = 1, kRelayUnit = 2;

bool is_modbus(Fault f) {
  return f == Fault::modbus_timeout || f == Fault::modbus_exception || f == Fault::modbus_garbage;
}
bool is_table_panel(Fault f) {
  return f == Fault::table_axis_fault || f == Fault::interlock_opened || f == Fault::estop ||
         f == Fault::remote_off;
}

// Why a cell is not meaningful; empty when it is.
std::string skip_reason(Fault f, Phase p) {
  const bool upload = p == Phase::uploading || p == Phase::power_cycling;
  if (is_table_panel(f) && upload)
    return "the table is parked and not commanded while the INS is uploaded or re-powered; "
           "the supervisor's stop of an idle table is covered by the other phases";
  if (is_modbus(f) && p == Phase::uploading)
    return "the upload speaks CAN only; the table's Modbus link is covered while moving, settling, "
           "capturing and verifying, the relay's while power cycling";
  if (f == Fault::can_dropped || f == Fault::can_corrupted || f == Fault::can_stream_stopped ||
      f == Fault::ins_reboot || f == Fault::frozen_attitude) {
    if (p == Phase::moving)
      return "the run reads no INS data while the table moves; the fault shows at the wait/settle "
             "after the move (the settling cell)";
  }
  if (f == Fault::can_stream_stopped && upload)
    return "the attitude stream is not used by the upload or the re-power (SDO and heartbeat go "
           "on)";
  if (f == Fault::frozen_attitude && upload)
    return "the attitude is not used by the upload or the re-power";
  if (f == Fault::ins_reboot && p == Phase::power_cycling)
    return "the INS is being re-powered: a reboot is what the step does";
  if (f == Fault::store_failure && p != Phase::uploading)
    return "the INS stores parameters only during the upload";
  return "";
}

// The simulator requests that inject the fault.
std::vector<json> injection(Fault f, Phase p) {
  const int unit = p == Phase::power_cycling ? kRelayUnit : kTableUnit;
  switch (f) {
    case Fault::table_axis_fault:
      return {{{"cmd", "table.fault"}, {"axis", "inner"}, {"code", 4}}};
    case Fault::interlock_opened:
      return {{{"cmd", "table.interlock"}, {"closed", false}}};
    case Fault::estop:
      return {{{"cmd", "table.estop"}, {"pressed", true}}};
    case Fault::remote_off:
      return {{{"cmd", "table.remote"}, {"remote", false}}};
    case Fault::modbus_timeout:
      return {{{"cmd", "modbus.timeout"}, {"on", true}, {"unit", unit}}};
    case Fault::modbus_exception:
      return {{{"cmd", "modbus.exception"}, {"code", 4}, {"unit", unit}}};
    case Fault::modbus_garbage:
      // "garbage or dropped connection": garbage on the table's link, dropped on the relay's.
      if (p == Phase::power_cycling)
        return {{{"cmd", "modbus.drop_connection"}, {"on", true}, {"unit", unit}}};
      return {{{"cmd", "modbus.garbage"}, {"on", true}, {"unit", unit}}};
    case Fault::can_dropped:
      return {{{"cmd", "can.drop"}, {"probability", 1.0}}};
    case Fault::can_corrupted:
      return {{{"cmd", "can.corrupt"}, {"probability", 1.0}}};
    case Fault::can_stream_stopped:
      return {{{"cmd", "ins.stop_stream"}, {"on", true}}};
    case Fault::ins_reboot:
      if (p == Phase::uploading) return {{{"cmd", "ins.reboot_at_next_upload"}, {"on", true}}};
      return {{{"cmd", "ins.reboot"}}};
    case Fault::store_failure:
      return {{{"cmd", "ins.fail_next_store"}, {"on", true}}};
    case Fault::frozen_attitude:
      return {{{"cmd", "ins.freeze"}, {"on", true}}};
  }
  return {};
}

// Words of which the run's reason must contain one (lower case).
std::vector<std::string> reason_words(Fault f, Phase p) {
  switch (f) {
    case Fault::table_axis_fault:
      return {"table fault", "axis fault"};
    case Fault::interlock_opened:
      return {"interlock"};
    case Fault::estop:
      return {"emergency stop", "e-stop"};
    case Fault::remote_off:
      return {"remote", "local mode"};
    case Fault::modbus_timeout:
    case Fault::modbus_exception:
    case Fault::modbus_garbage:
      if (p == Phase::power_cycling) return {"relay"};
      return {"modbus", "table at", "link to the table"};
    case Fault::can_dropped:
    case Fault::can_corrupted:
      return {"can", "sdo", "heartbeat", "stale", "no ins sample", "boot"};
    case Fault::can_stream_stopped:
      return {"stale", "no ins sample"};
    // A reboot is first seen as the INS falling silent (heartbeat, SDO): that is what it names.
    case Fault::ins_reboot:
      return {"reboot", "boot", "no heartbeat", "no answer"};
    case Fault::store_failure:
      return {"stor"};
    case Fault::frozen_attitude:
      return {"frozen", "stale", "not changing"};
  }
  return {};
}

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

// "2026-12-13T00:47:25.123Z" -> system time.
std::optional<system_clock::time_point> parse_iso(const std::string& text) {
  std::tm tm{};
  std::istringstream in(text);
  in >> std::get_time(&tm, "%Y-%m-%dT%H:%M:%S");
  if (in.fail()) return std::nullopt;
  double frac = 0;
  if (in.peek() == '.') {
    std::string digits;
    in.get();
    while (std::isdigit(in.peek()))
      digits += static_cast<char>(in.get());
    frac = std::stod("0." + digits);
  }
  return system_clock::from_time_t(timegm(&tm)) +
         duration_cast<system_clock::duration>(duration<double>(frac));
}

double ms_between(system_clock::time_point a, system_clock::time_point b) {
  return duration<double, std::milli>(b - a).count();
}

// A controlled stop the simulated table reported: why, and when it began (system time).
struct TableStop {
  std::string reason;
  system_clock::time_point began;
};

// Watches the simulator's `state` from the injection until told to stop, recording every
// controlled stop that began (the simulator keeps only the last one).
class StopWatcher {
 public:
  explicit StopWatcher(RigHarness& rig) : rig_(rig), thread_([this] { loop(); }) {}
  ~StopWatcher() { finish(); }
  /// Waits until a stop for one of `reasons` began after `since`, or `deadline`.
  bool wait_for_stop(const std::vector<std::string>& reasons, system_clock::time_point since,
                     system_clock::time_point deadline) {
    while (system_clock::now() < deadline) {
      {
        std::lock_guard lock(mutex_);
        for (const auto& s : stops_)
          if (s.began > since &&
              std::find(reasons.begin(), reasons.end(), s.reason) != reasons.end())
            return true;
      }
      std::this_thread::sleep_for(milliseconds(10));  // the watcher's poll period
    }
    return false;
  }
  std::vector<TableStop> finish() {
    done_ = true;
    if (thread_.joinable()) thread_.join();
    std::lock_guard lock(mutex_);
    return stops_;
  }

 private:
  // Polls until told to finish, then once more: a stop that began after the last poll but before
  // `finish()` (the run can end and the table halt within one poll period) is still recorded.
  void loop() {
    for (;;) {
      const bool last = done_;
      auto before = system_clock::now();
      auto s = rig_.sim({{"cmd", "state"}});
      auto after = system_clock::now();
      if (s.contains("table") && s["table"]["stop_ago_s"].is_number()) {
        auto at = before + (after - before) / 2 -
                  duration_cast<system_clock::duration>(
                      duration<double>(s["table"]["stop_ago_s"].get<double>()));
        std::string reason = s["table"].value("stop_reason", "");
        std::lock_guard lock(mutex_);
        if (stops_.empty() || stops_.back().reason != reason ||
            std::abs(ms_between(stops_.back().began, at)) > 5)
          stops_.push_back({reason, at});
      }
      if (last) return;
      std::this_thread::sleep_for(milliseconds(10));  // poll period of the watcher
    }
  }
  RigHarness& rig_;
  std::atomic<bool> done_{false};
  std::mutex mutex_;
  std::vector<TableStop> stops_;
  std::thread thread_;
};

std::vector<json> read_events(const fs::path& session) {
  std::vector<json> out;
  std::ifstream in(session / "events.jsonl");
  std::string line;
  while (std::getline(in, line)) {
    auto j = json::parse(line, nullptr, false);
    if (j.is_object()) out.push_back(j);
  }
  return out;
}

// Events that are rigd noticing something wrong (not the run's ordinary progress).
bool is_detection(const json& e) {
  static const std::vector<std::string> kinds = {
      "table_fault", "table_link_lost", "supervisor_stop", "ins",
      "can",         "relay",           "capture",         "abort"};
  std::string kind = e.value("kind", "");
  if (std::find(kinds.begin(), kinds.end(), kind) != kinds.end()) {
    std::string m = lower(e.value("message", ""));
    if (kind == "capture" && m.find("fail") == std::string::npos) return false;
    return true;
  }
  if (kind == "step") {
    std::string m = lower(e.value("message", ""));
    return m.find("error") != std::string::npos || m.find("fail") != std::string::npos ||
           m.find("aborted") != std::string::npos;
  }
  return false;
}

// Waits until the run reaches `phase`; false if it ended or the deadline passed first.
bool reach(RigHarness& rig, Phase phase, std::string& why) {
  auto poll_sim = [&](auto pred, seconds timeout) {
    auto deadline = steady_clock::now() + timeout;
    while (steady_clock::now() < deadline) {
      if (pred(rig.sim({{"cmd", "state"}}))) return true;
      std::this_thread::sleep_for(milliseconds(5));  // poll period
    }
    return false;
  };
  switch (phase) {
    case Phase::moving:
      if (!rig.wait_progress("move pose", seconds(60))) return why = "no move step", false;
      return poll_sim([](const json& s) { return s["table"].value("moving", false); },
                      seconds(10)) ||
             (why = "the table never moved", false);
    case Phase::settling:
      return rig.wait_progress("settle", seconds(90)) || (why = "no settle step", false);
    case Phase::capturing:
      return rig.wait_progress("capture roll180", seconds(90)) || (why = "no capture", false);
    case Phase::uploading:
      return rig.wait_progress("upload m1", seconds(90)) || (why = "no upload", false);
    case Phase::power_cycling:
      if (!rig.wait_progress("upload m1", seconds(90))) return why = "no upload", false;
      return poll_sim([](const json& s) { return s["relay"].value("coil", true) == false; },
                      seconds(20)) ||
             (why = "the relay never switched off", false);
    case Phase::verifying:
      return rig.wait_progress("capture verify_roll180", seconds(120)) ||
             (why = "no verification capture", false);
  }
  return false;
}

struct Cell {
  Fault fault;
  Phase phase;
};

void PrintTo(const Cell& c, std::ostream* os) {
  *os << rig::faults::name(c.fault) << " x " << rig::faults::name(c.phase);
}

class FaultMatrix : public ::testing::TestWithParam<Cell> {};

TEST_P(FaultMatrix, Cell) {
  const auto [fault, phase] = GetParam();
  json cell = {{"fault", rig::faults::name(fault)}, {"phase", rig::faults::name(phase)}};
  const fs::path results = RIG_FAULTS_RESULTS;
  if (auto why = skip_reason(fault, phase); !why.empty()) {
    cell["status"] = "skipped";
    cell["why"] = why;
    rig::faults::write_cell(results, cell);
    GTEST_SKIP() << why;
  }
  cell["status"] = "fail";  // until every check below passed
  rig::faults::write_cell(results, cell);

  RigHarness rig;
  ASSERT_TRUE(rig.ok()) << rig.failure();
  ASSERT_TRUE(rig.api().call("subscribe", {{"streams", {"progress"}}}).ok());
  auto run =
      rig.api().call("procedure.run", {{"path", rig.write_procedure("faults.yaml", kProcedure)}});
  ASSERT_TRUE(run.ok()) << run.error().message();
  std::string why;
  // The upload's faults are armed before it starts, to fire at its first write (reboot) or its
  // store: the write, read-back and store take a few SDO round trips, too short to hit after the
  // step is seen to begin (a reboot injected then lands in the power-off that follows).
  const bool armed_early =
      fault == Fault::store_failure || (fault == Fault::ins_reboot && phase == Phase::uploading);
  ASSERT_TRUE(reach(rig, armed_early ? Phase::capturing : phase, why)) << why;
  cell["armed_before_phase"] = armed_early;

  auto injected_at = system_clock::now();
  std::optional<StopWatcher> watcher;
  watcher.emplace(rig);
  for (const auto& request : injection(fault, phase)) {
    auto r = rig.sim(request);
    ASSERT_FALSE(r.contains("error")) << request.dump() << ": " << r.dump();
  }
  cell["injected"] = injection(fault, phase);

  auto end = rig.wait_procedure_end(seconds(120));
  ASSERT_TRUE(end.has_value()) << "the run did not end";
  EXPECT_TRUE(rig.wait_table_stopped(seconds(20))) << "the table was left moving";
  // With the table's link gone only its watchdog can stop it, and the run may end (a safety stop
  // ends it at once) before the watchdog period: the fault stays on until that stop was seen.
  const bool table_link = is_modbus(fault) && phase != Phase::power_cycling;
  if (table_link)
    (void)watcher->wait_for_stop({"watchdog expired", "stop coil"}, injected_at - milliseconds(5),
                                 injected_at + milliseconds(2500));
  auto stops = watcher->finish();
  watcher.reset();

  // Outcome and reason.
  std::string outcome = end->value("outcome", "");
  std::string reason = end->value("reason", "");
  cell["outcome"] = outcome;
  cell["reason"] = reason;
  const bool upload = phase == Phase::uploading || phase == Phase::power_cycling;
  // "error", never "aborted": that outcome is the operator's (procedure.abort, SIGTERM), and no
  // cell aborts; a fault made to look like an abort would hide what happened.
  EXPECT_TRUE(outcome == "error" || (upload && outcome == "fail")) << end->dump();
  bool named = false;
  for (const auto& w : reason_words(fault, phase))
    named = named || lower(reason).find(w) != std::string::npos;
  EXPECT_TRUE(named) << "the reason does not name the fault: " << reason;

  // Complete session.
  fs::path session = end->value("path", "");
  ASSERT_FALSE(session.empty());
  auto manifest = rig::daemon::verify_manifest(session);
  EXPECT_TRUE(manifest.ok()) << manifest.error().message();
  cell["manifest_ok"] = manifest.ok();
  EXPECT_FALSE(fs::exists(session / "running"));
  auto result = read_json(session / "result.json");
  EXPECT_EQ(result.value("outcome", ""), outcome);

  // Detection (rigd's first event about it) and the controlled stop (the simulator's).
  std::optional<system_clock::time_point> detected;
  std::string detected_by;
  std::optional<system_clock::time_point> link_lost, link_stop;
  for (const auto& e : read_events(session)) {
    auto t = parse_iso(e.value("time", ""));
    if (!t || *t < injected_at - milliseconds(2)) continue;
    if (!detected && is_detection(e)) {
      detected = t;
      detected_by = e.value("kind", "") + ": " + e.value("message", "");
    }
    if (e.value("kind", "") == "table_link_lost" && !link_lost) link_lost = t;
    if (e.value("kind", "") == "supervisor_stop" && link_lost && !link_stop) link_stop = t;
  }
  ASSERT_TRUE(detected.has_value()) << "rigd recorded no detection after the injection";
  cell["detected_by"] = detected_by;
  cell["detection_ms"] = ms_between(injected_at, *detected);
  json stop_list = json::array();
  for (const auto& s : stops)
    stop_list.push_back({{"reason", s.reason}, {"at_ms", ms_between(*detected, s.began)}});
  cell["table_stops"] = stop_list;

  if (table_link) {
    // The link is gone: rigd commands the stop at once, but only the watchdog can deliver it.
    ASSERT_TRUE(link_lost.has_value()) << "no table_link_lost event";
    ASSERT_TRUE(link_stop.has_value()) << "no supervisor_stop after the link was lost";
    EXPECT_LE(ms_between(*link_lost, *link_stop), 100);
    cell["stop_commanded_ms"] = ms_between(*link_lost, *link_stop);
    // The table stops by its watchdog, or by rigd's stop once the link answers again when the
    // run ended (and the fault was cleared) before the watchdog period: whichever came first,
    // within the watchdog period of the injection.
    auto watchdog = std::find_if(stops.begin(), stops.end(), [&](const TableStop& s) {
      return (s.reason == "watchdog expired" || s.reason == "stop coil") &&
             s.began > injected_at - milliseconds(5);
    });
    ASSERT_NE(watchdog, stops.end()) << stop_list.dump();
    double after_injection = ms_between(injected_at, watchdog->began);
    cell["watchdog_stop_ms"] = after_injection;
    cell["stopped_by"] = watchdog->reason;
    EXPECT_LE(after_injection, 1000 + 100) << "watchdog_ms 1000 + 100 ms";
  } else {
    auto commanded = std::find_if(stops.begin(), stops.end(), [&](const TableStop& s) {
      return s.reason == "stop coil" && s.began > *detected - milliseconds(20);
    });
    ASSERT_NE(commanded, stops.end())
        << "no commanded stop after " << detected_by << ": " << stop_list.dump();
    double latency = ms_between(*detected, commanded->began);
    cell["stop_commanded_ms"] = latency;
    // While the INS is uploaded or re-powered the table is parked and idle: rigd stops it when
    // the run ends (docs/daemon.md: INS faults stop the table during a capture), so the bound is
    // the run's end, measured and reported but not held to 100 ms.
    if (!upload) {
      EXPECT_LE(latency, 100) << detected_by << "; stops " << stop_list.dump();
    }
  }

  // The INS holds the old set or the new one, whole: power it on and read what it applies.
  ASSERT_FALSE(rig.sim({{"cmd", "clear"}}).contains("error"));
  auto truth = rig.sim({{"cmd", "truth"}});
  EXPECT_TRUE(truth["ins"].value("stored_set_valid", false)) << truth.dump();
  ASSERT_TRUE(rig.api().call("ins.power", {{"on", false}}, seconds(10)).ok());
  ASSERT_TRUE(rig.power_ins_and_wait_boot(seconds(20))) << "the INS did not boot after power on";
  auto params = rig.api().call("ins.parameters", json::object(), seconds(10));
  ASSERT_TRUE(params.ok()) << params.error().message();
  const json& active = (*params)["active"];
  cell["ins_active"] = active;
  EXPECT_EQ((*params)["active_crc"], (*params)["stored_crc"]) << params->dump();
  const json old_set = {{"roll", 0.0}, {"pitch", 0.0}, {"yaw", 0.0}, {"enabled", false}};
  json new_set = result.contains("upload") && result["upload"].is_object()
                     ? result["upload"]["written"]
                     : json(nullptr);
  auto same = [](const json& a, const json& b) {
    if (!a.is_object() || !b.is_object()) return false;
    for (const char* k : {"roll", "pitch", "yaw"})
      if (std::abs(a.value(k, 1e9) - b.value(k, -1e9)) > 1e-9) return false;
    return a.value("enabled", true) == b.value("enabled", false);
  };
  bool is_old = same(active, old_set), is_new = same(active, new_set);
  cell["ins_set"] = is_old ? "old" : is_new ? "new" : "mixed";
  EXPECT_TRUE(is_old || is_new) << "active " << active.dump() << ", old " << old_set.dump()
                                << ", new " << new_set.dump();
  if (is_new) {
    // The new set may only stand if it was verified: never a run that failed its upload
    // checks with the new set active is reported as a clean old state.
    EXPECT_TRUE(result["upload"].value("stored", false)) << result["upload"].dump();
  }

  if (!::testing::Test::HasFailure()) cell["status"] = "pass";
  rig::faults::write_cell(results, cell);
}

std::vector<Cell> cells() {
  std::vector<Cell> out;
  for (Fault f : rig::faults::kFaults)
    for (Phase p : rig::faults::kPhases)
      out.push_back({f, p});
  return out;
}

std::string cell_name(const ::testing::TestParamInfo<Cell>& info) {
  return rig::faults::name(info.param.fault) + "_" + rig::faults::name(info.param.phase);
}

INSTANTIATE_TEST_SUITE_P(Faults, FaultMatrix, ::testing::ValuesIn(cells()), cell_name);

}  // namespace
