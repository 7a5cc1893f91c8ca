#pragma once
// The fault matrix's vocabulary: the faults rig-sim can inject, the phases of a run they can hit,
// and one cell's measured result as a JSON file in the build directory (the table collects them).
//
//   for (Fault f : kFaults) for (Phase p : kPhases) std::cout << name(f) << " x " << name(p);
//   write_cell(dir, {{"fault", "e-stop"}, {"phase", "moving"}, {"status", "pass"}});
#include <array>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

namespace rig::faults {

enum class Fault {
  table_axis_fault,
  interlock_opened,
  estop,
  remote_off,
  modbus_timeout,
  modbus_exception,
  modbus_garbage,
  can_dropped,
  can_corrupted,
  can_stream_stopped,
  ins_reboot,
  store_failure,
  frozen_attitude,
};

enum class Phase { moving, settling, capturing, uploading, power_cycling, verifying };

inline constexpr std::array kFaults = {
    Fault::table_axis_fault, Fault::interlock_opened,   Fault::estop,          Fault::remote_off,
    Fault::modbus_timeout,   Fault::modbus_exception,   Fault::modbus_garbage, Fault::can_dropped,
    Fault::can_corrupted,    Fault::can_stream_stopped, Fault::ins_reboot,     Fault::store_failure,
    Fault::frozen_attitude};
inline constexpr std::array kPhases = {Phase::moving,    Phase::settling,      Phase::capturing,
                                       Phase::uploading, Phase::power_cycling, Phase::verifying};

/// "table_axis_fault", ... (also the test name's part).
inline std::string name(Fault f) {
  static const char* names[] = {"table_axis_fault",
                                "interlock_opened",
                                "estop",
                                "remote_off",
                                "modbus_timeout",
                                "modbus_exception",
                                "modbus_garbage_or_drop",
                                "can_dropped",
                                "can_corrupted",
                                "can_stream_stopped",
                                "ins_reboot",
                                "store_failure",
                                "frozen_attitude"};
  return names[static_cast<int>(f)];
}
inline std::string name(Phase p) {
  static const char* names[] = {"moving",    "settling",      "capturing",
                                "uploading", "power_cycling", "verifying"};
  return names[static_cast<int>(p)];
}

/// Writes one cell's result to `dir/<fault>-<phase>.json` (overwritten by a rerun).
inline void write_cell(const std::filesystem::path& dir, const nlohmann::json& cell) {
  std::filesystem::create_directories(dir);
  std::ofstream(dir / (cell.value("fault", "") + "-" + cell.value("phase", "") + ".json"))
      << cell.dump(2) << "\n";
}

}  // namespace rig::faults
