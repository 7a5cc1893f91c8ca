#pragma once
// `rigctl history`: the calibrations recorded in the results database, without a daemon.
//
//   $ rigctl history 12345 --config config/rig-sim.yaml
//   date                  serial  outcome  as-found r/p/y (deg)   as-left r/p/y (deg)  crc ...
//   2026-12-19T19:40:02Z  12345   pass     0.0000 0.0000 0.0000   0.2512 -0.1487 ...
//   $ rigctl history 12345 --drift --db /var/lib/rig/sessions/results.sqlite
//   session ... previous ... roll drift 0.0003 (bound 0.0061) ... ok
//   $ rigctl history 12345 --drift --html drift.html --db ...   # the same, and a page of plots
//   $ rigctl history --reindex /var/lib/rig/sessions      # rebuild from the session dirs
// Exit codes: 0 done; 1 --drift flagged a unit, or --reindex skipped a session (listed); 2 usage
// or the database cannot be read.
#include <CLI/CLI.hpp>

#include "rig/cli/command_status.hpp"

namespace rig::cli {

/// Registers the `history` subcommand on `app`.
void add_history_command(CLI::App& app, CommandStatus& status);

}  // namespace rig::cli
