#include "rig/base/yaml_input.hpp"

#include "rig/base/text_file.hpp"

namespace rig::yamlcfg {

Result<YAML::Node> parse(std::string_view text, std::string_view file, ParseFailure* where) {
  try {
    return YAML::Load(std::string(text));
  } catch (const YAML::Exception& e) {
    std::string at(file);
    if (e.mark.line >= 0)
      at += ":" + std::to_string(e.mark.line + 1) + ":" + std::to_string(e.mark.column + 1);
    if (where) *where = {e.mark.line >= 0 ? e.mark.line + 1 : 0, e.mark.column + 1, e.msg};
    return Error(Errc::invalid_argument, at + ": not valid YAML: " + e.msg);
  } catch (const std::exception& e) {
    if (where) *where = {0, 0, e.what()};
    return Error(Errc::invalid_argument, std::string(file) + ": not valid YAML: " + e.what());
  }
}

Result<YAML::Node> load_file(const std::filesystem::path& path, std::string* text,
                             std::size_t max_bytes) {
  auto content = read_text_file(path, max_bytes);
  if (!content) return content.error();
  auto node = parse(*content, path.string());
  if (text) *text = std::move(*content);
  return node;
}

}  // namespace rig::yamlcfg
