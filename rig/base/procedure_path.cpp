#include "rig/base/procedure_path.hpp"

#include <algorithm>
#include <system_error>

#include "rig/base/shown_text.hpp"

namespace rig {

namespace fs = std::filesystem;

namespace {

std::string listed(const std::vector<fs::path>& dirs) {
  std::string out;
  for (const auto& d : dirs)
    out += (out.empty() ? "" : ", ") + d.string();
  return out.empty() ? "none configured" : out;
}

Error refused(std::string_view path, const std::string& why) {
  return Error(Errc::invalid_argument, "procedure " + shown_text(path, 200) + " " + why);
}

// `inner` equals `root` or lies below it (both canonical).
bool inside(const fs::path& inner, const fs::path& root) {
  auto r = root.begin(), i = inner.begin();
  for (; r != root.end(); ++r, ++i)
    if (i == inner.end() || *i != *r) return false;
  return i != inner.end();
}

}  // namespace

Result<fs::path> resolve_procedure_path(const std::vector<fs::path>& procedure_dirs,
                                        std::string_view path) {
  std::vector<fs::path> roots;
  std::error_code ec;
  for (const auto& d : procedure_dirs) {
    fs::path root = fs::canonical(d, ec);
    if (!ec && fs::is_directory(root, ec)) roots.push_back(root);
  }
  const std::string outside = "is outside the procedure directories (" + listed(roots) +
                              "): copy it into one of them or add its directory to "
                              "`procedure_dirs` in the rig configuration";
  if (path.empty()) return refused(path, "is empty: name a procedure file (.yaml)");
  if (path.size() > 4096 || path.find('\0') != std::string_view::npos)
    return refused(path, outside);
  if (roots.empty()) return refused(path, outside);
  fs::path candidate(path);
  if (candidate.is_relative()) candidate = roots.front() / candidate;
  const fs::path weak = fs::weakly_canonical(candidate, ec);
  if (ec) return refused(path, outside);
  const auto root =
      std::find_if(roots.begin(), roots.end(), [&](const fs::path& r) { return inside(weak, r); });
  if (root == roots.end()) return refused(path, outside);
  if (!fs::exists(fs::symlink_status(weak, ec)))
    return refused(path, "does not exist in " + root->string() + " (" + weak.string() +
                             "): check the name; relative names are taken in " +
                             roots.front().string());
  const fs::path real = fs::canonical(weak, ec);
  if (ec ||
      std::none_of(roots.begin(), roots.end(), [&](const fs::path& r) { return inside(real, r); }))
    return refused(path, outside);
  if (!fs::is_regular_file(real, ec))
    return refused(path, "is not a procedure file (not a regular file): name a .yaml file in " +
                             root->string());
  const auto ext = real.extension();
  if (ext != ".yaml" && ext != ".yml")
    return refused(path, "is not a procedure file: its name must end in .yaml or .yml");
  const auto size = fs::file_size(real, ec);
  if (ec) return refused(path, "cannot be read: " + ec.message());
  if (size > kMaxProcedureFileBytes)
    return refused(path, "is " + std::to_string(size) + " bytes, more than the " +
                             std::to_string(kMaxProcedureFileBytes) +
                             " a procedure may have: split it or remove what it does not need");
  return real;
}

}  // namespace rig
