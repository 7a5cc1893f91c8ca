#include "drivers/table/modbus_rate_table.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <thread>

#include "rig/base/number_text.hpp"

namespace rig::table {

namespace {

rig::modbus::ModbusEndpoint with_order(rig::modbus::ModbusEndpoint ep,
                                       rig::modbus::WordOrder order) {
  ep.word_order = order;
  if (ep.name == rig::modbus::ModbusEndpoint{}.name) ep.name = "table";
  return ep;
}

}  // namespace

std::string describe(AxisState state) {
  std::string words = name(state);
  if (words == "unknown") return "unknown state " + std::to_string(int(state));
  std::replace(words.begin(), words.end(), '_', ' ');
  return words;
}

std::string describe(FaultCode fault) {
  const std::string code = " (fault " + std::to_string(int(fault)) + ")";
  switch (fault) {
    case FaultCode::none:
      return "no fault" + code;
    case FaultCode::following_error:
      return "following error" + code;
    case FaultCode::overspeed:
      return "overspeed" + code;
    case FaultCode::travel_limit:
      return "travel limit" + code;
    case FaultCode::drive_fault:
      return "drive fault" + code;
    case FaultCode::watchdog_expired:
      return "watchdog expired" + code;
    case FaultCode::interlock_opened:
      return "interlock opened" + code;
    case FaultCode::estop:
      return "e-stop" + code;
  }
  return "unknown fault" + code;
}

std::string describe(RejectCode reject) {
  const std::string code = " (reject code " + std::to_string(int(reject)) + ")";
  switch (reject) {
    case RejectCode::accepted:
      return "accepted" + code;
    case RejectCode::bad_mode:
      return "bad mode" + code +
             ": the controller does not know this mode or axis; check the "
             "table profile";
    case RejectCode::target_outside_travel:
      return "target outside travel" + code + ": choose a target inside the axis travel";
    case RejectCode::rate_or_accel_over_limit:
      return "rate or accel over limit" + code +
             ": lower the speed or acceleration to within the table's limits";
    case RejectCode::drives_disabled:
      return "drives disabled" + code + ": enable the drives first";
    case RejectCode::not_remote:
      return "not remote" + code + ": switch the controller's front panel to remote";
    case RejectCode::faulted:
      return "faulted" + code + ": remove the fault's cause, then reset faults";
    case RejectCode::interlock_open:
      return "interlock open" + code + ": close the enclosure door";
  }
  return "unknown reject code" + code;
}

ModbusRateTable::ModbusRateTable(TableProfile profile, rig::modbus::ModbusEndpoint endpoint)
    : profile_(std::move(profile)), client_(with_order(std::move(endpoint), profile_.word_order)) {}

Error ModbusRateTable::fail(Errc code, const std::string& what, const std::string& why) const {
  return Error(code, client_.endpoint().describe() + ": " + what + ": " + why);
}

Result<void> ModbusRateTable::connect() {
  if (auto r = client_.connect(); !r) return r;
  auto s = read_status();
  if (!s) return s.error();
  if (s->profile_version != profile_.profile_version) {
    char buf[160];
    std::snprintf(buf, sizeof buf,
                  "controller reports profile version 0x%04X, profile %s expects 0x%04X; use the "
                  "table profile that matches the controller",
                  s->profile_version, profile_.name.c_str(), profile_.profile_version);
    return fail(Errc::protocol, "connect", buf);
  }
  for (const auto& a : s->axes)
    seq_[std::size_t(a.axis)] = a.ack_seq;
  heartbeat_ = s->heartbeat_echo;
  return ok();
}

void ModbusRateTable::disconnect() {
  client_.close();
}

Result<TableStatus> ModbusRateTable::read_status() {
  const int first = profile_.input_span().first, count = profile_.input_span().second;
  auto regs = client_.read_input_registers(first, count);
  if (!regs) return regs.error();
  const auto& d = profile_.discretes;
  const int dlo = std::min({d.interlock_closed, d.estop_ok, d.drives_enabled, d.fault, d.remote});
  const int dhi = std::max({d.interlock_closed, d.estop_ok, d.drives_enabled, d.fault, d.remote});
  auto bits = client_.read_discrete_inputs(dlo, dhi - dlo + 1);
  if (!bits) return bits.error();
  auto reg = [&](int address) { return (*regs)[std::size_t(address - first)]; };
  TableStatus s;
  const auto& in = profile_.input;
  for (const auto& a : profile_.axes) {
    AxisStatus st;
    st.axis = a.axis;
    const std::uint16_t pos[2] = {reg(profile_.input_address(a, in.position_deg)),
                                  reg(profile_.input_address(a, in.position_deg) + 1)};
    const std::uint16_t rate[2] = {reg(profile_.input_address(a, in.rate_dps)),
                                   reg(profile_.input_address(a, in.rate_dps) + 1)};
    st.position_deg = client_.decode_float(pos);
    st.rate_dps = client_.decode_float(rate);
    const std::uint16_t state = reg(profile_.input_address(a, in.state));
    const std::uint16_t fault = reg(profile_.input_address(a, in.fault_code));
    const std::uint16_t reject = reg(profile_.input_address(a, in.reject_code));
    st.ack_seq = reg(profile_.input_address(a, in.ack_seq));
    const std::string axis = std::string(to_string(a.axis));
    if (!std::isfinite(st.position_deg) || !std::isfinite(st.rate_dps) ||
        std::abs(st.position_deg) > 360.0 + 1e-3)
      return fail(Errc::protocol, "read status",
                  axis +
                      " axis position/rate is not a plausible number; is the word order right "
                      "(profile " +
                      profile_.name + " says " +
                      std::string(rig::modbus::to_string(profile_.word_order)) + ")?");
    if (state > 5 || fault > 7 || reject > 7)
      return fail(Errc::protocol, "read status",
                  axis + " axis reports state " + std::to_string(state) + ", fault " +
                      std::to_string(fault) + ", reject " + std::to_string(reject) +
                      " outside ICD A; does the table profile match the controller?");
    st.state = AxisState(state);
    st.fault = FaultCode(fault);
    st.reject = RejectCode(reject);
    s.axes.push_back(st);
  }
  auto bit = [&](int address) { return bool((*bits)[std::size_t(address - dlo)]); };
  s.interlock_closed = bit(d.interlock_closed);
  s.estop_ok = bit(d.estop_ok);
  s.drives_enabled = bit(d.drives_enabled);
  s.fault = bit(d.fault);
  s.remote = bit(d.remote);
  s.heartbeat_echo = reg(in.heartbeat_echo);
  s.profile_version = reg(in.profile_version);
  s.controller_time_ms =
      (std::uint32_t(reg(in.controller_time_ms)) << 16) | reg(in.controller_time_ms + 1);
  return s;
}

std::string ModbusRateTable::faults_text(const TableStatus& s) const {
  std::string text;
  for (const auto& a : s.axes)
    if (a.fault != FaultCode::none)
      text +=
          (text.empty() ? "" : ", ") + std::string(to_string(a.axis)) + ": " + describe(a.fault);
  return text;
}

Result<const AxisProfile*> ModbusRateTable::axis_or_error(Axis axis,
                                                          const std::string& what) const {
  const AxisProfile* a = profile_.find(axis);
  if (!a)
    return fail(Errc::invalid_argument, what,
                "the " + profile_.name + " table has no " + std::string(to_string(axis)) + " axis");
  return a;
}

Result<void> ModbusRateTable::enable_drives(bool on) {
  const std::string what = on ? "enable drives" : "disable drives";
  if (auto r = client_.write_coil(profile_.coils.drives_enable, on); !r)
    return r.error().context(what);
  const auto deadline = std::chrono::steady_clock::now() + profile_.command_ack_timeout;
  for (;;) {
    auto s = read_status();
    if (!s) return s.error().context(what);
    if (s->drives_enabled == on) return ok();
    if (std::chrono::steady_clock::now() >= deadline) {
      if (!s->estop_ok)
        return fail(Errc::device_fault, what,
                    "the e-stop circuit is open (estop_ok = 0): release the e-stop, reset "
                    "faults, then enable the drives");
      if (!s->remote)
        return fail(Errc::rejected, what,
                    "the controller is in local mode (remote = 0): switch its front panel to "
                    "remote");
      return fail(Errc::timeout, what,
                  "drives_enabled did not follow within " +
                      std::to_string(profile_.command_ack_timeout.count()) + " ms");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
}

Result<void> ModbusRateTable::command(const AxisProfile& a, std::uint16_t mode, double target,
                                      double rate, double accel, const std::string& what) {
  const auto& h = profile_.holding;
  const int lo = std::min({h.mode, h.target_deg, h.rate_dps, h.accel_dps2, h.seq});
  const int hi = std::max({h.mode, h.target_deg + 1, h.rate_dps + 1, h.accel_dps2 + 1, h.seq});
  std::vector<std::uint16_t> block(std::size_t(hi - lo + 1), 0);
  auto at = [&](int offset) { return &block[std::size_t(offset - lo)]; };
  std::uint16_t& seq = seq_[std::size_t(a.axis)];
  const std::uint16_t next = std::uint16_t(seq + 1);
  *at(h.mode) = mode;
  client_.encode_float(float(target), at(h.target_deg));
  client_.encode_float(float(rate), at(h.rate_dps));
  client_.encode_float(float(accel), at(h.accel_dps2));
  *at(h.seq) = next;
  if (auto r = client_.write_registers(profile_.holding_address(a, lo), block); !r)
    return r.error().context(what);
  seq = next;

  const auto& in = profile_.input;
  const int ack_lo = std::min(in.ack_seq, in.reject_code);
  const int ack_n = std::abs(in.ack_seq - in.reject_code) + 1;
  const auto deadline = std::chrono::steady_clock::now() + profile_.command_ack_timeout;
  for (;;) {
    auto regs = client_.read_input_registers(profile_.input_address(a, ack_lo), ack_n);
    if (!regs) return regs.error().context(what);
    const std::uint16_t ack = (*regs)[std::size_t(in.ack_seq - ack_lo)];
    const std::uint16_t reject = (*regs)[std::size_t(in.reject_code - ack_lo)];
    if (ack == next) {
      if (reject == 0) return ok();
      std::string why = describe(RejectCode(reject));
      if (RejectCode(reject) == RejectCode::faulted) {
        if (auto s = read_status(); s && !faults_text(*s).empty())
          why += " (latched: " + faults_text(*s) + ")";
      }
      return fail(Errc::rejected, what, why);
    }
    if (std::chrono::steady_clock::now() >= deadline)
      return fail(Errc::timeout, what,
                  "the controller did not acknowledge command seq " + std::to_string(next) +
                      " within " + std::to_string(profile_.command_ack_timeout.count()) +
                      " ms (ack_seq is " + std::to_string(ack) +
                      "); check that the profile matches the controller");
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
}

Result<void> ModbusRateTable::move_to(Axis axis, double target_deg, MoveProfile mp) {
  const std::string what = "move " + std::string(to_string(axis)) + " to " +
                           rig::number_text::fixed(target_deg, 3) + " deg at " +
                           rig::number_text::fixed(mp.speed_dps, 3) + " deg/s";
  auto a = axis_or_error(axis, what);
  if (!a) return a.error();
  const AxisProfile& ap = **a;
  const std::string name = std::string(to_string(axis));
  if (!std::isfinite(target_deg))
    return fail(Errc::invalid_argument, what, "the target is not a number");
  double target = target_deg;
  if (ap.unlimited) {
    target = std::fmod(target, 360.0);
    if (target <= -180) target += 360;
    if (target > 180) target -= 360;
  } else if (target < ap.min_deg || target > ap.max_deg) {
    return fail(Errc::out_of_range, what,
                "target " + rig::number_text::fixed(target_deg, 3) + " deg is outside the " + name +
                    " axis travel " + rig::number_text::fixed(ap.min_deg, 3) + ".." +
                    rig::number_text::fixed(ap.max_deg, 3) + " deg");
  }
  if (!(mp.speed_dps > 0 && mp.speed_dps <= ap.max_rate_dps))
    return fail(Errc::out_of_range, what,
                "speed must be above 0 and at most " + rig::number_text::fixed(ap.max_rate_dps, 3) +
                    " deg/s on the " + name + " axis");
  if (!(mp.accel_dps2 > 0 && mp.accel_dps2 <= ap.max_accel_dps2))
    return fail(Errc::out_of_range, what,
                "acceleration must be above 0 and at most " +
                    rig::number_text::fixed(ap.max_accel_dps2, 3) + " deg/s^2 on the " + name +
                    " axis");
  return command(ap, 1, target, mp.speed_dps, mp.accel_dps2, what);
}

Result<void> ModbusRateTable::set_rate(Axis axis, double rate_dps, double accel_dps2) {
  const std::string what = "rate " + std::string(to_string(axis)) + " at " +
                           rig::number_text::fixed(rate_dps, 3) + " deg/s";
  auto a = axis_or_error(axis, what);
  if (!a) return a.error();
  const AxisProfile& ap = **a;
  const std::string name = std::string(to_string(axis));
  if (!std::isfinite(rate_dps) || std::abs(rate_dps) > ap.max_rate_dps)
    return fail(Errc::out_of_range, what,
                "rate must be within +-" + rig::number_text::fixed(ap.max_rate_dps, 3) +
                    " deg/s on the " + name + " axis");
  if (!(accel_dps2 > 0 && accel_dps2 <= ap.max_accel_dps2))
    return fail(Errc::out_of_range, what,
                "acceleration must be above 0 and at most " +
                    rig::number_text::fixed(ap.max_accel_dps2, 3) + " deg/s^2 on the " + name +
                    " axis");
  return command(ap, 2, 0, rate_dps, accel_dps2, what);
}

Result<void> ModbusRateTable::hold(Axis axis) {
  const std::string what = "hold " + std::string(to_string(axis));
  auto a = axis_or_error(axis, what);
  if (!a) return a.error();
  return command(**a, 0, 0, 0, (*a)->max_accel_dps2, what);
}

Result<void> ModbusRateTable::stop() {
  if (auto r = client_.write_coil(profile_.coils.stop, true); !r)
    return r.error().context("stop the table");
  return ok();
}

Result<void> ModbusRateTable::reset_faults() {
  const std::string what = "reset faults";
  if (auto r = client_.write_coil(profile_.coils.fault_reset, true); !r)
    return r.error().context(what);
  auto s = read_status();
  if (!s) return s.error().context(what);
  const std::string latched = faults_text(*s);
  if (latched.empty()) return ok();
  std::string why = "faults still latched: " + latched;
  if (!s->remote)
    why += "; the controller is in local mode and ignores a remote reset: switch it to remote";
  else if (!s->estop_ok)
    why += "; the e-stop is still pressed: release it first";
  else if (!s->interlock_closed)
    why += "; the enclosure door is open: close it first";
  else
    why += "; the cause is still present";
  return fail(Errc::device_fault, what, why);
}

Result<void> ModbusRateTable::heartbeat() {
  const std::uint16_t next = std::uint16_t(heartbeat_ + 1);
  if (auto r = client_.write_register(profile_.holding.heartbeat, next); !r)
    return r.error().context("heartbeat");
  heartbeat_ = next;
  return ok();
}

Result<void> ModbusRateTable::set_watchdog(std::chrono::milliseconds period) {
  if (period.count() < 0 || period.count() > 65535)
    return fail(Errc::out_of_range, "set watchdog",
                "period " + std::to_string(period.count()) + " ms is outside 0..65535 ms");
  if (auto r = client_.write_register(profile_.holding.watchdog_ms, std::uint16_t(period.count()));
      !r)
    return r.error().context("set watchdog to " + std::to_string(period.count()) + " ms");
  return ok();
}

}  // namespace rig::table
