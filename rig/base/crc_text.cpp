#include "rig/base/crc_text.hpp"

#include <fmt/format.h>

#include <charconv>

namespace rig {

std::string format_crc(std::uint32_t crc) {
  return fmt::format("0x{:08x}", crc);
}

std::optional<std::uint32_t> parse_crc(std::string_view text) noexcept {
  if (text.size() < 3 || text.size() > 10 || text[0] != '0' || (text[1] != 'x' && text[1] != 'X'))
    return std::nullopt;
  const std::string_view digits = text.substr(2);
  // from_chars takes no sign, space or prefix for base 16; the length above caps the value.
  std::uint32_t value = 0;
  auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), value, 16);
  if (ec != std::errc() || end != digits.data() + digits.size()) return std::nullopt;
  return value;
}

}  // namespace rig
