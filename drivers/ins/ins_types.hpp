#pragma once
// The INS's plain types: an attitude sample, the node's state, its events, its identity and
// counters, and a misalignment parameter set with the wire's units and CRC (docs/icd.md §B).
// Values only, no bus: the procedure library, the records and the simulator use them without the
// CAN stack; the interface that talks to the INS is `Ins` (ins.hpp).
//
// Worked example:
//
//   rig::ins::ParameterSet set{.roll_deg = 0.12, .pitch_deg = -0.05, .yaw_deg = 0.2,
//                              .enabled = true};
//   set.on_wire().text();            // "(roll 0.12, pitch -0.05, yaw 0.2, enabled)"
//   rig::ins::expected_crc(set);     // what the INS must report in 0x2100/5 after the write
//   rig::ins::describe(rig::ins::NodeState::pre_operational);   // "pre-operational"
#include <Eigen/Geometry>
#include <chrono>
#include <cstdint>
#include <string>

namespace rig::ins {

using TimePoint = std::chrono::system_clock::time_point;

/// docs/icd.md §B status bits of the attitude stream.
namespace status_bit {
inline constexpr std::uint8_t aligned = 1u << 0;
inline constexpr std::uint8_t aligning = 1u << 1;
inline constexpr std::uint8_t compensation_active = 1u << 2;
inline constexpr std::uint8_t motion_detected = 1u << 3;
inline constexpr std::uint8_t sensor_fault = 1u << 4;
inline constexpr std::uint8_t stored_parameter_error = 1u << 5;
}  // namespace status_bit

/// One attitude sample, assembled from its four frames (never half-filled).
struct AttitudeSample {
  TimePoint time;               ///< when its last frame arrived
  Eigen::Quaterniond attitude;  ///< C_out^N (out = housing if compensation active, else sensor)
  double roll_deg = 0;          ///< as sent (1e-6 deg resolution)
  double pitch_deg = 0;
  double heading_deg = 0;
  std::uint8_t status = 0;
  std::uint8_t counter = 0;  ///< the INS's sample counter (wraps at 256)

  bool aligned() const { return status & status_bit::aligned; }
  bool compensated() const { return status & status_bit::compensation_active; }
};

enum class NodeState { unknown, booting, pre_operational, operational, stopped, lost };
std::string describe(NodeState state);

enum class NmtCommand : std::uint8_t {
  start = 0x01,
  stop = 0x02,
  pre_operational = 0x80,
  reset_node = 0x81,
  reset_communication = 0x82
};

struct InsEvent {
  enum class Kind {
    boot_up,
    state_changed,
    heartbeat_lost,
    heartbeat_restored,
    emcy,
    sample_dropped
  };
  Kind kind;
  std::string message;  ///< for a person
  std::uint16_t emcy_code =
      0;  ///< for `emcy`: 0x5530 stored parameters failed CRC, 0x5000 sensor fault
};

struct Identity {
  std::uint32_t vendor_id = 0;
  std::uint32_t product_code = 0;
  std::uint32_t revision = 0;
  std::uint32_t serial = 0;
};

/// A misalignment parameter set (0x2100 pending / 0x2101 active), canonical sign (docs/methods.md
/// §2). Angles are carried on the wire as i32 micro-degrees, so two sets are equal when they are
/// equal at that resolution: what the INS can hold is all that can be compared.
///   ParameterSet a{0.1234564, 0, 0, true}, b{0.1234561, 0, 0, true};
///   a == b;                       // true: both are 123456 micro-degrees on the wire
///   a.on_wire().roll_deg;         // 0.123456
struct ParameterSet {
  double roll_deg = 0;
  double pitch_deg = 0;
  double yaw_deg = 0;
  bool enabled = false;
  /// The set as the INS holds it: each angle rounded to the wire's 1e-6 deg.
  ParameterSet on_wire() const;
  /// "(roll 0.123456, pitch -0.05, yaw 0.2, enabled)"
  std::string text() const;
  bool operator==(const ParameterSet& other) const;
};

struct InsCounters {
  std::uint64_t samples = 0;          ///< complete samples delivered
  std::uint64_t samples_dropped = 0;  ///< incomplete or out-of-order samples discarded
  std::uint64_t counter_gaps = 0;     ///< samples missing according to the sample counter
  std::uint64_t heartbeats = 0;
  std::uint64_t boot_ups = 0;
  std::uint64_t emcy = 0;
  std::uint64_t sdo_timeouts = 0;
  std::uint64_t sdo_aborts = 0;
};

/// CRC-32 (zlib's crc32) of a parameter set as docs/icd.md §B defines it: sub 1-3 as i32
/// little-endian (micro-degrees, rounded), then sub 4 as one byte. The rig checks the INS's
/// 0x2100/5 with it.
///   expected_crc({.roll_deg = 0, .pitch_deg = 0, .yaw_deg = 0, .enabled = false}) == crc32 of 13
///   zero bytes
std::uint32_t expected_crc(const ParameterSet& set);

namespace canopen {

// ---- units ---------------------------------------------------------------------------------
/// Degrees to the wire's i32 micro-degrees, rounded to nearest, saturated to the i32 range.
///   to_micro_deg(-0.05) == -50000;  to_micro_deg(1e9) == INT32_MAX
std::int32_t to_micro_deg(double deg);
///   from_micro_deg(120000) == 0.12
double from_micro_deg(std::int32_t micro_deg);
/// A quaternion component times 2^30, rounded, saturated:  quaternion_to_wire(1.0) == 1073741824
std::int32_t quaternion_to_wire(double component);
///   quaternion_from_wire(1 << 29) == 0.5
double quaternion_from_wire(std::int32_t wire);

// ---- parameter set CRC ---------------------------------------------------------------------
/// zlib crc32 over roll, pitch, yaw (i32 little-endian, 1e-6 deg) then enable (one byte): the
/// value docs/icd.md §B puts in 0x2100/5.  parameter_crc(0, 0, 0, 0) == crc32 of 13 zero bytes.
std::uint32_t parameter_crc(std::int32_t roll, std::int32_t pitch, std::int32_t yaw,
                            std::uint8_t enable);

}  // namespace canopen
}  // namespace rig::ins
