#pragma once
// `rigctl replay SESSION`: recomputes a calibration from its session alone and compares it with
// the recorded result.
//
// It reads the raw CAN traffic (can.log) with the candump reader, decodes the INS attitude stream
// with the driver's own sample assembler, re-averages every capture over the samples it recorded
// (the window in captures/<name>.json), recomputes the methods, the comparison, the verification
// and the final misalignment with the procedure engine's `recompute_results` (procedure.yaml,
// the overrides in parameters.json, the sensor spec in config.yaml), and prints every value that
// differs from result.json by more than 1e-9 (degrees, or the unit of the value).
//
//   $ rigctl replay /var/lib/rig/sessions/20261213T013734Z-full-calibration-001
//   replay: 11 captures from can.log (28126 frames), recomputed methods, comparison, verify
//   identical to result.json within 1e-9
//   $ echo $?      # 0 identical, 1 differences (listed), 2 the session cannot be read
#include <CLI/CLI.hpp>

#include "rig/cli/command_status.hpp"

namespace rig::cli {

/// Registers the `replay` subcommand on `app`.
void add_replay_command(CLI::App& app, CommandStatus& status);

}  // namespace rig::cli
