#include "rig/base/text_file.hpp"

#include <fstream>
#include <iterator>
#include <system_error>

namespace rig {

Result<std::string> read_text_file(const std::filesystem::path& path, std::size_t max_bytes) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const auto status = fs::status(path, ec);
  if (!fs::exists(status)) return Error(Errc::not_found, path.string() + ": no such file");
  if (!fs::is_regular_file(status))
    return Error(Errc::io, path.string() + ": " +
                               (fs::is_directory(status) ? "is a directory" : "is not a file") +
                               ", not a text file");
  const auto size = fs::file_size(path, ec);
  if (ec) return Error(Errc::io, path.string() + ": cannot read it: " + ec.message());
  if (size > max_bytes)
    return Error(Errc::io, path.string() + ": " + std::to_string(size) + " bytes, more than the " +
                               std::to_string(max_bytes) + " allowed");
  std::ifstream in(path, std::ios::binary);
  if (!in) return Error(Errc::io, path.string() + ": cannot open it for reading");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) return Error(Errc::io, path.string() + ": read error");
  return text;
}

}  // namespace rig
