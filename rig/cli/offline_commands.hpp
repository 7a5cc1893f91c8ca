#pragma once
// rigctl's offline commands: the misalignment calculator (no daemon, no devices).
//
//   rigctl compute rate-table        --pose R,P,H          --measured R,P,H
//   rigctl compute level-reversal    --before R,P,H        --after R,P,H
//   rigctl compute roll-reversal     --before R,P,H        --after R,P,H
//   rigctl compute standing-reversal --before-quat W,X,Y,Z --after-quat W,X,Y,Z
//   rigctl compute multi-pose        --input FILE          (JSON or CSV, see
//   rig/math/multipose.hpp) rigctl compensate --misalignment R,P,Y --measured R,P,H
//
// Common options: --json (one JSON object instead of the table), --sensor FILE (sensor spec
// YAML, see rig/math/methods.hpp, for the uncertainties), --limit-deg (misalignment limit per
// axis, default 1). Reversal commands: --warn-deg (default 2) and --refuse-deg (default 10):
// how far the pair may be from a 180 deg turn about the right axis.
// Angles in degrees; headings in any range (normalised); |pitch| <= 90.
//
// JSON: {"method": "rate-table", "misalignment_deg": {"roll": x, "pitch": y, "yaw": z},
//        "raw_deg": {...}, "uncertainty_deg": {...}}  (null for an unobservable axis)
//       compensate: {"attitude_deg": {"roll": r, "pitch": p, "heading": h}}
//
// Worked example (rigctl_main.cpp):
//
//   CLI::App app{"rigctl"};
//   rig::cli::CommandStatus status;
//   rig::cli::add_offline_commands(app, status);
//   app.parse(argc, argv);          // a command's callback runs and sets status.exit_code
//   return status.exit_code;
#include <CLI/CLI.hpp>

#include "rig/cli/command_status.hpp"

namespace rig::cli {

/// Adds "compute" (with its method subcommands) and "compensate" to app. The callbacks print
/// their result to stdout and set status.exit_code (0, or 2 with one line on stderr).
void add_offline_commands(CLI::App& app, CommandStatus& status);

}  // namespace rig::cli
