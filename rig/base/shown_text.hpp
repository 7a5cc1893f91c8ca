#pragma once
// Outside text quoted for a message, the one place for it: a path, a session id, a capture name
// or a line a server sent goes into an error message, a log or a terminal as shown_text(), so a
// hostile string can neither hide itself (control characters, NUL, escape sequences) nor make a
// message as long as it likes.
//
// Worked example:
//
//   rig::shown_text("full-calibration.yaml", 200)  // "'full-calibration.yaml'"
//   rig::shown_text("a\nb\tc", 200)                 // "'a?b?c'"  control characters are '?'
//   rig::shown_text({"x\0y", 3}, 200)              // "'x?y'"    NUL too
//   rig::shown_text("h\xc3\xa9!", 200)             // "'h??!'"   one '?' per non-ASCII byte
//   rig::shown_text("abcdefgh", 4)                  // "'abcd...'" cut after 4 bytes
//   Error(Errc::invalid_argument, "procedure " + rig::shown_text(path, 200) + " is not ...");
#include <cstddef>
#include <string>
#include <string_view>

namespace rig {

/// `text` between single quotes, its first `max` bytes only (then "..." inside the quotes), each
/// byte outside printable ASCII (0x20 to 0x7e) replaced by '?'.
std::string shown_text(std::string_view text, std::size_t max);

}  // namespace rig
