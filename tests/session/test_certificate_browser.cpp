// Slow: a short calibration on rig-sim (level pair, roll 180, upload, verify), then
// - the session holds report.html, ins.dbc and ins.eds, listed in its manifest;
// - `rigctl report --html --pdf` writes the certificate, and Debian's Chromium (Selenium) loads
//   it with no console error, every plot holds the points of its capture, the PDF has a page
//   per sheet (check_certificate.py);
// - the session's can.log decoded with its ins.dbc by canmatrix gives the attitude of the
//   capture CSVs (decode_can_log.py), and its ins.eds read as an INI file has the objects of
//   ICD B with their types (check_eds.py);
// - `rigctl history SERIAL --drift --html` of the unit (this session as rigd recorded it, and
//   two earlier calibrations of the same unit, one of them before a 0.05 deg shift of the mount)
//   loads in Chromium with no console error and one point per record per axis
//   (check_certificate.py --drift).
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <fstream>
#include <string>

#include "rig/records/store.hpp"
#include "rig/session/recorder.hpp"
#include "rig/session/session.hpp"
#include "rig_harness.hpp"

namespace {

using namespace std::chrono;
using rig::e2e::json;
using rig::e2e::RigHarness;
namespace fs = std::filesystem;

const std::string kProcedure = R"(name: certificate-check
setup:
  - drives: {on: true}
  - power: {on: true}
  - wait_ins: {until: booted, timeout_s: 30}
  - upload: {disable: true, off_s: 1, boot_timeout_s: 30}
main:
  - move: {pose: {roll: 0, pitch: 0, heading: 0}, speed_dps: 60, accel_dps2: 60}
  - wait_ins: {until: aligned, timeout_s: 120}
  - capture: {name: h0, duration_s: 1}
  - move: {pose: {roll: 0, pitch: 0, heading: 180}, speed_dps: 60, accel_dps2: 60}
  - wait_ins: {until: aligned, timeout_s: 120}
  - capture: {name: h180, duration_s: 1}
  - move: {pose: {roll: 180, pitch: 0, heading: 0}, speed_dps: 60, accel_dps2: 60}
  - wait_ins: {until: aligned, timeout_s: 120}
  - capture: {name: roll180, duration_s: 1.5}
  - compute: {method: rate-table, name: m1, capture: roll180}
  - compute: {method: level-reversal, name: m2, before: h0, after: h180}
  - upload: {from: m1, off_s: 1}
  - wait_ins: {until: aligned, timeout_s: 120}
  - capture: {name: verify_roll180, duration_s: 1}
  - verify: {name: roll180, capture: verify_roll180}
  - report: {compare: [m1, m2], final: m1}
teardown:
  - power: {on: false}
)";

int run(const std::string& command) {
  const int rc = std::system(command.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

std::string read(const fs::path& p) {
  std::ifstream in(p);
  return std::string((std::istreambuf_iterator<char>(in)), {});
}

TEST(CertificateInChromium, ASessionsCertificateAndCanLogReadByOutsideTools) {
  RigHarness rig;
  ASSERT_TRUE(rig.ok()) << rig.failure();
  auto started =
      rig.api().call("procedure.run", {{"path", rig.write_procedure("cert.yaml", kProcedure)}});
  ASSERT_TRUE(started.ok()) << started.error().message();
  auto end = rig.wait_procedure_end(seconds(200));
  ASSERT_TRUE(end.has_value());
  ASSERT_EQ(end->value("outcome", ""), "pass") << end->dump();
  const fs::path session = end->value("path", "");

  // rigd wrote the certificate and the INS files into the session, listed in its manifest.
  ASSERT_TRUE(rig::daemon::verify_manifest(session).ok());
  const std::string manifest = read(session / "MANIFEST.sha256");
  for (const char* file : {"  report.html\n", "  ins.dbc\n", "  ins.eds\n"})
    EXPECT_NE(manifest.find(file), std::string::npos) << file;
  const std::string in_session = read(session / "report.html");
  EXPECT_NE(in_session.find("written after this page"), std::string::npos);
  const auto result = json::parse(read(session / "result.json"), nullptr, false);
  ASSERT_TRUE(result.contains("uncertainty_budget"));
  EXPECT_TRUE(result["uncertainty_budget"]["methods"].contains("m1"));

  const fs::path html = rig.dir() / "cert.html", pdf = rig.dir() / "cert.pdf";
  ASSERT_EQ(run(std::string(RIGCTL_BIN) + " report " + session.string() + " --html " +
                html.string() + " --pdf " + pdf.string()),
            0);
  EXPECT_EQ(run("/usr/bin/python3 " RIG_TESTS_SESSION_DIR "/check_certificate.py " + html.string() +
                " " + pdf.string() + " " + session.string()),
            0);
  EXPECT_EQ(run("/usr/bin/python3 " RIG_TESTS_SESSION_DIR "/decode_can_log.py " + session.string() +
                " 2>/dev/null"),
            0);
  EXPECT_EQ(run("/usr/bin/python3 " RIG_TESTS_SESSION_DIR "/check_eds.py " +
                (session / "ins.eds").string()),
            0);
  // The unit's drift page: the session as rigd recorded it, after two earlier calibrations of
  // the same unit, the first of which left a set 0.05 deg away in roll (the second's drift is
  // flagged).
  auto recorded = rig::daemon::load_session_record(session);
  ASSERT_TRUE(recorded.ok()) << recorded.error().message();
  ASSERT_TRUE(recorded->ins_serial.has_value());
  const fs::path db = rig.dir() / "drift.sqlite";
  auto store = rig::records::Store::open({rig::records::Target::Kind::sqlite, db.string()});
  ASSERT_TRUE(store.ok()) << store.error().message();
  ASSERT_TRUE(store->record(*recorded).ok());
  for (int months = 1; months <= 2; ++months) {
    auto earlier = *recorded;
    earlier.session_id = recorded->session_id + "-earlier-" + std::to_string(months);
    earlier.started = "2026-0" + std::to_string(3 - months) + "-01T10:00:00.000Z";
    const double shift = months == 2 ? 0.05 : 0.0;
    if (earlier.misalignment_deg.roll) *earlier.misalignment_deg.roll += shift;
    for (auto& up : earlier.uploads)
      if (up.after && up.after->deg.roll) *up.after->deg.roll += shift;
    ASSERT_TRUE(store->record(earlier).ok());
  }
  const std::string serial = std::to_string(*recorded->ins_serial);
  const fs::path page = rig.dir() / "drift.html", history = rig.dir() / "history.json",
                 drift = rig.dir() / "drift.json";
  const std::string history_cmd =
      std::string(RIGCTL_BIN) + " history " + serial + " --db " + db.string();
  ASSERT_EQ(run(history_cmd + " --json > " + history.string()), 0);
  EXPECT_EQ(run(history_cmd + " --drift --json > " + drift.string()), 1);  // 1: flagged
  EXPECT_EQ(run(history_cmd + " --drift --html " + page.string() + " > /dev/null"), 1);
  EXPECT_EQ(run("/usr/bin/python3 " RIG_TESTS_SESSION_DIR "/check_certificate.py --drift " +
                page.string() + " " + history.string() + " " + drift.string()),
            0);

  // A session that is not one: one line, exit 2.
  EXPECT_EQ(run(std::string(RIGCTL_BIN) + " report " + rig.dir().string() + " --html " +
                html.string() + " 2>/dev/null"),
            2);
}

}  // namespace
