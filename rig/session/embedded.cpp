#include <fmt/format.h>

#include <regex>

#include "rig/session/embedded_files.hpp"

namespace rig::daemon {

std::string ins_dbc(int node_id) {
  std::string text(embedded::ins_dbc_node16());
  if (node_id == 0x10 || node_id < 1 || node_id > 127) return text;
  // Identifiers appear after these keywords only: "BO_ 400 ", "CM_ BO_ 400 ", "SG_ 656 ",
  // "BA_ ... BO_ 400 ", "VAL_ 1808 ".
  static const std::regex id(R"(((?:BO_|SG_|VAL_) )(\d+)( ))");
  std::string out;
  auto begin = std::sregex_iterator(text.begin(), text.end(), id);
  std::size_t last = 0;
  for (auto it = begin; it != std::sregex_iterator(); ++it) {
    const auto& m = *it;
    const long old_id = std::stol(m[2].str());
    out += text.substr(last, static_cast<std::size_t>(m.position(0)) - last);
    out += m[1].str() + std::to_string(old_id - 0x10 + node_id) + m[3].str();
    last = static_cast<std::size_t>(m.position(0) + m.length(0));
  }
  out += text.substr(last);
  // The comments name the node: "node 0x10" and "node id 0x10, the default".
  const std::string node = fmt::format("0x{:02X}", node_id);
  for (const std::string from : {"node 0x10", "node id 0x10, the default"}) {
    const std::string to = from.starts_with("node id") ? "node id " + node : "node " + node;
    for (auto at = out.find(from); at != std::string::npos; at = out.find(from, at + to.size()))
      out.replace(at, from.size(), to);
  }
  return out;
}

}  // namespace rig::daemon
