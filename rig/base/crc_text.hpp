#pragma once
// The one text form of a CRC-32 (the INS's parameter-set CRC, 0x2104/3): "0x" and eight
// lower-case hex digits, as the ICD writes it. Everything that shows a CRC (result.json, the
// API's ins.parameters, rigctl, the step measurements) formats it here, and everything that
// reads one back (the results database from result.json) parses it here.
//
// Worked example:
//
//   rig::format_crc(0x0f744682);          // "0x0f744682"
//   rig::parse_crc("0x0f744682");         // 0x0f744682
//   rig::parse_crc("0xF744682");          // 0x0f744682 (1 to 8 digits, either case)
//   rig::parse_crc("-0x1"), parse_crc(" 0x1"), parse_crc("0x123456789"),
//   rig::parse_crc("0x"), parse_crc("12");     // std::nullopt: never throws
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace rig {

/// "0x" and exactly eight lower-case hex digits.
std::string format_crc(std::uint32_t crc);

/// "0x" or "0X" followed by 1 to 8 hex digits and nothing else (no sign, no space); otherwise
/// nullopt.
std::optional<std::uint32_t> parse_crc(std::string_view text) noexcept;

}  // namespace rig
