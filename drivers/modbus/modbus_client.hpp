#pragma once
// A Modbus master over libmodbus, TCP or RTU: RAII over one `modbus_t`, bounded calls, automatic
// reconnection with backoff, and errors a person can act on.
//
// Threading: a libmodbus context is not thread-safe, so a `ModbusClient` is used by ONE thread at
// a time (the daemon gives each Modbus device its own worker thread). Two devices on the same
// endpoint (table unit 1, relay unit 2) use two clients.
//
// Errors: a failed call returns a `rig::Error` whose `code()` is in `modbus_category()`, carrying
// libmodbus's errno (system errno such as ETIMEDOUT/ECONNRESET/ECONNREFUSED, or libmodbus's
// EMBX* exception and EMB* protocol values), with a message like
//   "table at 127.0.0.1:1502 unit 1: read input registers 0..47: Connection timed out; is the
//    controller on and reachable?"
// `code() == std::errc::timed_out` works for the system errno values; `classify()` maps a code
// to the rig's `Errc` (timeout, disconnected, rejected for Modbus exceptions, protocol).
//
// The wire goes through a `ModbusTransport` (modbus_transport.hpp): over TCP `TcpTransport`
// frames requests itself and checks every reply field before using it (libmodbus 3.1.6 accepted
// wrong unit ids and false lengths); over RTU `RtuTransport` uses libmodbus. A mismatch is
// EMBBADDATA with the mismatch in words ("reply has transaction id 0x0002, the request had
// 0x0001: a stale or foreign reply"). A reply must arrive whole within the response timeout (no
// inter-byte timeout to stretch it).
//
// Link recovery: after a timeout, bad data or a dropped connection the client closes the link;
// the next try reconnects, first waiting a backoff (backoff_initial doubled per consecutive
// failure, at most backoff_max). A call makes up to `attempts` tries and never takes longer than
// `endpoint().worst_case_call()`: the response, byte and connect timeouts are all set.
//
// Worked example:
//
//   rig::modbus::ModbusEndpoint ep;
//   ep.name = "table"; ep.link = rig::modbus::TcpLink{"127.0.0.1", 1502}; ep.unit_id = 1;
//   rig::modbus::ModbusClient client(ep);
//   client.set_transaction_observer([&](const rig::modbus::Transaction& t) { log(t); });
//   auto regs = client.read_input_registers(0, 8);       // Result<std::vector<uint16_t>>
//   if (!regs) return regs.error();
//   double position = client.decode_float(&(*regs)[0]);  // per the endpoint's word order
//   std::uint16_t block[8] = {1, 0, 0, 0, 0, 0, 0, 7};
//   client.encode_float(180.0f, &block[1]);
//   if (auto w = client.write_registers(100, block); !w) return w.error();
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <system_error>
#include <vector>

#include "drivers/modbus/modbus_endpoint.hpp"
#include "rig/base/result.hpp"

namespace rig::modbus {

/// The category of libmodbus errno values; message() is `modbus_strerror`.
const std::error_category& modbus_category() noexcept;
inline std::error_code make_modbus_error(int errnum) noexcept {
  return {errnum, modbus_category()};
}

/// The rig's kind for a Modbus error code: Errc::timeout (ETIMEDOUT), Errc::disconnected
/// (refused, reset, broken pipe, no such device...), Errc::rejected (a Modbus exception reply),
/// Errc::protocol (bad CRC, bad data, bad slave, unexpected exception). Codes outside the modbus
/// category come back unchanged when they are `rig::Errc`, else Errc::failed.
Errc classify(const std::error_code& code) noexcept;

/// float32 <-> two registers, in the given word order (see WordOrder).
///   std::uint16_t r[2]; encode_float(1.0f, WordOrder::abcd, r);   // r = {0x3F80, 0x0000}
///   encode_float(1.0f, WordOrder::cdab, r);                       // r = {0x0000, 0x3F80}
void encode_float(float value, WordOrder order, std::uint16_t* two_registers);
float decode_float(const std::uint16_t* two_registers, WordOrder order);

/// One request/response exchange (one try), for the session's Modbus transaction log.
struct Transaction {
  std::chrono::system_clock::time_point started;
  std::chrono::microseconds duration{0};
  int unit_id = 0;
  int function = 0;  ///< Modbus function code: 1, 2, 3, 4, 5, 6, 15, 16
  int address = 0;
  int count = 0;
  std::vector<std::uint16_t> values;  ///< registers, or coils as 0/1; written or read
  bool ok = false;
  std::error_code error;  ///< when !ok
  std::string error_text;
};

class ModbusClient {
 public:
  explicit ModbusClient(ModbusEndpoint endpoint);
  ~ModbusClient();
  ModbusClient(ModbusClient&&) noexcept;
  ModbusClient& operator=(ModbusClient&&) noexcept;
  ModbusClient(const ModbusClient&) = delete;
  ModbusClient& operator=(const ModbusClient&) = delete;

  const ModbusEndpoint& endpoint() const;

  /// Opens the link now (otherwise the first call does). Honours the backoff after failures.
  ///   if (auto r = client.connect(); !r) std::cerr << r.error().message();
  ///   // "table at 127.0.0.1:1502 unit 1: connect: Connection refused; is the controller on
  ///   //  and reachable?"
  Result<void> connect();
  void close();
  bool connected() const;

  /// FC01 / FC02: `count` bits from `address`.  read_coils(0, 3) -> {drives, stop, reset}
  Result<std::vector<bool>> read_coils(int address, int count);
  Result<std::vector<bool>> read_discrete_inputs(int address, int count);
  /// FC04 / FC03: `count` registers (<= 125) from `address`.
  Result<std::vector<std::uint16_t>> read_input_registers(int address, int count);
  Result<std::vector<std::uint16_t>> read_holding_registers(int address, int count);
  /// FC05 / FC15.   write_coil(1, true)  // the table's stop coil
  Result<void> write_coil(int address, bool on);
  Result<void> write_coils(int address, const std::vector<bool>& bits);
  /// FC06 / FC16 (<= 123 registers).   write_register(200, heartbeat++)
  Result<void> write_register(int address, std::uint16_t value);
  Result<void> write_registers(int address, std::span<const std::uint16_t> values);

  /// Float helpers in this endpoint's word order.
  void encode_float(float value, std::uint16_t* two_registers) const;
  float decode_float(const std::uint16_t* two_registers) const;

  /// Called after every try, successful or not, on the calling thread.
  void set_transaction_observer(std::function<void(const Transaction&)> observer);

  /// Number of links opened so far (tests use it to see a reconnection).
  int connections_opened() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace rig::modbus
