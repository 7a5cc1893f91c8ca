#pragma once
// `rigctl report SESSION --html FILE --pdf FILE`: the calibration certificate of a finished
// session (rig/session/certificate.hpp), offline: no daemon, no network. The HTML page is self-
// contained (styles, data, plotting library inline); the PDF is that page printed by headless
// Chromium (Debian's `chromium`; another binary with RIG_CHROMIUM=PATH).
//
//   $ cd /var/lib/rig/sessions
//   $ rigctl report 20261219T191225Z-full-calibration-001 --html cert.html --pdf cert.pdf
//   certificate CAL-20261219T191225Z-full-calibration-001: cert.html, cert.pdf
//   $ echo $?   # 0 written; 2 the session cannot be read or Chromium failed (one line why)
#include <CLI/CLI.hpp>

#include "rig/cli/command_status.hpp"

namespace rig::cli {

/// Registers the `report` subcommand on `app`.
void add_report_command(CLI::App& app, CommandStatus& status);

}  // namespace rig::cli
