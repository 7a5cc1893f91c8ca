#include "rig/base/shown_text.hpp"

namespace rig {

std::string shown_text(std::string_view text, std::size_t max) {
  const std::string_view kept = text.substr(0, max);
  std::string out;
  out.reserve(kept.size() + 5);
  out += '\'';
  for (char c : kept) {
    const auto u = static_cast<unsigned char>(c);
    out += (u >= 0x20 && u < 0x7f) ? c : '?';
  }
  if (text.size() > max) out += "...";
  out += '\'';
  return out;
}

}  // namespace rig
