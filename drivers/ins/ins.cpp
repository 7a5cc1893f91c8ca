#include "drivers/ins/ins.hpp"

#include <fmt/format.h>

#include <cmath>

#include "drivers/ins/canopen_codec.hpp"

namespace rig::ins {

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
