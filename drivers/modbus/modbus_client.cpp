#include "drivers/modbus/modbus_client.hpp"

#include <modbus/modbus.h>
#include <sys/socket.h>
#include <sys/time.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <optional>
#include <thread>

#include "drivers/modbus/modbus_transport.hpp"

namespace rig::modbus {

namespace {

class ModbusCategory final : public std::error_category {
 public:
  const char* name() const noexcept override { return "modbus"; }
  std::string message(int value) const override { return modbus_strerror(value); }
  std::error_condition default_error_condition(int value) const noexcept override {
    if (value > 0 && value < MODBUS_ENOBASE) return {value, std::generic_category()};
    return {value, *this};
  }
};

bool is_exception(int err) {
  return err > MODBUS_ENOBASE && err <= EMBXGTAR;
}

std::string hint(int err, bool tcp) {
  switch (err) {
    case ETIMEDOUT:
    case ECONNREFUSED:
    case EHOSTUNREACH:
    case ENETUNREACH:
      return "; is the controller on and reachable?";
    case ECONNRESET:
    case EPIPE:
      return "; the controller dropped the connection (reconnecting on the next call)";
    case ENOENT:
    case ENODEV:
    case EACCES:
      return "; check the serial device path and its permissions";
    case EMBXILFUN:
    case EMBXILADD:
      return "; check the device profile's register map and unit id";
    case EMBXILVAL:
      return "; the device refused the value";
    case EMBXSBUSY:
    case EMBXSFAIL:
      return "; the device reports it cannot serve the request now";
    case EMBXGPATH:
    case EMBXGTAR:
      return "; no device answers at this unit id behind the gateway; check unit_id";
    case EMBBADCRC:
    case EMBBADDATA:
    case EMBBADEXC:
    case EMBUNKEXC:
    case EMBBADSLAVE:
      if (tcp)
        return "; garbled or foreign reply: check the host and port are the controller's and the "
               "unit id, and that no other client shares this connection";
      return "; garbled or foreign reply: check wiring, baud rate, unit id and that only one "
             "master is on the line";
    default:
      return "";
  }
}

std::string range(const char* what, int address, int count) {
  std::string s = std::string(what) + " " + std::to_string(address);
  if (count > 1) s += ".." + std::to_string(address + count - 1);
  return s;
}

}  // namespace

const std::error_category& modbus_category() noexcept {
  static const ModbusCategory category;
  return category;
}

Errc classify(const std::error_code& code) noexcept {
  if (code.category() == rig_category()) return static_cast<Errc>(code.value());
  if (code.category() != modbus_category()) return Errc::failed;
  const int v = code.value();
  if (v == ETIMEDOUT) return Errc::timeout;
  if (is_exception(v)) return Errc::rejected;
  if (v > MODBUS_ENOBASE) return Errc::protocol;
  return Errc::disconnected;
}

void encode_float(float value, WordOrder order, std::uint16_t* r) {
  std::uint32_t bits = 0;
  std::memcpy(&bits, &value, sizeof bits);
  const std::uint16_t ab = std::uint16_t(bits >> 16), cd = std::uint16_t(bits & 0xFFFF);
  auto swap = [](std::uint16_t w) { return std::uint16_t((w << 8) | (w >> 8)); };
  switch (order) {
    case WordOrder::abcd:
      r[0] = ab, r[1] = cd;
      break;
    case WordOrder::cdab:
      r[0] = cd, r[1] = ab;
      break;
    case WordOrder::badc:
      r[0] = swap(ab), r[1] = swap(cd);
      break;
    case WordOrder::dcba:
      r[0] = swap(cd), r[1] = swap(ab);
      break;
  }
}

float decode_float(const std::uint16_t* r, WordOrder order) {
  auto swap = [](std::uint16_t w) { return std::uint16_t((w << 8) | (w >> 8)); };
  std::uint16_t ab = 0, cd = 0;
  switch (order) {
    case WordOrder::abcd:
      ab = r[0], cd = r[1];
      break;
    case WordOrder::cdab:
      ab = r[1], cd = r[0];
      break;
    case WordOrder::badc:
      ab = swap(r[0]), cd = swap(r[1]);
      break;
    case WordOrder::dcba:
      ab = swap(r[1]), cd = swap(r[0]);
      break;
  }
  const std::uint32_t bits = (std::uint32_t(ab) << 16) | cd;
  float value = 0;
  std::memcpy(&value, &bits, sizeof value);
  return value;
}

struct ModbusClient::Impl {
  ModbusEndpoint ep;
  modbus_t* ctx = nullptr;
  bool connected = false;
  int consecutive_failures = 0;
  int opened = 0;
  std::chrono::steady_clock::time_point next_connect{};
  std::function<void(const Transaction&)> observer;
  std::unique_ptr<ModbusTransport> transport;  // TCP framed by the rig, RTU by libmodbus

  explicit Impl(ModbusEndpoint e) : ep(std::move(e)) {}
  ~Impl() {
    close();
    if (ctx) modbus_free(ctx);
  }

  void close() {
    if (ctx && connected) modbus_close(ctx);
    connected = false;
  }

  Error error(const std::string& what, int err) const {
    std::string text = ep.describe() + ": " + what + ": " + modbus_strerror(err);
    if (transport && !transport->reply_problem().empty())
      text += " (" + transport->reply_problem() + ")";
    return Error(make_modbus_error(err), text + hint(err, tcp()));
  }

  void failed() {
    close();
    ++consecutive_failures;
    auto backoff = ep.backoff_initial;
    for (int i = 1; i < consecutive_failures && backoff < ep.backoff_max; ++i)
      backoff *= 2;
    backoff = std::min(backoff, ep.backoff_max);
    next_connect = std::chrono::steady_clock::now() + backoff;
  }

  Result<void> make_context() {
    if (ctx) return ok();
    if (auto v = ep.validate(); !v) return v.error();
    if (const auto* tcp = std::get_if<TcpLink>(&ep.link)) {
      ctx = modbus_new_tcp_pi(tcp->host.c_str(), std::to_string(tcp->port).c_str());
    } else {
      const auto& rtu = std::get<RtuLink>(ep.link);
      ctx = modbus_new_rtu(rtu.device.c_str(), rtu.baud, rtu.parity, rtu.data_bits, rtu.stop_bits);
    }
    if (!ctx) return error("create the libmodbus context", errno);
    modbus_set_slave(ctx, ep.unit_id);
    if (tcp())
      transport = std::make_unique<TcpTransport>(ctx, ep.unit_id);
    else
      transport = std::make_unique<RtuTransport>(ctx);
    modbus_set_error_recovery(ctx, MODBUS_ERROR_RECOVERY_NONE);
    const auto us = std::chrono::duration_cast<std::chrono::microseconds>(ep.response_timeout);
    modbus_set_response_timeout(ctx, std::uint32_t(us.count() / 1000000),
                                std::uint32_t(us.count() % 1000000));
    // No inter-byte timeout: the whole reply must arrive within the response timeout, so a peer
    // trickling bytes cannot stretch a call past its deadline.
    modbus_set_byte_timeout(ctx, 0, 0);
    return ok();
  }

  Result<void> ensure_connected() {
    if (connected) return ok();
    if (auto r = make_context(); !r) return r;
    if (consecutive_failures > 0) std::this_thread::sleep_until(next_connect);
    if (modbus_connect(ctx) == -1) {
      const int err = errno;
      failed();
      return error("connect", err);
    }
    connected = true;
    ++opened;
    if (tcp()) {
      const auto us = std::chrono::duration_cast<std::chrono::microseconds>(ep.response_timeout);
      timeval tv{us.count() / 1000000, us.count() % 1000000};
      setsockopt(modbus_get_socket(ctx), SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof tv);
    }
    if (std::holds_alternative<RtuLink>(ep.link)) modbus_flush(ctx);
    return ok();
  }

  // One call: up to `attempts` tries of `op`, which returns libmodbus's rc and fills `t.values`.
  template <class Op>
  Result<void> run(const std::string& what, int function, int address, int count, Op&& op,
                   std::vector<std::uint16_t> written = {}) {
    std::optional<Error> last;
    for (int attempt = 0; attempt < ep.attempts; ++attempt) {
      if (auto r = ensure_connected(); !r) {
        last = r.error();
        continue;
      }
      Transaction t;
      t.started = std::chrono::system_clock::now();
      t.unit_id = ep.unit_id;
      t.function = function;
      t.address = address;
      t.count = count;
      t.values = written;
      const auto start = std::chrono::steady_clock::now();
      transport->clear_reply_problem();
      const int rc = op(t);
      const int err = errno;
      t.duration = std::chrono::duration_cast<std::chrono::microseconds>(
          std::chrono::steady_clock::now() - start);
      t.ok = rc >= 0;
      if (!t.ok) {
        t.error = make_modbus_error(err);
        t.error_text = modbus_strerror(err);
      }
      if (observer) observer(t);
      if (t.ok) {
        consecutive_failures = 0;
        return ok();
      }
      last = error(what, err);
      if (is_exception(err)) return *last;  // the device answered; the link is fine
      failed();
    }
    return *last;
  }

  bool tcp() const { return std::holds_alternative<TcpLink>(ep.link); }

  Result<std::vector<bool>> read_bits(const char* name, int function, int address, int count) {
    std::vector<std::uint8_t> buf(std::size_t(std::max(count, 0)));
    auto r = run(range(name, address, count), function, address, count, [&](Transaction& t) {
      const int rc = transport->read_bits(function, address, count, buf.data());
      if (rc >= 0) t.values.assign(buf.begin(), buf.end());
      return rc;
    });
    if (!r) return r.error();
    return std::vector<bool>(buf.begin(), buf.end());
  }

  Result<std::vector<std::uint16_t>> read_regs(const char* name, int function, int address,
                                               int count) {
    std::vector<std::uint16_t> buf(std::size_t(std::max(count, 0)));
    auto r = run(range(name, address, count), function, address, count, [&](Transaction& t) {
      const int rc = transport->read_registers(function, address, count, buf.data());
      if (rc >= 0) t.values = buf;
      return rc;
    });
    if (!r) return r.error();
    return buf;
  }
};

ModbusClient::ModbusClient(ModbusEndpoint endpoint)
    : impl_(std::make_unique<Impl>(std::move(endpoint))) {}
ModbusClient::~ModbusClient() = default;
ModbusClient::ModbusClient(ModbusClient&&) noexcept = default;
ModbusClient& ModbusClient::operator=(ModbusClient&&) noexcept = default;

const ModbusEndpoint& ModbusClient::endpoint() const {
  return impl_->ep;
}

Result<void> ModbusClient::connect() {
  return impl_->ensure_connected();
}
void ModbusClient::close() {
  impl_->close();
}
bool ModbusClient::connected() const {
  return impl_->connected;
}
int ModbusClient::connections_opened() const {
  return impl_->opened;
}

Result<std::vector<bool>> ModbusClient::read_coils(int address, int count) {
  return impl_->read_bits("read coils", MODBUS_FC_READ_COILS, address, count);
}

Result<std::vector<bool>> ModbusClient::read_discrete_inputs(int address, int count) {
  return impl_->read_bits("read discrete inputs", MODBUS_FC_READ_DISCRETE_INPUTS, address, count);
}

Result<std::vector<std::uint16_t>> ModbusClient::read_input_registers(int address, int count) {
  return impl_->read_regs("read input registers", MODBUS_FC_READ_INPUT_REGISTERS, address, count);
}

Result<std::vector<std::uint16_t>> ModbusClient::read_holding_registers(int address, int count) {
  return impl_->read_regs("read holding registers", MODBUS_FC_READ_HOLDING_REGISTERS, address,
                          count);
}

Result<void> ModbusClient::write_coil(int address, bool on) {
  return impl_->run("write coil " + std::to_string(address) + " = " + (on ? "1" : "0"),
                    MODBUS_FC_WRITE_SINGLE_COIL, address, 1,
                    [&](Transaction&) { return impl_->transport->write_coil(address, on); },
                    {std::uint16_t(on)});
}

Result<void> ModbusClient::write_coils(int address, const std::vector<bool>& bits) {
  std::vector<std::uint8_t> buf(bits.begin(), bits.end());
  const int n = int(buf.size());
  return impl_->run(
      range("write coils", address, n), MODBUS_FC_WRITE_MULTIPLE_COILS, address, n,
      [&](Transaction&) { return impl_->transport->write_coils(address, n, buf.data()); },
      std::vector<std::uint16_t>(buf.begin(), buf.end()));
}

Result<void> ModbusClient::write_register(int address, std::uint16_t value) {
  return impl_->run("write register " + std::to_string(address) + " = " + std::to_string(value),
                    MODBUS_FC_WRITE_SINGLE_REGISTER, address, 1,
                    [&](Transaction&) { return impl_->transport->write_register(address, value); },
                    {value});
}

Result<void> ModbusClient::write_registers(int address, std::span<const std::uint16_t> values) {
  const int n = int(values.size());
  return impl_->run(
      range("write registers", address, n), MODBUS_FC_WRITE_MULTIPLE_REGISTERS, address, n,
      [&](Transaction&) { return impl_->transport->write_registers(address, n, values.data()); },
      std::vector<std::uint16_t>(values.begin(), values.end()));
}

void ModbusClient::encode_float(float value, std::uint16_t* two) const {
  rig::modbus::encode_float(value, impl_->ep.word_order, two);
}

float ModbusClient::decode_float(const std::uint16_t* two) const {
  return rig::modbus::decode_float(two, impl_->ep.word_order);
}

void ModbusClient::set_transaction_observer(std::function<void(const Transaction&)> observer) {
  impl_->observer = std::move(observer);
}

}  // namespace rig::modbus
