#pragma once
// RateTable over Modbus per docs/icd.md §A, with the register map from a TableProfile.
//
// - Commands: the axis block (+0..+7: mode, target, rate, accel, seq) is written in one FC16
//   with a new seq; the call returns when the controller's ack_seq equals that seq (polled
//   within the profile's command_ack_timeout), as Errc::rejected with the reject code in words
//   and what to do when reject_code != 0, as Errc::timeout when no ack comes.
// - Before sending, targets, speeds and accelerations are checked against the profile's travel
//   and limits (Errc::out_of_range); an axis the table lacks is Errc::invalid_argument.
// - enable_drives waits for the drives_enabled input (Errc::device_fault with the reason, e.g.
//   the e-stop, when they do not follow); reset_faults reports faults still latched after reset.
// - Link errors come from ModbusClient (modbus category, reconnect with backoff).
// - The float word order is the profile's (it overrides the endpoint's).
// - TableStatus::axes lists the profile's axes in order (inner, middle, outer; inner, outer on a
//   2-axis table); AxisStatus::axis says which is which.
//
// Worked example:
//
//   auto profile = rig::table::TableProfile::load("config/tables/generic-3axis.yaml");
//   rig::modbus::ModbusEndpoint link;
//   link.name = "table"; link.link = rig::modbus::TcpLink{"127.0.0.1", 1502};
//   rig::table::ModbusRateTable table(*profile, link);
//   table.set_transaction_observer([&](const rig::modbus::Transaction& t) { session.log(t); });
//   if (auto r = table.connect(); !r) return r.error();
//   table.enable_drives(true);
//   auto moved = table.move_to(rig::table::Axis::middle, 120, {.speed_dps = 20, .accel_dps2 = 10});
//   // !moved: "table at 127.0.0.1:1502 unit 1: move middle to 120.000 deg: target 120.000 deg
//   //          is outside the middle axis travel -95.000..95.000 deg"
#include <functional>

#include "drivers/modbus/modbus_client.hpp"
#include "drivers/table/rate_table.hpp"
#include "drivers/table/table_profile.hpp"

namespace rig::table {

class ModbusRateTable final : public RateTable {
 public:
  ModbusRateTable(TableProfile profile, rig::modbus::ModbusEndpoint endpoint);

  const TableProfile& profile() const { return profile_; }
  rig::modbus::ModbusClient& client() { return client_; }
  void set_transaction_observer(std::function<void(const rig::modbus::Transaction&)> observer) {
    client_.set_transaction_observer(std::move(observer));
  }

  int axis_count() const override { return profile_.axis_count(); }
  bool has_axis(Axis axis) const override { return profile_.find(axis) != nullptr; }

  /// Opens the link, reads the status, checks profile_version and picks up ack_seq per axis.
  Result<void> connect() override;
  void disconnect() override;
  Result<TableStatus> read_status() override;
  Result<void> enable_drives(bool on) override;
  Result<void> move_to(Axis axis, double target_deg, MoveProfile profile) override;
  Result<void> set_rate(Axis axis, double rate_dps, double accel_dps2) override;
  Result<void> hold(Axis axis) override;
  Result<void> stop() override;
  Result<void> reset_faults() override;
  Result<void> heartbeat() override;
  Result<void> set_watchdog(std::chrono::milliseconds period) override;

 private:
  Result<void> command(const AxisProfile& axis, std::uint16_t mode, double target, double rate,
                       double accel, const std::string& what);
  Result<const AxisProfile*> axis_or_error(Axis axis, const std::string& what) const;
  Error fail(Errc code, const std::string& what, const std::string& why) const;
  std::string faults_text(const TableStatus& s) const;

  TableProfile profile_;
  rig::modbus::ModbusClient client_;
  std::array<std::uint16_t, 3> seq_{};
  std::uint16_t heartbeat_ = 0;
};

}  // namespace rig::table
