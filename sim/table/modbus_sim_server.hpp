#pragma once
// The simulated table controller and INS relay served over real Modbus (libmodbus), TCP or RTU,
// with link fault injection. Implements the register map of docs/icd.md §A (profile generic-3axis)
// exactly:
//
//   unit `table_unit` (1): coils 0-2, discrete inputs 0-4, input registers 0..51 (axis blocks at
//   16k, globals 48-51), holding registers 100..201 (command blocks at 100 + 16k; 200 heartbeat,
//   201 watchdog_ms). Reads reflect the physics at the moment of the request; a command block is
//   latched when a write changes its seq register (+7), with the block's current contents.
//   Writes (FC05/06/15/16/23) take effect before the reply is sent, so a client holding the
//   reply sees them; FC22 (mask write) is answered but has no effect on the simulation.
//   Floats use the SimTable's configured word order.
//   unit `relay_unit` (2): coil 0, discrete input 0, input register 0.
//
// Unknown unit ids: over TCP the server answers exception 0x0B (gateway target device failed to
// respond), as a Modbus TCP gateway does; over RTU it stays silent, as a bus with no such slave.
// Broadcasts (unit 0) are not served.
//
// TCP: one thread runs a select() loop over the listening socket and every client (several
// clients at once: the table and relay drivers, mbpoll, ...). Port 0 binds an ephemeral port;
// `port()` reports it. RTU: the same thread serves a tty (e.g. one end of a socat pty pair).
// `stop()` returns promptly (a self-pipe wakes the loop, also during an injected delay).
//
// Link faults (thread-safe, each independently set and cleared; `fault_unit` limits them to one
// unit id, 0 = every unit). Precedence per request: drop > no reply > delay > exception > garbage.
//   set_reply_delay(ms)     answer every request ms late (0 clears). The loop is single-threaded,
//                           so a delay stalls every client, like a slow controller.
//   set_no_reply(true)      read requests and never answer (the client times out)
//   set_exception_reply(x)  answer with Modbus exception x (e.g. 0x06 busy); nullopt clears
//   set_garbage_reply(true) answer with a reply of the wrong function code (TCP) or a bad CRC (RTU)
//   set_drop_connection(true) close the client's connection on each request (TCP; RTU: silence)
//   clear_link_faults()
// Table and relay faults (interlock, e-stop, local/remote, axis faults, supply fault) are on
// SimTable and SimRelay themselves.
//
// Worked example:
//
//   rig::sim::SimTable table(table_config);
//   rig::sim::SimRelay relay(relay_config);
//   rig::sim::ModbusSimServer server({.link = rig::modbus::TcpLink{"127.0.0.1", 0}}, table,
//   &relay); if (auto r = server.start(); !r) return fail(r.error()); int port = server.port(); //
//   e.g. 40213 server.set_no_reply(true);                // the next reads time out
//   server.clear_link_faults();
//   server.stop();
#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>
#include <variant>

#include "drivers/modbus/modbus_endpoint.hpp"
#include "rig/base/result.hpp"
#include "sim/table/sim_relay.hpp"
#include "sim/table/sim_table.hpp"

namespace rig::sim {

struct SimServerConfig {
  /// TCP (host to bind, port; 0 = ephemeral) or RTU (the tty to serve).
  std::variant<rig::modbus::TcpLink, rig::modbus::RtuLink> link =
      rig::modbus::TcpLink{"127.0.0.1", 1502};
  int table_unit = 1;
  int relay_unit = 2;
};

class ModbusSimServer {
 public:
  /// `relay` may be null (then its unit id is unknown to the server).
  ModbusSimServer(SimServerConfig config, SimTable& table, SimRelay* relay);
  ~ModbusSimServer();
  ModbusSimServer(const ModbusSimServer&) = delete;
  ModbusSimServer& operator=(const ModbusSimServer&) = delete;

  /// Binds/opens and starts the serving thread. Errors: the port is taken, the tty is missing...
  Result<void> start();
  /// Stops the thread and closes every connection. Idempotent.
  void stop();
  bool running() const;
  /// The TCP port actually bound (after start), 0 for RTU.
  int port() const;

  void set_reply_delay(std::chrono::milliseconds delay);
  void set_no_reply(bool on);
  void set_exception_reply(std::optional<std::uint8_t> exception_code);
  void set_garbage_reply(bool on);
  void set_drop_connection(bool on);
  void set_fault_unit(int unit_id);
  void clear_link_faults();

  /// Requests received (served or not), and TCP clients connected now.
  std::uint64_t requests_received() const;
  int clients_connected() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace rig::sim
