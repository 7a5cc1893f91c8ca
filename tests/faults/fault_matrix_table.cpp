// fault-matrix-table DIR: prints the fault matrix as a Markdown table from the cells' result files
// (DIR/<fault>-<phase>.json, written by test_fault_matrix). Exit 1 if a cell failed or is missing.
#include <iostream>

#include "fault_matrix.hpp"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: fault-matrix-table DIR\n";
    return 2;
  }
  namespace fs = std::filesystem;
  using namespace rig::faults;
  const fs::path dir = argv[1];
  int failed = 0, missing = 0, passed = 0, skipped = 0;
  std::cout << "| fault \\ phase |";
  for (Phase p : kPhases)
    std::cout << " " << name(p) << " |";
  std::cout << "\n|---|";
  for (std::size_t k = 0; k < kPhases.size(); ++k)
    std::cout << "---|";
  std::cout << "\n";
  std::string notes;
  for (Fault f : kFaults) {
    std::cout << "| " << name(f) << " |";
    for (Phase p : kPhases) {
      std::ifstream in(dir / (name(f) + "-" + name(p) + ".json"));
      auto j = nlohmann::json::parse(in, nullptr, false);
      std::string text;
      if (!j.is_object()) {
        ++missing;
        text = "not run";
      } else if (j.value("status", "") == "skipped") {
        ++skipped;
        text = "n/a";
      } else {
        const bool pass = j.value("status", "") == "pass";
        pass ? ++passed : ++failed;
        text = pass ? "ok" : "FAIL";
        text += " " + j.value("outcome", std::string("?"));
        if (j.contains("stop_commanded_ms"))
          text += ", stop " +
                  std::to_string(static_cast<int>(j["stop_commanded_ms"].get<double>())) + " ms";
        if (j.contains("watchdog_stop_ms"))
          text += ", wd " + std::to_string(static_cast<int>(j["watchdog_stop_ms"].get<double>())) +
                  " ms";
        if (j.contains("ins_set")) text += ", INS " + j.value("ins_set", "");
        if (!pass) notes += "- " + name(f) + " x " + name(p) + ": " + j.value("reason", "") + "\n";
      }
      std::cout << " " << text << " |";
    }
    std::cout << "\n";
  }
  std::cout << "\n"
            << passed << " passed, " << failed << " failed, " << skipped << " not meaningful, "
            << missing << " not run\n";
  if (!notes.empty()) std::cout << "\nFailed cells (the run's reason):\n" << notes;
  return failed || missing ? 1 : 0;
}
