// Fuzz target: the Modbus response decoding of the rate table: float word orders
// (drivers/modbus/modbus_client.hpp), the register block -> TableStatus decode of
// ModbusRateTable::read_status (drivers/table/modbus_rate_table.hpp) and the table profile
// parser (drivers/table/table_profile.hpp).
//
// read_status is reached the way the daemon reaches it: a ModbusRateTable talks Modbus TCP to a
// small libmodbus server on 127.0.0.1 (ephemeral port, its own thread) whose input registers and
// discrete inputs hold the fuzz input.
//
// Input: byte 0 picks the mode.
//   even: status. Byte 1 picks the shipped profile (generic-3axis, -2axis, -3axis-cdab) and a
//         word order; then 52 input registers (u16, little-endian in the input) and one byte of
//         discrete inputs; then 8 bytes for the float checks.
//   odd:  profile. The rest is a profile's YAML text; a profile that loads is used for one
//         read_status against the same server.
// Invariants:
//   - decode_float is the byte permutation docs/icd.md §A names, and encode_float its exact
//   inverse;
//   - read_status either returns the status the registers say (positions and rates decoded in
//     the profile's word order, states in range, bits and globals as served), or, exactly when
//     a value is implausible (not finite, |position| > 360, state/fault/reject outside docs/icd.md
//     §A), an Errc::protocol error; never a crash;
//   - TableProfile::parse returns a profile or an error with a message, never throws; a loaded
//     profile has 2 or 3 axes and an input span of 1..125 registers; read_status with it never
//     crashes and, when it succeeds, reports one status per profile axis.
#include <arpa/inet.h>
#include <modbus.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <exception>
#include <fstream>
#include <sstream>
#include <thread>

#include "drivers/modbus/modbus_client.hpp"
#include "drivers/table/modbus_rate_table.hpp"
#include "drivers/table/table_profile.hpp"
#include "tests/fuzz/fuzz_check.hpp"

#ifndef RIG_SOURCE_DIR
#error "RIG_SOURCE_DIR must name the source tree (for config/tables)"
#endif

namespace mb = rig::modbus;
namespace tb = rig::table;

namespace {

/// A Modbus TCP server serving `map` to one client at a time, forever (leaked at exit).
struct RegisterServer {
  modbus_t* ctx = nullptr;
  modbus_mapping_t* map = nullptr;
  int listener = -1;
  int port = 0;

  RegisterServer() {
    map = modbus_mapping_new(0, 65536, 0, 65536);
    FUZZ_CHECK(map != nullptr);
    ctx = modbus_new_tcp("127.0.0.1", 0);
    FUZZ_CHECK(ctx != nullptr);
    listener = modbus_tcp_listen(ctx, 4);
    FUZZ_CHECK(listener >= 0, std::string("listen: ") + modbus_strerror(errno));
    sockaddr_in addr{};
    socklen_t len = sizeof addr;
    FUZZ_CHECK(::getsockname(listener, reinterpret_cast<sockaddr*>(&addr), &len) == 0);
    port = ntohs(addr.sin_port);
    std::thread([this] { serve(); }).detach();
  }

  void serve() {
    std::uint8_t query[MODBUS_TCP_MAX_ADU_LENGTH];
    for (;;) {
      int fd = modbus_tcp_accept(ctx, &listener);
      if (fd < 0) continue;
      for (;;) {
        const int n = modbus_receive(ctx, query);
        if (n < 0) break;
        if (n > 0) modbus_reply(ctx, query, n, map);
      }
      ::close(fd);
    }
  }
};

RegisterServer& server() {
  static auto* s = new RegisterServer;
  return *s;
}

mb::ModbusEndpoint endpoint() {
  mb::ModbusEndpoint ep;
  ep.name = "fuzz table";
  ep.link = mb::TcpLink{"127.0.0.1", server().port};
  ep.response_timeout = std::chrono::milliseconds(1000);
  ep.attempts = 1;
  ep.backoff_initial = std::chrono::milliseconds(1);
  ep.backoff_max = std::chrono::milliseconds(1);
  return ep;
}

const tb::TableProfile& shipped(int which) {
  static const std::vector<tb::TableProfile> profiles = [] {
    std::vector<tb::TableProfile> out;
    for (const char* name :
         {"generic-3axis.yaml", "generic-2axis.yaml", "generic-3axis-cdab.yaml"}) {
      auto p = tb::TableProfile::load(std::string(RIG_SOURCE_DIR) + "/config/tables/" + name);
      FUZZ_CHECK(p.ok(), p ? std::string() : p.error().message());
      out.push_back(*p);
    }
    return out;
  }();
  return profiles[std::size_t(which) % profiles.size()];
}

/// The float docs/icd.md §A means: bytes A B C D (most significant first) laid out per the word
/// order.
float expected_float(std::uint16_t r0, std::uint16_t r1, mb::WordOrder order) {
  const std::uint8_t b[4] = {std::uint8_t(r0 >> 8), std::uint8_t(r0), std::uint8_t(r1 >> 8),
                             std::uint8_t(r1)};
  std::uint8_t a = 0, bb = 0, c = 0, d = 0;
  switch (order) {
    case mb::WordOrder::abcd:
      a = b[0], bb = b[1], c = b[2], d = b[3];
      break;
    case mb::WordOrder::cdab:
      c = b[0], d = b[1], a = b[2], bb = b[3];
      break;
    case mb::WordOrder::badc:
      bb = b[0], a = b[1], d = b[2], c = b[3];
      break;
    case mb::WordOrder::dcba:
      d = b[0], c = b[1], bb = b[2], a = b[3];
      break;
  }
  const std::uint32_t bits =
      std::uint32_t(a) << 24 | std::uint32_t(bb) << 16 | std::uint32_t(c) << 8 | d;
  float v;
  std::memcpy(&v, &bits, sizeof v);
  return v;
}

bool same_bits(float x, float y) {
  return std::memcmp(&x, &y, sizeof x) == 0;
}

void check_floats(rig::fuzz::Input& in) {
  const std::uint16_t r[2] = {in.u16(), in.u16()};
  for (auto order :
       {mb::WordOrder::abcd, mb::WordOrder::cdab, mb::WordOrder::badc, mb::WordOrder::dcba}) {
    const float v = mb::decode_float(r, order);
    FUZZ_CHECK(same_bits(v, expected_float(r[0], r[1], order)), std::string(mb::to_string(order)));
    std::uint16_t back[2];
    mb::encode_float(v, order, back);
    FUZZ_CHECK(back[0] == r[0] && back[1] == r[1], std::string(mb::to_string(order)));
    auto parsed = mb::parse_word_order(mb::to_string(order));
    FUZZ_CHECK(parsed.ok() && *parsed == order);
  }
  auto any = mb::parse_word_order(in.take(4));
  if (!any) FUZZ_CHECK(any.error() == rig::Errc::invalid_argument);
}

void check_status(rig::fuzz::Input& in) {
  const std::uint8_t choice = in.byte();
  tb::TableProfile profile = shipped(choice & 3);
  if (choice & 0x10) profile.word_order = static_cast<mb::WordOrder>((choice >> 2) & 3);
  auto& map = *server().map;
  std::uint16_t regs[52];
  for (auto& r : regs)
    r = in.u16();
  const std::uint8_t bits = in.byte();
  std::memcpy(map.tab_input_registers, regs, sizeof regs);
  for (int i = 0; i < 8; ++i)
    map.tab_input_bits[i] = (bits >> i) & 1;

  auto reg = [&](const tb::AxisProfile& a, int offset) {
    return regs[profile.input_address(a, offset)];
  };
  auto reg_float = [&](const tb::AxisProfile& a, int offset) {
    const int at = profile.input_address(a, offset);
    return expected_float(regs[at], regs[at + 1], profile.word_order);
  };
  // What the registers say, by docs/icd.md §A.
  bool plausible = true;
  for (const auto& a : profile.axes) {
    const float pos = reg_float(a, profile.input.position_deg);
    const float rate = reg_float(a, profile.input.rate_dps);
    if (!std::isfinite(pos) || !std::isfinite(rate) || std::abs(pos) > 360.0 + 1e-3)
      plausible = false;
    if (reg(a, profile.input.state) > 5 || reg(a, profile.input.fault_code) > 7 ||
        reg(a, profile.input.reject_code) > 7)
      plausible = false;
  }

  tb::ModbusRateTable table(profile, endpoint());
  auto status = table.read_status();
  if (!status) {
    FUZZ_CHECK(!plausible, "plausible registers refused: " + status.error().message());
    FUZZ_CHECK(status.error().code() == rig::Errc::protocol, status.error().message());
    return;
  }
  FUZZ_CHECK(plausible, "implausible registers accepted");
  FUZZ_CHECK(status->axes.size() == profile.axes.size());
  for (std::size_t k = 0; k < profile.axes.size(); ++k) {
    const auto& a = profile.axes[k];
    const auto& s = status->axes[k];
    const auto& in_map = profile.input;
    FUZZ_CHECK(s.axis == a.axis);
    FUZZ_CHECK(same_bits(float(s.position_deg), reg_float(a, in_map.position_deg)));
    FUZZ_CHECK(same_bits(float(s.rate_dps), reg_float(a, in_map.rate_dps)));
    FUZZ_CHECK(int(s.state) == reg(a, in_map.state) && int(s.fault) == reg(a, in_map.fault_code) &&
               s.ack_seq == reg(a, in_map.ack_seq) && int(s.reject) == reg(a, in_map.reject_code));
  }
  FUZZ_CHECK(status->interlock_closed == bool(bits & 1) && status->estop_ok == bool(bits & 2) &&
             status->drives_enabled == bool(bits & 4) && status->fault == bool(bits & 8) &&
             status->remote == bool(bits & 16));
  const auto& g = profile.input;
  FUZZ_CHECK(status->heartbeat_echo == regs[g.heartbeat_echo] &&
             status->profile_version == regs[g.profile_version]);
  FUZZ_CHECK(status->controller_time_ms ==
             (std::uint32_t(regs[g.controller_time_ms]) << 16 | regs[g.controller_time_ms + 1]));
}

void check_profile(std::string_view text) {
  rig::Result<tb::TableProfile> profile = rig::Error(rig::Errc::failed, "not parsed");
  try {
    profile = tb::TableProfile::parse(std::string(text), "fuzz.yaml");
  } catch (const std::exception& e) {
    FUZZ_CHECK(false, std::string("exception escaped: ") + e.what());
  }
  if (!profile) {
    FUZZ_CHECK(!profile.error().message().empty());
    return;
  }
  FUZZ_CHECK(profile->axis_count() == 2 || profile->axis_count() == 3,
             std::to_string(profile->axis_count()) + " axes");
  const auto [first, count] = profile->input_span();
  FUZZ_CHECK(count >= 1 && count <= 125, std::to_string(first) + " +" + std::to_string(count));
  tb::ModbusRateTable table(*profile, endpoint());
  auto status = table.read_status();
  if (status) FUZZ_CHECK(int(status->axes.size()) == profile->axis_count());
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  rig::fuzz::Input in(data, size);
  const std::uint8_t mode = in.byte();
  if (mode & 1) {
    check_profile(in.rest());
  } else {
    check_status(in);
    check_floats(in);
  }
  return 0;
}
