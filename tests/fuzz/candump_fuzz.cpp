// Fuzz target: the candump log parser and reader (drivers/can/candump_log.hpp).
//
// Input: a log file's bytes. Invariants:
//   - parse_candump_line returns an entry or an error naming the line, never crashes;
//   - an accepted line has a valid frame (len <= 8, id in range for its kind, remote and error
//     exclusive) and an interface of 1-15 characters without ' ' or '#';
//   - round trip: format_candump_line(entry) parses to the same time, interface and frame, and
//     writes the same number of seconds the line had (no silent wrap of a long SECS field);
//   - CandumpReader over the same bytes as a file yields exactly the entries and errors of
//     parse_candump_line on each non-empty, non-comment line, in order.
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "drivers/can/candump_log.hpp"
#include "tests/fuzz/fuzz_check.hpp"

using rig::fuzz::printable;

namespace {

std::string canonical_seconds(std::string_view line) {
  const auto start = line.find('(') + 1, dot = line.find('.');
  auto secs = line.substr(start, dot - start);
  while (secs.size() > 1 && secs.front() == '0')
    secs.remove_prefix(1);
  return std::string(secs);
}

void check_entry(std::string_view line, const rig::can::CandumpEntry& e) {
  const auto& f = e.frame;
  FUZZ_CHECK(f.len <= 8, printable(line));
  FUZZ_CHECK(!(f.remote && f.error), printable(line));
  FUZZ_CHECK(f.id <= ((f.extended || f.error) ? 0x1FFFFFFFu : 0x7FFu), printable(line));
  FUZZ_CHECK(!e.interface.empty() && e.interface.size() <= 15, printable(line));
  FUZZ_CHECK(e.interface.find_first_of(" #") == std::string::npos, printable(line));

  const std::string again = rig::can::format_candump_line(f, e.time, e.interface);
  auto back = rig::can::parse_candump_line(again, 1);
  FUZZ_CHECK(back.ok(), printable(line) + " -> " + printable(again) + ": " +
                            (back ? std::string() : back.error().message()));
  FUZZ_CHECK(back->frame == f, printable(line) + " -> " + printable(again));
  FUZZ_CHECK(back->time == e.time, printable(line) + " -> " + printable(again));
  FUZZ_CHECK(back->interface == e.interface, printable(line) + " -> " + printable(again));
  FUZZ_CHECK(canonical_seconds(again) == canonical_seconds(line),
             "seconds changed: " + printable(line) + " -> " + printable(again));
}

std::filesystem::path scratch_file() {
  static const std::filesystem::path path =
      std::filesystem::temp_directory_path() /
      ("rig-candump-fuzz-" + std::to_string(::getpid()) + ".log");
  return path;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text = rig::fuzz::as_text(data, size);

  // Line by line, as the reader splits them.
  std::vector<std::string> expected;  // "ok <line no>" or the error message
  std::size_t line_no = 0;
  for (std::size_t at = 0; at < text.size();) {
    auto nl = text.find('\n', at);
    const bool last = nl == std::string_view::npos;
    std::string_view line = text.substr(at, last ? std::string_view::npos : nl - at);
    at = last ? text.size() : nl + 1;
    ++line_no;
    if (line.size() > 4096) line = line.substr(0, 4096);
    auto r = rig::can::parse_candump_line(line, line_no);
    if (r) {
      FUZZ_CHECK(r->line == line_no);
      check_entry(line, *r);
    } else {
      FUZZ_CHECK(r.error() == rig::Errc::invalid_argument, printable(line));
      FUZZ_CHECK(r.error().message().rfind("line " + std::to_string(line_no) + ": ", 0) == 0,
                 r.error().message());
    }
    if (line.empty() || line == "\r" || line.front() == '#') continue;
    expected.push_back(r ? "ok " + std::to_string(line_no) : r.error().message());
  }

  const auto path = scratch_file();
  {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(text.data(), std::streamsize(text.size()));
  }
  rig::can::CandumpReader reader(path);
  std::vector<std::string> got;
  while (auto entry = reader.next()) {
    FUZZ_CHECK(got.size() <= expected.size(), "the reader returned more entries than lines");
    if (*entry) {
      got.push_back("ok " + std::to_string((*entry)->line));
    } else {
      // The reader prefixes the file name: "rig-candump-fuzz-N.log: line 3: ..."
      const auto& m = entry->error().message();
      const auto prefix = path.filename().string() + ": ";
      FUZZ_CHECK(m.rfind(prefix, 0) == 0, m);
      got.push_back(m.substr(prefix.size()));
    }
  }
  FUZZ_CHECK(got == expected,
             "the reader disagrees with parse_candump_line: " + std::to_string(got.size()) +
                 " vs " + std::to_string(expected.size()) + " entries");
  return 0;
}
