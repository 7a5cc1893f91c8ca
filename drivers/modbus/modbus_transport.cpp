#include "drivers/modbus/modbus_transport.hpp"

#include <sys/socket.h>

#include <algorithm>
#include <cerrno>

namespace rig::modbus {

namespace {

std::string hex16(unsigned v) {
  static const char digits[] = "0123456789ABCDEF";
  std::string s = "0x";
  for (int shift = 12; shift >= 0; shift -= 4)
    s += digits[(v >> shift) & 0xF];
  return s;
}

void put16(std::vector<std::uint8_t>& v, unsigned x) {
  v.push_back(std::uint8_t(x >> 8));
  v.push_back(std::uint8_t(x));
}

}  // namespace

// ---- TcpTransport ------------------------------------------------------------------------------

int TcpTransport::bad_reply(std::string problem) {
  reply_problem_ = std::move(problem);
  errno = EMBBADDATA;
  return -1;
}

// Sends `pdu` in an MBAP frame of our own transaction id and receives one bounded reply frame
// (libmodbus frames it by function code and byte count, at most 260 bytes), then checks every
// MBAP field and the function. Fills the reply PDU, or returns -1 with errno set.
int TcpTransport::exchange(const std::vector<std::uint8_t>& pdu, std::vector<std::uint8_t>& reply) {
  const std::uint16_t tid = ++last_tid_;
  const std::size_t length = pdu.size() + 1;
  std::vector<std::uint8_t> adu(7 + pdu.size());
  const std::uint8_t mbap[7] = {
      std::uint8_t(tid >> 8), std::uint8_t(tid),     0, 0, std::uint8_t(length >> 8),
      std::uint8_t(length),   std::uint8_t(unit_id_)};
  std::copy(std::begin(mbap), std::end(mbap), adu.begin());
  std::copy(pdu.begin(), pdu.end(), adu.begin() + 7);
  for (std::size_t sent = 0; sent < adu.size();) {
    const ssize_t n =
        ::send(modbus_get_socket(ctx_), adu.data() + sent, adu.size() - sent, MSG_NOSIGNAL);
    if (n < 0) {
      if (errno == EINTR) continue;
      if (errno == EAGAIN || errno == EWOULDBLOCK) errno = ETIMEDOUT;
      return -1;
    }
    sent += std::size_t(n);
  }
  std::uint8_t rsp[MODBUS_TCP_MAX_ADU_LENGTH];
  const int n = modbus_receive_confirmation(ctx_, rsp);
  if (n < 0) {
    if (errno == EMBBADDATA)
      reply_problem_ = "the reply's byte count runs past the longest Modbus TCP frame";
    return -1;
  }
  const unsigned rtid = (rsp[0] << 8) | rsp[1], protocol = (rsp[2] << 8) | rsp[3],
                 rlength = (rsp[4] << 8) | rsp[5], unit = rsp[6], function = rsp[7];
  if (rtid != tid)
    return bad_reply("reply has transaction id " + hex16(rtid) + ", the request had " + hex16(tid) +
                     ": a stale or foreign reply");
  if (protocol != 0)
    return bad_reply("reply has protocol id " + hex16(protocol) +
                     ", not 0: not a Modbus TCP reply");
  if (rlength != unsigned(n - 6))
    return bad_reply("reply's MBAP length field says " + std::to_string(rlength) +
                     " bytes follow, its function and byte count make " + std::to_string(n - 6));
  if (unit != unsigned(unit_id_))
    return bad_reply("reply is from unit id " + std::to_string(unit) + ", the request was for " +
                     std::to_string(unit_id_));
  if (function == pdu[0] + 0x80u) {
    const int code = rsp[8];
    errno = code > 0 && code < MODBUS_EXCEPTION_MAX ? MODBUS_ENOBASE + code : EMBBADEXC;
    return -1;
  }
  if (function != pdu[0])
    return bad_reply("reply is for function " + std::to_string(function) +
                     ", the request was function " + std::to_string(pdu[0]));
  reply.assign(rsp + 7, rsp + n);
  return int(reply.size());
}

int TcpTransport::read(int function, int address, int count, int max,
                       std::vector<std::uint8_t>& data) {
  if (count < 1 || count > max) {
    errno = EMBMDATA;
    return -1;
  }
  std::vector<std::uint8_t> pdu = {std::uint8_t(function)}, reply;
  put16(pdu, unsigned(address));
  put16(pdu, unsigned(count));
  if (exchange(pdu, reply) < 0) return -1;
  const bool registers = function >= MODBUS_FC_READ_HOLDING_REGISTERS;
  const unsigned expected = registers ? 2u * unsigned(count) : (unsigned(count) + 7) / 8;
  if (reply.size() < 2 || reply[1] != expected)
    return bad_reply("reply's byte count is " + std::to_string(reply.size() < 2 ? 0 : reply[1]) +
                     " for " + std::to_string(count) + (registers ? " registers" : " bits") +
                     ", expected " + std::to_string(expected));
  data.assign(reply.begin() + 2, reply.end());
  return count;
}

// FC 5, 6, 15, 16: the reply echoes the request's first four data bytes.
int TcpTransport::write(const std::vector<std::uint8_t>& pdu) {
  std::vector<std::uint8_t> reply;
  if (exchange(pdu, reply) < 0) return -1;
  if (reply.size() != 5 || !std::equal(reply.begin(), reply.end(), pdu.begin()))
    return bad_reply("reply's echo (address, value or quantity) differs from the request");
  return 1;
}

int TcpTransport::write_single(int function, int address, unsigned value) {
  std::vector<std::uint8_t> pdu = {std::uint8_t(function)};
  put16(pdu, unsigned(address));
  put16(pdu, value);
  return write(pdu);
}

int TcpTransport::read_bits(int function, int address, int count, std::uint8_t* bits) {
  std::vector<std::uint8_t> data;
  if (read(function, address, count, MODBUS_MAX_READ_BITS, data) < 0) return -1;
  for (int i = 0; i < count; ++i)
    bits[i] = (data[std::size_t(i / 8)] >> (i % 8)) & 1;
  return count;
}

int TcpTransport::read_registers(int function, int address, int count, std::uint16_t* regs) {
  std::vector<std::uint8_t> data;
  if (read(function, address, count, MODBUS_MAX_READ_REGISTERS, data) < 0) return -1;
  for (int i = 0; i < count; ++i)
    regs[i] = std::uint16_t((data[std::size_t(2 * i)] << 8) | data[std::size_t(2 * i + 1)]);
  return count;
}

int TcpTransport::write_coil(int address, bool on) {
  return write_single(MODBUS_FC_WRITE_SINGLE_COIL, address, on ? 0xFF00 : 0x0000);
}

int TcpTransport::write_coils(int address, int count, const std::uint8_t* bits) {
  if (count < 1 || count > MODBUS_MAX_WRITE_BITS) return errno = EMBMDATA, -1;
  std::vector<std::uint8_t> pdu = {MODBUS_FC_WRITE_MULTIPLE_COILS};
  put16(pdu, unsigned(address));
  put16(pdu, unsigned(count));
  pdu.push_back(std::uint8_t((count + 7) / 8));
  for (int i = 0; i < count; ++i) {
    if (i % 8 == 0) pdu.push_back(0);
    if (bits[i]) pdu.back() |= std::uint8_t(1 << (i % 8));
  }
  return write(pdu);
}

int TcpTransport::write_register(int address, std::uint16_t value) {
  return write_single(MODBUS_FC_WRITE_SINGLE_REGISTER, address, value);
}

int TcpTransport::write_registers(int address, int count, const std::uint16_t* values) {
  if (count < 1 || count > MODBUS_MAX_WRITE_REGISTERS) return errno = EMBMDATA, -1;
  std::vector<std::uint8_t> pdu = {MODBUS_FC_WRITE_MULTIPLE_REGISTERS};
  put16(pdu, unsigned(address));
  put16(pdu, unsigned(count));
  pdu.push_back(std::uint8_t(2 * count));
  for (int i = 0; i < count; ++i)
    put16(pdu, values[i]);
  return write(pdu);
}

// ---- RtuTransport ------------------------------------------------------------------------------

int RtuTransport::read_bits(int function, int address, int count, std::uint8_t* bits) {
  if (function == MODBUS_FC_READ_COILS) return modbus_read_bits(ctx_, address, count, bits);
  return modbus_read_input_bits(ctx_, address, count, bits);
}

int RtuTransport::read_registers(int function, int address, int count, std::uint16_t* regs) {
  if (function == MODBUS_FC_READ_HOLDING_REGISTERS)
    return modbus_read_registers(ctx_, address, count, regs);
  return modbus_read_input_registers(ctx_, address, count, regs);
}

int RtuTransport::write_coil(int address, bool on) {
  return modbus_write_bit(ctx_, address, on ? 1 : 0);
}

int RtuTransport::write_coils(int address, int count, const std::uint8_t* bits) {
  return modbus_write_bits(ctx_, address, count, bits);
}

int RtuTransport::write_register(int address, std::uint16_t value) {
  return modbus_write_register(ctx_, address, value);
}

int RtuTransport::write_registers(int address, int count, const std::uint16_t* values) {
  return modbus_write_registers(ctx_, address, count, values);
}

}  // namespace rig::modbus
