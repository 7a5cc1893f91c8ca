#include "rig/base/yaml_input.hpp"

#include <fstream>
#include <system_error>

namespace rig::yamlcfg {

Result<YAML::Node> parse(std::string_view text, std::string_view file) {
  try {
    return YAML::Load(std::string(text));
  } catch (const YAML::Exception& e) {
    std::string where(file);
    if (e.mark.line >= 0)
      where += ":" + std::to_string(e.mark.line + 1) + ":" + std::to_string(e.mark.column + 1);
    return Error(Errc::invalid_argument, where + ": not valid YAML: " + e.msg);
  } catch (const std::exception& e) {
    return Error(Errc::invalid_argument, std::string(file) + ": not valid YAML: " + e.what());
  }
}

Result<YAML::Node> load_file(const std::filesystem::path& path, std::string* text,
                             std::size_t max_bytes) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec))
    return Error(Errc::not_found, path.string() + ": no such file");
  if (std::filesystem::is_directory(path, ec))
    return Error(Errc::io, path.string() + ": is a directory, not a YAML file");
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) return Error(Errc::io, path.string() + ": cannot read it: " + ec.message());
  if (size > max_bytes)
    return Error(Errc::io, path.string() + ": " + std::to_string(size) +
                               " bytes, more than a YAML file of the rig may have (" +
                               std::to_string(max_bytes) + ")");
  std::ifstream in(path, std::ios::binary);
  if (!in) return Error(Errc::io, path.string() + ": cannot open it for reading");
  std::string content((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) return Error(Errc::io, path.string() + ": read error");
  auto node = parse(content, path.string());
  if (text) *text = std::move(content);
  return node;
}

}  // namespace rig::yamlcfg
