#pragma once
// A rate-table controller's register map and limits, read from a YAML profile such as
// config/tables/generic-3axis.yaml (docs/icd.md §A). Another controller layout or word order is a
// new profile file, not new code. Every register address must be given; unknown keys are errors
// with file:line.
//
// Worked example:
//
//   auto profile = rig::table::TableProfile::load("config/tables/generic-2axis.yaml");
//   if (!profile) { std::cerr << profile.error().message() << '\n'; return 2; }
//   // e.g. "generic-2axis.yaml:14: coils: unknown key 'drive_enable' (known: drives_enable, ...)"
//   profile->axis_count();                       // 2
//   profile->find(rig::table::Axis::outer)->block;   // 2 (input block at 32, command at 132)
//   profile->input_address(*profile->find(Axis::outer), profile->input.ack_seq);   // 38
#include <chrono>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "drivers/modbus/modbus_endpoint.hpp"
#include "drivers/table/rate_table.hpp"
#include "rig/base/result.hpp"

namespace rig::table {

struct AxisProfile {
  Axis axis = Axis::inner;
  int block = 0;  ///< k on the wire: input block at input.base + stride*k, command likewise
  bool unlimited = true;
  double min_deg = -180, max_deg = 180;  ///< travel when !unlimited
  double max_rate_dps = 0;
  double max_accel_dps2 = 0;
};

struct TableProfile {
  std::string name;  ///< "generic-3axis"
  std::string file;  ///< where it was loaded from
  std::uint16_t profile_version = 0x0100;
  rig::modbus::WordOrder word_order = rig::modbus::WordOrder::abcd;
  std::chrono::milliseconds watchdog{1000};
  std::chrono::milliseconds command_ack_timeout{500};

  struct Coils {
    int drives_enable = 0, stop = 1, fault_reset = 2;
  } coils;
  struct Discretes {
    int interlock_closed = 0, estop_ok = 1, drives_enabled = 2, fault = 3, remote = 4;
  } discretes;
  struct Inputs {
    int base = 0, stride = 16;
    int position_deg = 0, rate_dps = 2, state = 4, fault_code = 5, ack_seq = 6, reject_code = 7;
    int heartbeat_echo = 48, profile_version = 49, controller_time_ms = 50;
  } input;
  struct Holdings {
    int base = 100, stride = 16;
    int mode = 0, target_deg = 1, rate_dps = 3, accel_dps2 = 5, seq = 7;
    int heartbeat = 200, watchdog_ms = 201;
  } holding;
  std::vector<AxisProfile> axes;  ///< in axis order: inner, [middle,] outer

  /// Loads and validates a profile file. Errors carry file:line.
  static Result<TableProfile> load(const std::string& path);
  /// Same from text (`file` is used in messages).
  static Result<TableProfile> parse(const std::string& yaml_text, std::string_view file);

  int axis_count() const { return int(axes.size()); }
  const AxisProfile* find(Axis axis) const;
  int input_address(const AxisProfile& a, int offset) const {
    return input.base + input.stride * a.block + offset;
  }
  int holding_address(const AxisProfile& a, int offset) const {
    return holding.base + holding.stride * a.block + offset;
  }
  /// First input register and count covering every axis block field and the globals (<= 125).
  std::pair<int, int> input_span() const;
};

}  // namespace rig::table
