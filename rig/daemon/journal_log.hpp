#pragma once
// rigd's log format. Started by systemd with stdout/stderr on the journal (JOURNAL_STREAM names
// that stream), every line is "<N>message": N is the syslog priority of the level (journalctl
// -p warning shows warnings and worse) and the journal adds the time itself. Otherwise (a
// terminal, a file, a test) the lines keep spdlog's own timestamp and level, as before.
//
//   rig::daemon::setup_logging(spdlog::level::info);
//   spdlog::warn("table link lost");     // journal: "<4>table link lost"
//                                        // terminal: "[2026-12-19 19:30:01.123] [warning] ..."
#include <spdlog/common.h>

namespace rig::daemon {

/// True when stdout or stderr is the stream JOURNAL_STREAM ("device:inode") names.
bool logging_to_journal();
/// Sets the level and, for the journal, the "<priority>message" pattern on spdlog's default logger.
void setup_logging(spdlog::level::level_enum level);
/// The syslog priority of a level: trace/debug 7, info 6, warn 4, error 3, critical 2.
int syslog_priority(spdlog::level::level_enum level);

}  // namespace rig::daemon
