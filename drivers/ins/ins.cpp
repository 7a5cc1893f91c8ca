#include "drivers/ins/ins.hpp"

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

std::uint32_t expected_crc(const ParameterSet& set) {
  return canopen::parameter_crc(canopen::to_micro_deg(set.roll_deg),
                                canopen::to_micro_deg(set.pitch_deg),
                                canopen::to_micro_deg(set.yaw_deg), set.enabled ? 1 : 0);
}

}  // namespace rig::ins
