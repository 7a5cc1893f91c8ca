// Fuzz target: the procedure loader and validator (rig/procedure/procedure.hpp).
//
// Input: a procedure's YAML text. A first line "#set k=v k2=v2" (a YAML comment, so the text
// stays a procedure) also gives `--set` overrides. Invariants:
//   - parse_procedure and validate_text never throw and never crash, whatever the text;
//   - every diagnostic names the file, a line within the text (or 0) and a message;
//   - loading is deterministic, keeps the source text, and validate_text reports at least what
//     parse_procedure reported; a procedure that loads cleanly validates the same way through
//     validate() and validate_text();
//   - a loaded procedure is well formed: every step has a kind and a location in the file.
#include <algorithm>
#include <exception>
#include <string>

#include "rig/procedure/procedure.hpp"
#include "tests/fuzz/fuzz_check.hpp"

namespace rp = rig::procedure;

namespace {

const std::string kFile = "fuzz.yaml";

rp::Overrides overrides_from(std::string_view text) {
  rp::Overrides out;
  if (text.rfind("#set ", 0) != 0) return out;
  auto line = text.substr(
      5, text.find('\n') == std::string_view::npos ? std::string_view::npos : text.find('\n') - 5);
  std::size_t at = 0;
  while (at < line.size() && out.size() < 8) {
    auto end = line.find(' ', at);
    auto word = line.substr(at, end == std::string_view::npos ? std::string_view::npos : end - at);
    at = end == std::string_view::npos ? line.size() : end + 1;
    if (auto eq = word.find('='); eq != std::string_view::npos && eq > 0)
      out[std::string(word.substr(0, eq))] = std::string(word.substr(eq + 1));
  }
  return out;
}

void check_diagnostics(const std::vector<rp::Diagnostic>& diagnostics, int lines) {
  for (const auto& d : diagnostics) {
    FUZZ_CHECK(d.file == kFile, d.to_string());
    FUZZ_CHECK(d.line >= 0 && d.line <= lines + 1,
               d.to_string() + " (the text has " + std::to_string(lines) + " lines)");
    FUZZ_CHECK(!d.message.empty(), d.to_string());
    FUZZ_CHECK(!d.to_string().empty());
  }
}

void check_steps(const rp::Procedure& p, int lines) {
  for (auto phase : {rp::Phase::setup, rp::Phase::main, rp::Phase::teardown}) {
    for (const auto& step : p.steps(phase)) {
      FUZZ_CHECK(!step.kind().empty());
      FUZZ_CHECK(step.where.line >= 0 && step.where.line <= lines + 1, step.name);
    }
  }
  // Parameter strings are the file's bytes (not always UTF-8): dumped the way the session and
  // the API must dump them.
  (void)p.parameter_values().dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

rp::RigLimits limits_for(std::string_view text) {
  rp::RigLimits limits;
  if (text.size() % 2) {  // a 2-axis table with limited travel, half of the time
    limits.geometry.axes = 2;
    limits.travel[0] = {.min_deg = -170, .max_deg = 170};
  } else {
    limits.travel[1] = {.min_deg = -95, .max_deg = 95};
  }
  return limits;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text = rig::fuzz::as_text(data, size);
  const auto overrides = overrides_from(text);
  const int lines = int(std::count(text.begin(), text.end(), '\n')) + 1;
  const auto limits = limits_for(text);
  try {
    const auto loaded = rp::parse_procedure(text, kFile, overrides);
    FUZZ_CHECK(loaded.procedure.source_text == text);
    FUZZ_CHECK(loaded.procedure.file == kFile);
    check_diagnostics(loaded.diagnostics, lines);
    check_steps(loaded.procedure, lines);
    (void)rp::to_string(loaded.diagnostics);

    const auto again = rp::parse_procedure(text, kFile, overrides);
    FUZZ_CHECK(again.diagnostics == loaded.diagnostics, "loading is not deterministic");

    const auto checked = rp::validate_text(text, kFile, overrides, limits);
    check_diagnostics(checked.diagnostics, lines);
    for (const auto& d : loaded.diagnostics)
      FUZZ_CHECK(std::find(checked.diagnostics.begin(), checked.diagnostics.end(), d) !=
                     checked.diagnostics.end(),
                 "validate_text lost " + d.to_string());
    FUZZ_CHECK(!checked.message().empty());
    if (loaded.ok()) {
      const auto problems = rp::validate(loaded.procedure, limits);
      check_diagnostics(problems, lines);
      FUZZ_CHECK(problems.empty() == checked.ok(),
                 "validate() and validate_text() disagree: " + rp::to_string(problems) + " vs " +
                     checked.message());
    }
  } catch (const std::exception& e) {
    FUZZ_CHECK(false, std::string("exception escaped: ") + e.what());
  } catch (...) {
    FUZZ_CHECK(false, "a non-standard exception escaped");
  }
  return 0;
}
