#pragma once
// The one resolver for session ids: every method and command that names a session by its id
// (sessions.show, replay, ins.restore, the results database, reports, ...) turns the id into a
// directory here, and nowhere else.
//
// A session id is the name of a session directory as rigd creates it, directly inside the
// sessions directory: the UTC start time, the procedure, the INS serial (or "run"), and "-2",
// "-3" ... when two runs start in the same second:
//
//   20261213T004725Z-full-calibration-12345678
//   YYYYmmddTHHMMSSZ-<procedure>-<serial>[-n]     (letters, digits, '-' and '_' only)
//
// Refused, as Errc::invalid_argument with a message that shows what a session id looks like:
// empty, over 200 characters, absolute, containing '/', "..", NUL or any character outside
// [A-Za-z0-9_-], not starting with the time stamp; and anything whose canonical path (symlinks
// resolved) is not a directory directly inside the canonical sessions directory. A well-formed
// id that names no directory is Errc::not_found.
//
// Worked example:
//
//   auto dir = rig::resolve_session_dir("/var/lib/rig/sessions", id);
//   if (!dir) return reply.fail(dir.error());
//   // "../etc"   -> invalid_argument "'../etc' is not a session id: it may hold only letters,
//   //               digits, '-' and '_' (a session id looks like
//   //               20261213T004725Z-full-calibration-12345678; `rigctl sessions` lists them)"
//   // a symlink in the sessions directory pointing elsewhere -> invalid_argument "... resolves
//   //               outside the sessions directory"
//   read(*dir / "result.json");
#include <filesystem>
#include <string>
#include <string_view>

#include "rig/base/result.hpp"

namespace rig {

/// An example id, for messages and help texts.
inline constexpr std::string_view kSessionIdExample = "20261213T004725Z-full-calibration-12345678";
inline constexpr std::size_t kSessionIdMaxLength = 200;

/// Checks the form of an id only (no file system access).
///   check_session_id("20261213T004725Z-multi-pose-run")   // ok
///   check_session_id("x/../y")                            // Errc::invalid_argument
Result<void> check_session_id(std::string_view id);

/// The session directory `id` names inside `sessions_dir`, canonical (symlinks resolved), or
/// why not.
Result<std::filesystem::path> resolve_session_dir(const std::filesystem::path& sessions_dir,
                                                  std::string_view id);

}  // namespace rig
