#include "drivers/ins/ins_types.hpp"

#include <fmt/format.h>
#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace rig::ins {

namespace canopen {
namespace {

std::int32_t saturate(double v) {
  if (std::isnan(v)) return 0;
  constexpr double lo = std::numeric_limits<std::int32_t>::min();
  constexpr double hi = std::numeric_limits<std::int32_t>::max();
  return static_cast<std::int32_t>(std::clamp(std::round(v), lo, hi));
}

}  // namespace

std::int32_t to_micro_deg(double deg) {
  return saturate(deg * 1e6);
}
double from_micro_deg(std::int32_t micro_deg) {
  return micro_deg / 1e6;  // division: the double nearest the decimal value
}
std::int32_t quaternion_to_wire(double component) {
  return saturate(component * 1073741824.0);
}
double quaternion_from_wire(std::int32_t wire) {
  return wire / 1073741824.0;
}

std::uint32_t parameter_crc(std::int32_t roll, std::int32_t pitch, std::int32_t yaw,
                            std::uint8_t enable) {
  unsigned char bytes[13];
  const std::int32_t v[3] = {roll, pitch, yaw};
  for (int k = 0; k < 3; ++k)
    for (int i = 0; i < 4; ++i)
      bytes[4 * k + i] = static_cast<unsigned char>(static_cast<std::uint32_t>(v[k]) >> (8 * i));
  bytes[12] = enable;
  return static_cast<std::uint32_t>(crc32(crc32(0L, Z_NULL, 0), bytes, sizeof bytes));
}

}  // namespace canopen

std::string describe(NodeState state) {
  switch (state) {
    case NodeState::unknown:
      return "unknown (nothing heard yet)";
    case NodeState::booting:
      return "booting";
    case NodeState::pre_operational:
      return "pre-operational";
    case NodeState::operational:
      return "operational";
    case NodeState::stopped:
      return "stopped";
    case NodeState::lost:
      return "lost (no heartbeat)";
  }
  return "unknown";
}

ParameterSet ParameterSet::on_wire() const {
  return {canopen::from_micro_deg(canopen::to_micro_deg(roll_deg)),
          canopen::from_micro_deg(canopen::to_micro_deg(pitch_deg)),
          canopen::from_micro_deg(canopen::to_micro_deg(yaw_deg)), enabled};
}

std::string ParameterSet::text() const {
  return fmt::format("(roll {}, pitch {}, yaw {}, {})", roll_deg, pitch_deg, yaw_deg,
                     enabled ? "enabled" : "disabled");
}

bool ParameterSet::operator==(const ParameterSet& other) const {
  return canopen::to_micro_deg(roll_deg) == canopen::to_micro_deg(other.roll_deg) &&
         canopen::to_micro_deg(pitch_deg) == canopen::to_micro_deg(other.pitch_deg) &&
         canopen::to_micro_deg(yaw_deg) == canopen::to_micro_deg(other.yaw_deg) &&
         enabled == other.enabled;
}

std::uint32_t expected_crc(const ParameterSet& set) {
  return canopen::parameter_crc(canopen::to_micro_deg(set.roll_deg),
                                canopen::to_micro_deg(set.pitch_deg),
                                canopen::to_micro_deg(set.yaw_deg), set.enabled ? 1 : 0);
}

}  // namespace rig::ins
