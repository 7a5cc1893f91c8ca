#include "rig/base/session_id.hpp"

#include <cctype>
#include <system_error>

#include "rig/base/shown_text.hpp"

namespace rig {

namespace fs = std::filesystem;

namespace {

Error not_an_id(std::string_view id, const std::string& why) {
  return Error(Errc::invalid_argument,
               shown_text(id, 60) + " is not a session id: " + why + " (a session id looks like " +
                   std::string(kSessionIdExample) + "; `rigctl sessions` lists them)");
}

bool digits(std::string_view s) {
  for (char c : s)
    if (!std::isdigit(static_cast<unsigned char>(c))) return false;
  return true;
}

}  // namespace

Result<void> check_session_id(std::string_view id) {
  if (id.empty()) return not_an_id(id, "it is empty");
  if (id.size() > kSessionIdMaxLength)
    return not_an_id(id,
                     "it is longer than " + std::to_string(kSessionIdMaxLength) + " characters");
  for (char c : id) {
    const auto u = static_cast<unsigned char>(c);
    if (!(std::isalnum(u) || c == '-' || c == '_'))
      return not_an_id(id, "it may hold only letters, digits, '-' and '_'");
  }
  // YYYYmmddTHHMMSSZ-
  if (id.size() < 18 || !digits(id.substr(0, 8)) || id[8] != 'T' || !digits(id.substr(9, 6)) ||
      id[15] != 'Z' || id[16] != '-')
    return not_an_id(id, "it does not start with the run's UTC time stamp YYYYmmddTHHMMSSZ-");
  return ok();
}

Result<fs::path> resolve_session_dir(const fs::path& sessions_dir, std::string_view id) {
  if (auto form = check_session_id(id); !form) return form.error();
  std::error_code ec;
  const fs::path root = fs::canonical(sessions_dir, ec);
  if (ec)
    return Error(Errc::not_found, "the sessions directory " + sessions_dir.string() +
                                      " cannot be read: " + ec.message());
  const fs::path candidate = root / std::string(id);
  if (!fs::exists(fs::symlink_status(candidate, ec)))
    return Error(Errc::not_found, "no session " + std::string(id) + " in " + root.string() +
                                      " (`rigctl sessions` lists them)");
  const fs::path real = fs::canonical(candidate, ec);
  if (ec)
    return Error(Errc::not_found,
                 "session " + std::string(id) + " cannot be read: " + ec.message());
  if (real.parent_path() != root)
    return not_an_id(id, "it resolves outside the sessions directory " + root.string());
  if (!fs::is_directory(real, ec))
    return not_an_id(id, "it is not a directory in " + root.string());
  return real;
}

}  // namespace rig
