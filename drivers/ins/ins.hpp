#pragma once
// The INS as the rig sees it: its node state, its attitude stream, and its parameters. One
// interface; the CANopen implementation of docs/icd.md §B (`CanopenIns`, canopen_ins.hpp) runs over
// any `can::CanBus`.
//
// Threading: like the bus it runs on, an `Ins` lives on one Asio executor; every call and every
// callback happens there; nothing blocks. Operations that wait for the device (SDO transfers)
// take a completion handler that is called exactly once, with a value or an error, by their
// deadline at the latest.
//
// Lifecycle: constructed -> `start()` (tracks boot-up, heartbeat, EMCY and the stream) ->
// `stop()`. The node's own states (boot, pre-operational, operational, lost) are reported by
// `node_state()` and as events.
//
// Worked example:
//
//   rig::ins::CanopenIns ins(io.get_executor(), bus, {.node_id = 0x10});
//   ins.add_sample_listener([](const rig::ins::AttitudeSample& s) {
//     if (s.aligned()) capture.add(s.attitude);   // attitude = C_out^N as a quaternion
//   });
//   ins.add_event_listener([](const rig::ins::InsEvent& e) { log(e.message); });
//   ins.start();
//   ins.nmt(rig::ins::NmtCommand::start);
//   ins.read_identity([](rig::Result<rig::ins::Identity> id) { ... id->serial ... });
//   ins.write_misalignment({.roll_deg = 0.12, .pitch_deg = -0.05, .yaw_deg = 0.2,
//                           .enabled = true}, [](rig::Result<void> r) { ... });
//   ins.store([](rig::Result<void> r) { ... });   // abort 0x08000020 -> "data cannot be stored"
#include <Eigen/Geometry>
#include <chrono>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>

#include "rig/base/result.hpp"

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

template <class T>
using Handler = std::function<void(Result<T>)>;

class Ins {
 public:
  virtual ~Ins() = default;

  virtual void start() = 0;
  virtual void stop() = 0;

  virtual NodeState node_state() const = 0;
  /// The latest complete sample, if any arrived since `start()`.
  virtual std::optional<AttitudeSample> latest_sample() const = 0;
  virtual InsCounters counters() const = 0;

  virtual void add_sample_listener(std::function<void(const AttitudeSample&)> listener) = 0;
  virtual void add_event_listener(std::function<void(const InsEvent&)> listener) = 0;

  /// Sends an NMT command to this node.
  virtual void nmt(NmtCommand command) = 0;

  virtual void read_identity(Handler<Identity> done) = 0;
  virtual void read_pending(Handler<ParameterSet> done) = 0;
  virtual void read_active(Handler<ParameterSet> done) = 0;
  /// Stored CRC (0x2100/5) as the INS reports it.
  virtual void read_stored_crc(Handler<std::uint32_t> done) = 0;
  /// Writes 0x2100/1-4 (range-checked locally first: |angle| <= 5 deg).
  virtual void write_misalignment(const ParameterSet& set, Handler<void> done) = 0;
  /// 0x1010/1 = "save".
  virtual void store(Handler<void> done) = 0;
  /// 0x1011/1 = "load": defaults from the next boot.
  virtual void restore_defaults(Handler<void> done) = 0;
  virtual void write_latitude(double latitude_deg, Handler<void> done) = 0;

  /// Raw expedited SDO access for anything else in the object dictionary.
  virtual void sdo_upload(std::uint16_t index, std::uint8_t sub, Handler<std::uint32_t> done) = 0;
  virtual void sdo_download(std::uint16_t index, std::uint8_t sub, std::uint32_t value,
                            std::uint8_t size, Handler<void> done) = 0;
};

/// CRC-32 (zlib's crc32) of a parameter set as docs/icd.md §B defines it: sub 1-3 as i32
/// little-endian (micro-degrees, rounded), then sub 4 as one byte. The rig checks the INS's
/// 0x2100/5 with it.
///   expected_crc({.roll_deg = 0, .pitch_deg = 0, .yaw_deg = 0, .enabled = false}) == crc32 of 13
///   zero bytes
std::uint32_t expected_crc(const ParameterSet& set);

}  // namespace rig::ins
