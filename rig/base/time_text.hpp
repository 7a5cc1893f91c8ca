#pragma once
// A moment as text, the one place that calls strftime: the session id's compact UTC stamp, the
// ISO time in result.json and events.jsonl, the date a calibration falls due against, and the
// local clock time an operator reads in "owned since".
//
// Worked example:
//
//   std::time_t t = 1765586845;                         // 2025-12-13 00:47:25 UTC
//   rig::time_text(t, "%Y%m%dT%H%M%SZ")                 // "20251213T004725Z"
//   rig::time_text(t, "%Y-%m-%d")                       // "2025-12-13"
//   rig::time_text(t, "%H:%M:%S", rig::Clock::local)    // "01:47:25" in Europe/Berlin
#include <ctime>
#include <string>

namespace rig {

/// Which clock a moment is shown on.
enum class Clock { utc, local };

/// `t` formatted by strftime's `format` on `clock`; at most 63 characters (a longer result, or
/// a moment the C library cannot break down, gives "").
std::string time_text(std::time_t t, const char* format, Clock clock = Clock::utc);

}  // namespace rig
