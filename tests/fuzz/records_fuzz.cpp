// Fuzz target: the results database's reader of a session's result.json
// (rig/session/session_record.hpp, parse_session and its imu_estimates_of) and the record's way
// into the database and back (rig/records/store.hpp, on an in-memory SQLite database).
//
// Input: a result.json text. Invariants:
//   - parse_session never throws and never crashes: a record, or an error whose message names
//     result.json;
//   - a record's estimates of the sensors' own errors are what rigd could have written: at most
//     64 estimates of at most 1024 parameters, each named in lower-case letters, digits and
//     _ + - (at most 64 characters), sigma and U not negative, a decision only with a
//     tolerance, the sensor "accel", "gyro" or "" and the kind never empty;
//   - to_json of a record dumps (invalid UTF-8 replaced);
//   - a record stored and read back holds the same estimates, value for value.
#include <exception>
#include <memory>
#include <string>

#include "rig/records/store.hpp"
#include "rig/session/session_record.hpp"
#include "tests/fuzz/fuzz_check.hpp"

namespace rr = rig::records;

namespace {

bool is_name(const std::string& n) {
  if (n.empty() || n.size() > 64) return false;
  for (char c : n)
    if (!((c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' || c == '+' || c == '-'))
      return false;
  return true;
}

void check_estimates(const rr::SessionRecord& r) {
  FUZZ_CHECK(r.imu_estimates.size() <= 64);
  for (const auto& e : r.imu_estimates) {
    FUZZ_CHECK(e.parameters.size() <= 1024);
    FUZZ_CHECK(e.captures >= 0);
    for (const auto& p : e.parameters) {
      FUZZ_CHECK(is_name(p.parameter), rig::fuzz::printable(p.parameter));
      FUZZ_CHECK(p.sigma >= 0 && p.expanded >= 0, p.parameter);
      FUZZ_CHECK(p.tolerance || !p.pass, p.parameter);
      FUZZ_CHECK(!p.near_limit || p.tolerance, p.parameter);
      FUZZ_CHECK(p.sensor.empty() || p.sensor == "accel" || p.sensor == "gyro", p.parameter);
      FUZZ_CHECK(!p.kind.empty(), p.parameter);
    }
  }
}

rr::Store* store() {
  static std::unique_ptr<rr::Store> s = [] {
    auto opened = rr::Store::open({rr::Target::Kind::sqlite, ":memory:"});
    FUZZ_CHECK(opened.ok(), opened.ok() ? std::string() : opened.error().message());
    return std::make_unique<rr::Store>(std::move(*opened));
  }();
  return s.get();
}

void check_round_trip(const rr::SessionRecord& r) {
  auto recorded = store()->record(r);
  FUZZ_CHECK(recorded.ok(), recorded.ok() ? std::string() : recorded.error().message());
  auto rows = store()->history(std::nullopt);
  FUZZ_CHECK(rows.ok() && rows->size() == 1,
             rows.ok() ? std::to_string(rows->size()) + " rows" : rows.error().message());
  const auto& back = rows->front().imu_estimates;
  FUZZ_CHECK(back.size() == r.imu_estimates.size());
  for (std::size_t i = 0; i < back.size(); ++i) {
    const auto &a = r.imu_estimates[i], &b = back[i];
    FUZZ_CHECK(a.name == b.name && a.model == b.model && a.captures == b.captures, a.name);
    FUZZ_CHECK(a.chi2 == b.chi2 && a.dof == b.dof && a.pass == b.pass, a.name);
    FUZZ_CHECK(a.parameters.size() == b.parameters.size(), a.name);
    for (std::size_t j = 0; j < a.parameters.size(); ++j) {
      const auto &p = a.parameters[j], &q = b.parameters[j];
      FUZZ_CHECK(p.parameter == q.parameter && p.kind == q.kind && p.term == q.term, p.parameter);
      FUZZ_CHECK(p.value == q.value && p.sigma == q.sigma && p.expanded == q.expanded, p.parameter);
      FUZZ_CHECK(p.tolerance == q.tolerance && p.pass == q.pass && p.unit == q.unit, p.parameter);
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(rig::fuzz::as_text(data, size));
  try {
    auto rec = rr::parse_session("S", "/sessions/S", text, "", "", "");
    if (!rec) {
      FUZZ_CHECK(rec.error().message().rfind("result.json", 0) == 0,
                 rig::fuzz::printable(rec.error().message()));
      return 0;
    }
    check_estimates(*rec);
    (void)rr::to_json(*rec).dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
    check_round_trip(*rec);
  } catch (const std::exception& e) {
    FUZZ_CHECK(false, std::string("threw: ") + e.what());
  }
  return 0;
}
