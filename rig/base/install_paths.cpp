#include "rig/base/install_paths.hpp"

#include <system_error>

namespace rig {

namespace fs = std::filesystem;

std::optional<fs::path> installed_data_dir() {
  std::error_code ec;
  fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (ec || exe.empty()) return std::nullopt;
  fs::path dir = exe.parent_path().parent_path() / "share" / "rig";
  if (!fs::is_directory(dir, ec)) return std::nullopt;
  return dir;
}

std::optional<fs::path> find_installed(const fs::path& relative) {
  if (relative.empty() || relative.is_absolute()) return std::nullopt;
  for (const auto& part : relative.lexically_normal())
    if (part == "..") return std::nullopt;
  auto dir = installed_data_dir();
  if (!dir) return std::nullopt;
  std::error_code ec;
  fs::path candidate = *dir / relative;
  if (!fs::is_regular_file(candidate, ec)) return std::nullopt;
  return candidate;
}

}  // namespace rig
