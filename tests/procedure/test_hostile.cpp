// Hostile procedure files, by family (docs/robustness.md): what the YAML tree would hide (a
// duplicate key, an anchor or alias, the merge key, a second document), a name that cannot name
// a session, and a path that names something other than a procedure file. Each ends in a
// diagnostic with its line, never in a crash, a hang or a silently different procedure.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <future>
#include <string>
#include <vector>

#include "rig/base/text_file.hpp"
#include "rig/procedure/procedure.hpp"
#include "tests/base/special_files.hpp"

namespace rp = rig::procedure;
namespace fs = std::filesystem;

namespace {

rp::RigLimits limits() {
  rp::RigLimits l;
  l.travel[1] = {.min_deg = -95, .max_deg = 95};
  return l;
}

rp::Validation check(const std::string& text, const rp::Overrides& overrides = {}) {
  return rp::validate_text(text, "x.yaml", overrides, limits());
}

::testing::AssertionResult refused(const rp::Validation& v, int line, const std::string& text) {
  if (v.ok()) return ::testing::AssertionFailure() << "validated: " << v.message();
  for (const auto& d : v.diagnostics)
    if (d.line == line && d.message.find(text) != std::string::npos)
      return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure()
         << "no diagnostic at line " << line << " with '" << text << "'; got:\n"
         << v.message();
}

const std::string kSetup =
    "setup:\n"
    "  - drives: {on: true}\n"
    "  - power: {on: true}\n";

// The probe's reproducer: the result of merging two edits, whose second main would be dropped.
TEST(ProcedureHostile, TwoMainSectionsAreRefusedNotMerged) {
  const std::string text = "name: merged\n" + kSetup +
                           "main:\n"
                           "  - move: {pose: {roll: 0, pitch: 0, heading: 0}}\n"
                           "  - capture: {name: h0, duration_s: 2}\n"
                           "main:\n"
                           "  - move: {pose: {roll: 180, pitch: 0, heading: 0}}\n"
                           "  - capture: {name: roll180, duration_s: 2}\n";
  auto v = check(text);
  EXPECT_TRUE(refused(v, 8,
                      "duplicate key 'main' (first at line 5): merge the two sections or "
                      "remove one"));
  auto loaded = rp::parse_procedure(text, "x.yaml", {});
  EXPECT_FALSE(loaded.ok());
}

TEST(ProcedureHostile, ADuplicateKeyAnywhereIsRefusedWithBothLines) {
  const std::string main = "main:\n  - power: {on: false}\n";
  EXPECT_TRUE(
      refused(check("name: a\nname: b\n" + main), 2, "duplicate key 'name' (first at line 1)"));
  EXPECT_TRUE(refused(check("name: a\nparameters:\n  s: {default: 1, type: number}\n"
                            "  s: {default: 2, type: number}\n" +
                            main),
                      4, "duplicate key 's' (first at line 3)"));
  EXPECT_TRUE(refused(check("name: a\n" + kSetup +
                            "main:\n  - move: {pose: {roll: 0, pitch: 0, heading: 0}, "
                            "speed_dps: 5, speed_dps: 50}\n"),
                      6, "duplicate key 'speed_dps'"));
  EXPECT_TRUE(refused(check("name: a\n" + main + "teardown:\n  - power: {on: false, on: true}\n"),
                      5, "duplicate key 'on'"));
  EXPECT_TRUE(refused(check("name: a\n" + main +
                            "teardown:\n  - power: {on: false}\n    stop_on_failure: true\n"
                            "    stop_on_failure: false\n"),
                      7, "duplicate key 'stop_on_failure' (first at line 6)"));
}

TEST(ProcedureHostile, AnchorsAliasesMergeKeysAndSecondDocumentsAreRefused) {
  const std::string main = "main:\n  - power: {on: false}\n";
  // The shape the fuzz corpus keeps (tests/fuzz/corpus/procedure/alias).
  EXPECT_TRUE(refused(check("name: x\ns: &s\n  - power: {on: true}\nmain: *s\nteardown: *s\n"), 2,
                      "anchors and aliases (&name, *name) are not accepted"));
  EXPECT_TRUE(refused(check("name: a\ndefaults:\n  <<: {capture: {duration_s: 5}}\n" + main), 3,
                      "the merge key '<<' is not accepted"));
  EXPECT_TRUE(
      refused(check("name: a\n" + main + "---\nname: b\n" + main), 4, "a second YAML document"));
}

TEST(ProcedureHostile, ASetValueIsParsedByTheSameEntry) {
  const std::string text = "name: a\nparameters:\n  headings: {default: [0, 180], type: list}\n" +
                           kSetup + "main:\n  - power: {on: false}\n";
  auto dup = check(text, {{"headings", "{a: 1, a: 2}"}});
  EXPECT_TRUE(refused(dup, 3, "duplicate key 'a'")) << dup.message();
  auto alias = check(text, {{"headings", "[&a 1, *a]"}});
  EXPECT_TRUE(refused(alias, 3, "anchor"));
}

TEST(ProcedureHostile, TheNameIsBoundedAtValidateTime) {
  const std::string rest = "\nmain:\n  - power: {on: false}\n";
  EXPECT_TRUE(check("name: full-calibration_2" + rest).ok());
  EXPECT_TRUE(check("name: " + std::string(64, 'n') + rest).ok());
  for (const std::string& bad :
       std::vector<std::string>{std::string(65, 'n'), "my calibration", "../x", "a.b", "\"\""}) {
    auto v = check("name: " + bad + rest);
    EXPECT_TRUE(refused(v, 1, "is not allowed: it names the procedure's sessions")) << bad;
    EXPECT_TRUE(refused(v, 1, "1 to 64 letters, digits, '-' or '_'")) << bad;
  }
  // A megabyte of name: refused with a message of bounded length, not a megabyte of message.
  auto huge = check("name: " + std::string(1 << 20, 'x') + rest);
  EXPECT_TRUE(refused(huge, 1, "is not allowed"));
  EXPECT_LT(huge.message().size(), 1000u);
  auto control = check("name: \"a\\e[2Jb\"" + rest);
  EXPECT_TRUE(refused(control, 1, "'a?[2Jb'"));
}

TEST(ProcedureHostile, QuotedFileTextIsShownHarmlessly) {
  // Unknown keys, wrong values, unknown step kinds: quoted through shown_text.
  const std::string big(100000, 'k');
  auto v = check("name: a\nmain:\n  - power: {on: false, " + big + ": 1}\n  - " + big +
                 ": {}\n  - power: {on: \"" + big + "\"}\n");
  EXPECT_FALSE(v.ok());
  EXPECT_LT(v.message().size(), 2000u) << v.message().size();
  auto esc = check("name: a\nmain:\n  - power: {\"\\e]0;x\\a\": 1}\n");
  EXPECT_EQ(esc.message().find('\x1b'), std::string::npos);
}

TEST(ProcedureHostile, APathThatIsNotAProcedureFileIsRefusedWithoutBlocking) {
  const auto dir =
      fs::temp_directory_path() / ("rig-procedure-hostile-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  rig::test::SpecialFiles special(dir, rig::file_kind::procedure.max_bytes + 1);
  for (const auto& c : special.cases()) {
    auto done = std::async(std::launch::async, [&] {
      return std::make_pair(rp::validate_file(c.path.string(), {}, limits()),
                            rp::load_procedure(c.path.string(), {}));
    });
    ASSERT_EQ(done.wait_for(std::chrono::seconds(10)), std::future_status::ready) << c.name;
    auto [v, p] = done.get();
    EXPECT_FALSE(v.ok()) << c.name;
    EXPECT_NE(v.message().find(c.says), std::string::npos) << c.name << ": " << v.message();
    ASSERT_FALSE(p) << c.name;
    EXPECT_NE(p.error().message().find(c.says), std::string::npos) << p.error().message();
  }
  fs::remove_all(dir);
}

}  // namespace
