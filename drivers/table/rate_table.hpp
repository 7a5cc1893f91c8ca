#pragma once
// The rate table as the rig sees it: per-axis position, rate and state, the safety inputs, and
// the commands of docs/icd.md §A. One interface; the Modbus implementation (`ModbusRateTable`,
// modbus_rate_table.hpp) reads its register map from a profile such as
// config/tables/generic-3axis.yaml, so another controller is a new YAML file, not new code.
//
// Threading: libmodbus blocks, so a `RateTable` is used from one thread at a time (the daemon
// gives each Modbus device its own worker thread). Every call returns within its deadline
// (the profile's response timeout times its attempts); none hangs.
//
// Lifecycle: constructed (configured) -> `connect()` (link up, status readable) -> commands ->
// `disconnect()`. After a timeout, bad data or a dropped connection the implementation closes the
// link and reconnects on the next call, with backoff; the failed call returns the error.
//
// Commands count as done only when the controller's `ack_seq` for the axis equals the seq that
// was written; a non-zero `reject_code` comes back as an `Errc::rejected` error whose message
// says why in words ("target outside travel (reject code 2)").
//
// Worked example:
//
//   auto profile = rig::table::TableProfile::load("config/tables/generic-3axis.yaml");
//   rig::table::ModbusRateTable table(*profile, link);
//   if (auto r = table.connect(); !r) return fail(r.error());
//   auto status = table.read_status();            // positions, states, interlock, remote, ...
//   table.enable_drives(true);
//   table.move_to(rig::table::Axis::inner, 180.0, {.speed_dps = 20, .accel_dps2 = 10});
//   // ... poll read_status() until axes[0].state == AxisState::in_position
//   table.heartbeat();                           // at least once per watchdog period
//   table.stop();                                // controlled stop of every axis
#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

#include "drivers/table/axes.hpp"
#include "rig/base/result.hpp"

namespace rig::table {

enum class AxisState : std::uint16_t {
  disabled = 0,
  holding = 1,
  moving = 2,
  in_position = 3,
  rate = 4,
  fault = 5
};

enum class FaultCode : std::uint16_t {
  none = 0,
  following_error = 1,
  overspeed = 2,
  travel_limit = 3,
  drive_fault = 4,
  watchdog_expired = 5,
  interlock_opened = 6,
  estop = 7
};

enum class RejectCode : std::uint16_t {
  accepted = 0,
  bad_mode = 1,
  target_outside_travel = 2,
  rate_or_accel_over_limit = 3,
  drives_disabled = 4,
  not_remote = 5,
  faulted = 6,
  interlock_open = 7
};

/// The state's name for machines (status JSON, logs): "disabled", "holding", "moving",
/// "in_position", "rate", "fault".
constexpr const char* name(AxisState state) {
  switch (state) {
    case AxisState::disabled:
      return "disabled";
    case AxisState::holding:
      return "holding";
    case AxisState::moving:
      return "moving";
    case AxisState::in_position:
      return "in_position";
    case AxisState::rate:
      return "rate";
    case AxisState::fault:
      return "fault";
  }
  return "unknown";
}

/// Words for a person: "watchdog expired (fault 5)", "drives disabled (reject code 4): enable
/// the drives first".
std::string describe(AxisState state);
std::string describe(FaultCode fault);
std::string describe(RejectCode reject);

struct AxisStatus {
  Axis axis = Axis::inner;  ///< which axis this entry is (the vector skips absent axes)
  double position_deg = 0;  ///< (-180, 180]
  double rate_dps = 0;
  AxisState state = AxisState::disabled;
  FaultCode fault = FaultCode::none;
  std::uint16_t ack_seq = 0;
  RejectCode reject = RejectCode::accepted;
};

struct TableStatus {
  std::vector<AxisStatus> axes;  ///< one per axis the table has: (inner, outer) on a 2-axis table
  bool interlock_closed = false;
  bool estop_ok = false;
  bool drives_enabled = false;
  bool fault = false;
  bool remote = false;
  std::uint16_t heartbeat_echo = 0;
  std::uint16_t profile_version = 0;
  std::uint32_t controller_time_ms = 0;

  /// The entry of `axis`, or nullptr when the table does not have it (the middle axis of a
  /// 2-axis table): the one way from an Axis to its status.
  const AxisStatus* find(Axis axis) const {
    for (const auto& a : axes)
      if (a.axis == axis) return &a;
    return nullptr;
  }
  /// The axes' positions (an axis the table lacks reads 0).
  math::AxisAngles positions() const {
    auto at = [this](Axis a) { return find(a) ? find(a)->position_deg : 0.0; };
    return {at(Axis::inner), at(Axis::middle), at(Axis::outer)};
  }
};

struct MoveProfile {
  double speed_dps = 10;   ///< max speed of the move
  double accel_dps2 = 10;  ///< max acceleration
};

class RateTable {
 public:
  virtual ~RateTable() = default;

  /// Number of axes of this table (2 or 3) and whether an axis exists on it.
  virtual int axis_count() const = 0;
  virtual bool has_axis(Axis axis) const = 0;

  virtual Result<void> connect() = 0;
  virtual void disconnect() = 0;

  virtual Result<TableStatus> read_status() = 0;

  virtual Result<void> enable_drives(bool on) = 0;
  /// Position move; returns once the controller acknowledged (or rejected) the block, not when
  /// the axis arrives. Watch `read_status()` for `in_position`.
  virtual Result<void> move_to(Axis axis, double target_deg, MoveProfile profile) = 0;
  virtual Result<void> set_rate(Axis axis, double rate_dps, double accel_dps2) = 0;
  virtual Result<void> hold(Axis axis) = 0;
  /// Controlled stop of every axis (the stop coil), then hold.
  virtual Result<void> stop() = 0;
  virtual Result<void> reset_faults() = 0;

  /// Writes the next heartbeat value; call at least once per watchdog period.
  virtual Result<void> heartbeat() = 0;
  /// Sets the controller's watchdog period (0 disables it).
  virtual Result<void> set_watchdog(std::chrono::milliseconds period) = 0;
};

}  // namespace rig::table
