#pragma once
// `SimApp`: the whole simulated rig of `rig-sim`, wired together on one io_context:
//   - SimTable + SimRelay served by ModbusSimServer (docs/icd.md §A; its own thread),
//   - the simulated CANopen INS (docs/icd.md §B) on a port of a VirtualBus served over TCP by a
//     SocketcandServer (docs/icd.md §C), or, with `can.transport: socketcan`, on a SocketCanBus,
//   - a control interface: JSON lines on a Unix stream socket (the protocol below).
//
// Lifecycle: construct -> start() (binds everything; then `ready_line()`) -> stop() (cancels
// every outstanding operation: io_context::run() then returns by itself) -> destroy.
//
// ---------------------------------------------------------------------------------------------
// Control protocol (docs/rig-sim.md has the same with examples)
//
// One JSON object per line in each direction on the control socket. Request:
//   {"id": <any, echoed>, "cmd": "<command>", ...arguments}
// Reply (one line per request, in order):
//   {"id": ..., "ok": true, "result": {...}}
//   {"id": ..., "ok": false, "error": "<what went wrong and what to do>"}
// A line that is not a JSON object gets {"id": null, "ok": false, "error": "..."}.
// Each command is one entry of a command table (sim_app.cpp): it reads only its own arguments,
// its refusal is the reply's "error", and a refused request changes nothing.
//
// CAN bus (the virtual bus; errors under transport socketcan). Optional scope on drop, delay,
// corrupt: "port" (label: "ins", "tcp1", "tcp2", ... in connection order), "id_min", "id_max".
//   {"cmd":"can.drop","probability":0.1}        lose 10 % of the frames
//   {"cmd":"can.drop","next":4,"id_min":384,"id_max":1279}   lose the next 4 PDO frames
//   {"cmd":"can.delay","ms":50,"port":"ins"}    the INS's frames arrive 50 ms late
//   {"cmd":"can.corrupt","probability":1.0}     flip one data byte of every frame
//   {"cmd":"can.clear"}  or {"cmd":"can.clear","fault":"drop"|"delay"|"corrupt"}
//   {"cmd":"can.stats"}  -> {"frames","deliveries","dropped","delayed","corrupted","ports":[..]}
// INS ("on" defaults to true; false clears that fault):
//   {"cmd":"ins.stop_stream","on":true}   {"cmd":"ins.reboot"}
//   {"cmd":"ins.fail_next_store"}         {"cmd":"ins.freeze","on":true}
//   {"cmd":"ins.wrong_sdo_index"}         {"cmd":"ins.sensor_fault"}
//   {"cmd":"ins.corrupt_stored_set"}      {"cmd":"ins.clear"}
//   {"cmd":"ins.reboot_at_next_upload"}   (the next 0x2100 write reboots the node, unanswered)
// Modbus link (all units, or "unit": N for one):
//   {"cmd":"modbus.delay","ms":300}       {"cmd":"modbus.timeout","on":true}   (no reply)
//   {"cmd":"modbus.exception","code":6}   ("code": null clears)
//   {"cmd":"modbus.garbage","on":true}    {"cmd":"modbus.drop_connection","on":true}
//   {"cmd":"modbus.clear"}
// Table front panel and drives ("axis": 0|1|2 or "inner"|"middle"|"outer"; "code": 1..7):
//   {"cmd":"table.fault","axis":"outer","code":4}     latch a drive fault (rig resets it)
//   {"cmd":"table.interlock","closed":false}          {"cmd":"table.estop","pressed":true}
//   {"cmd":"table.remote","remote":false}
//   {"cmd":"table.heartbeats"} -> {"writes", "worst_gap_ms", "since_s"}: how regularly the
//   heartbeat register was written, as the controller's watchdog sees it (the open gap up to
//   now included); "reset": true starts a new record after this one is read
// Relay: {"cmd":"relay.supply_fault","on":true}
// Everything: {"cmd":"clear"}: CAN, INS, Modbus and relay faults cleared; interlock closed,
//   e-stop released, remote on. Latched axis faults stay latched (the rig resets them through
//   the fault_reset coil, as on hardware).
// Reading: {"cmd":"truth"} -> {"ins": {"misalignment_deg":[r,p,y], "accel_bias_ug":[..],
//   "gyro_bias_dph":[..], "power_on_count", "powered", "booted", "aligned", "nmt_state",
//   "attitude_error_deg":[..], "heading_error_at_alignment_deg", "stored_set_valid"},
//   "table": {"base_azimuth_deg", "base_tilt_roll_deg", "base_tilt_pitch_deg",
//   "encoder_offset_deg":{"inner","middle","outer"}, "inner_middle_nonorthogonality_deg",
//   "middle_outer_nonorthogonality_deg", "fixture_error_deg":{"roll","pitch","heading"}},
//   "seed"}
//   {"cmd":"state"} -> {"table": {"axes":[{"axis","position_deg","rate_dps","state",
//   "state_code","fault","ack_seq","reject"}], "moving", "all_stopped", "stop_reason",
//   "stop_ago_s" (null if never stopped), "interlock_closed", "estop_ok", "drives_enabled",
//   "remote", "fault", "watchdog_ms"}, "relay": {"coil","power_good","load_current_ma"},
//   "ins_faults": {...}, "modbus": {"requests","clients"}, "can": {...can.stats}}
//   {"cmd":"help"} -> {"commands":[...]}
// ---------------------------------------------------------------------------------------------
//
// Worked example:
//
//   boost::asio::io_context io;
//   rig::sim::SimApp app(io, *config, {.state_dir = "/tmp/rig-sim", .modbus_port = 0,
//                                      .can_port = 0});
//   if (auto r = app.start(); !r) { std::cerr << r.error().message() << '\n'; return 1; }
//   std::cout << app.ready_line() << std::endl;
//   // "rig-sim ready modbus=127.0.0.1:40321 can=127.0.0.1:40322 bus=vcan0
//   //  control=/tmp/rig-sim/control.sock"
//   io.run();   // until app.stop(), e.g. from a signal handler
#include <boost/asio/io_context.hpp>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "rig/base/result.hpp"
#include "sim/app/sim_config.hpp"

namespace rig::sim {

struct SimAppOptions {
  std::filesystem::path state_dir;    ///< INS non-volatile memory and the default control socket
  std::optional<int> modbus_port;     ///< overrides modbus.port (0 = free port)
  std::optional<int> can_port;        ///< overrides can.port (0 = free port)
  std::optional<std::uint64_t> seed;  ///< overrides seed (and the INS seed)
  std::filesystem::path control;      ///< control socket; empty = state_dir / "control.sock"
};

class SimApp {
 public:
  SimApp(boost::asio::io_context& io, SimAppConfig config, SimAppOptions options);
  ~SimApp();
  SimApp(const SimApp&) = delete;
  SimApp& operator=(const SimApp&) = delete;

  /// Creates the state directory, starts the Modbus server, the bus, the INS and the control
  /// socket. Errors name the part and the address: "modbus server: cannot bind ...".
  Result<void> start();
  /// Stops every part and cancels outstanding operations. Idempotent.
  void stop();

  /// The one line rig-sim prints when ready (see the example above).
  std::string ready_line() const;
  int modbus_port() const;
  int can_port() const;
  const std::filesystem::path& control_path() const;

  /// Executes one control request (the protocol above) and returns the reply object. Call it
  /// on the io_context's thread.
  nlohmann::json handle(const nlohmann::json& request);

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace rig::sim
