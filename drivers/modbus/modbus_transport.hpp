#pragma once
// How a `ModbusClient` puts one request on the wire and reads its reply: one small interface,
// `ModbusTransport`, with one implementation per link kind (docs/icd.md §A, "Transports").
//
// - `TcpTransport` frames Modbus TCP itself and checks every field of the reply before using it:
//   transaction id (its own, counting up), protocol id 0, the MBAP length against the bytes the
//   function and byte count make, unit id, function, byte count against the quantity asked, and
//   the echo of a write. A mismatch fails with EMBBADDATA and `reply_problem()` says what was
//   wrong ("reply is from unit id 3, the request was for 1"). The reply is read as one bounded
//   frame (libmodbus's `modbus_receive_confirmation`, at most 260 bytes, framed by function code
//   and byte count, never by the MBAP length), which must arrive whole within the response
//   timeout.
//   Why not libmodbus's own request functions: libmodbus 3.1.6 (Debian 12) accepted a reply with
//   a protocol id other than 0, a reply from another unit id, a false MBAP length and a write
//   echo with another value (docs/robustness.md, "Hostile peers"); a controller, gateway or
//   stale connection that sends such a reply would have had its data taken for the table's.
// - `RtuTransport` goes through libmodbus's request functions, which frame RTU by function and
//   byte count and check the CRC.
//
// Both work on the libmodbus context the client owns (it connects, sets the timeouts, closes);
// a transport never owns the context or the link. Every call returns what libmodbus's calls
// return: the count (or 1 for a write) on success, -1 with errno set (a system errno, or a
// libmodbus EMB* / exception value) on failure. One thread at a time, like the client.
//
// Worked example (what ModbusClient does for read_input_registers(0, 8) over TCP):
//
//   modbus_t* ctx = modbus_new_tcp_pi("127.0.0.1", "1502");
//   modbus_connect(ctx);
//   std::unique_ptr<rig::modbus::ModbusTransport> t =
//       std::make_unique<rig::modbus::TcpTransport>(ctx, /*unit_id=*/1);
//   std::uint16_t regs[8];
//   t->clear_reply_problem();
//   if (t->read_registers(MODBUS_FC_READ_INPUT_REGISTERS, 0, 8, regs) < 0)
//     std::cerr << modbus_strerror(errno) << " (" << t->reply_problem() << ")\n";
//   // e.g. "Invalid data (reply has transaction id 0x0002, the request had 0x0001: a stale or
//   //       foreign reply)"
#include <modbus/modbus.h>

#include <cstdint>
#include <string>
#include <vector>

namespace rig::modbus {

class ModbusTransport {
 public:
  virtual ~ModbusTransport() = default;

  /// FC01 (coils) or FC02 (discrete inputs): `count` bits, one per byte (0/1), into `bits`.
  virtual int read_bits(int function, int address, int count, std::uint8_t* bits) = 0;
  /// FC03 (holding) or FC04 (input registers): `count` registers into `registers`.
  virtual int read_registers(int function, int address, int count, std::uint16_t* registers) = 0;
  /// FC05.
  virtual int write_coil(int address, bool on) = 0;
  /// FC15: `count` bits, one per byte (0/1).
  virtual int write_coils(int address, int count, const std::uint8_t* bits) = 0;
  /// FC06.
  virtual int write_register(int address, std::uint16_t value) = 0;
  /// FC16.
  virtual int write_registers(int address, int count, const std::uint16_t* values) = 0;

  /// What was wrong with a reply since the last `clear_reply_problem()`, in words; empty when
  /// errno says it all.
  const std::string& reply_problem() const { return reply_problem_; }
  void clear_reply_problem() { reply_problem_.clear(); }

 protected:
  std::string reply_problem_;
};

/// Modbus TCP, framed and checked by the rig (see above).
class TcpTransport final : public ModbusTransport {
 public:
  /// `ctx` is a connected (or to be connected) libmodbus TCP context, not owned.
  TcpTransport(modbus_t* ctx, int unit_id) : ctx_(ctx), unit_id_(unit_id) {}

  int read_bits(int function, int address, int count, std::uint8_t* bits) override;
  int read_registers(int function, int address, int count, std::uint16_t* registers) override;
  int write_coil(int address, bool on) override;
  int write_coils(int address, int count, const std::uint8_t* bits) override;
  int write_register(int address, std::uint16_t value) override;
  int write_registers(int address, int count, const std::uint16_t* values) override;

 private:
  int bad_reply(std::string problem);
  int exchange(const std::vector<std::uint8_t>& pdu, std::vector<std::uint8_t>& reply);
  int read(int function, int address, int count, int max, std::vector<std::uint8_t>& data);
  int write(const std::vector<std::uint8_t>& pdu);
  int write_single(int function, int address, unsigned value);

  modbus_t* ctx_;
  int unit_id_;
  std::uint16_t last_tid_ = 0;
};

/// Modbus RTU through libmodbus's request functions.
class RtuTransport final : public ModbusTransport {
 public:
  /// `ctx` is a libmodbus RTU context with the slave (unit id) set, not owned.
  explicit RtuTransport(modbus_t* ctx) : ctx_(ctx) {}

  int read_bits(int function, int address, int count, std::uint8_t* bits) override;
  int read_registers(int function, int address, int count, std::uint16_t* registers) override;
  int write_coil(int address, bool on) override;
  int write_coils(int address, int count, const std::uint8_t* bits) override;
  int write_register(int address, std::uint16_t value) override;
  int write_registers(int address, int count, const std::uint16_t* values) override;

 private:
  modbus_t* ctx_;
};

}  // namespace rig::modbus
