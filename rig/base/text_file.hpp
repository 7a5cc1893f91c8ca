#pragma once
// The one way the rig reads a whole text file from outside (a session's files, a procedure, a
// configuration): bounded in size, every failure an error value that names the file.
//
//   auto text = rig::read_text_file("/var/lib/rig/sessions/S/procedure.yaml");
//   if (!text) return text.error();   // not_found "…: no such file", io "…: is a directory",
//                                     // io "…: 70000000 bytes, more than the 67108864 allowed"
#include <cstddef>
#include <filesystem>
#include <string>

#include "rig/base/result.hpp"

namespace rig {

inline constexpr std::size_t kMaxTextFileBytes = 64 * 1024 * 1024;

/// The file's bytes. Errc::not_found when it does not exist, Errc::io when it is not a regular
/// file, cannot be read or is larger than `max_bytes`.
Result<std::string> read_text_file(const std::filesystem::path& path,
                                   std::size_t max_bytes = kMaxTextFileBytes);

}  // namespace rig
