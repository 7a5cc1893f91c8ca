#pragma once
// Where an installed rig finds its shipped files: the data directory share/rig next to the
// binaries (PREFIX/bin/rigd -> PREFIX/share/rig), with the table profiles (tables/), the
// procedures (procedures/) and the example configurations (examples/). Found from the running
// program's own path, so an unpacked package tree (`dpkg-deb -x`) works as well as /usr. In a
// build tree there is no share/rig next to bin/, and nothing is found: paths resolve as before.
//
//   // /usr/bin/rigd, /etc/rig/rigd.yaml says `profile: tables/generic-3axis.yaml`:
//   rig::installed_data_dir();                          // "/usr/share/rig"
//   rig::find_installed("tables/generic-3axis.yaml");   //
//   "/usr/share/rig/tables/generic-3axis.yaml" rig::find_installed("procedures/nope.yaml"); //
//   nullopt
#include <filesystem>
#include <optional>

namespace rig {

/// PREFIX/share/rig for the running program PREFIX/bin/<name>, when that directory exists.
std::optional<std::filesystem::path> installed_data_dir();
/// `relative` inside the installed data directory, when such a file exists there. Absolute
/// paths and paths that climb out (`..`) are never looked up.
std::optional<std::filesystem::path> find_installed(const std::filesystem::path& relative);

}  // namespace rig
