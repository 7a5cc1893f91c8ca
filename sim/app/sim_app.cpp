#include "sim/app/sim_app.hpp"

#include <linux/can.h>
#include <net/if.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <boost/asio/local/stream_protocol.hpp>
#include <boost/asio/read_until.hpp>
#include <boost/asio/streambuf.hpp>
#include <boost/asio/write.hpp>
#include <deque>
#include <list>

#include "drivers/can/socketcan_bus.hpp"
#include "rig/base/json_input.hpp"
#include "rig/base/shown_text.hpp"
#include "sim/app/hands.hpp"
#include "sim/can/socketcand_server.hpp"
#include "sim/can/virtual_bus.hpp"
#include "sim/ins/sim_ins.hpp"
#include "sim/table/modbus_sim_server.hpp"

namespace rig::sim {

namespace asio = boost::asio;
using json = nlohmann::json;
using local = asio::local::stream_protocol;
using boost::system::error_code;

namespace {

// A refused control request: the message the client reads in "error".
Error bad_request(std::string message) {
  return Error(Errc::invalid_argument, std::move(message));
}

const json kDone = json::object();

json vec3(const Eigen::Vector3d& v) {
  return json::array({v.x(), v.y(), v.z()});
}

// A triad's errors (rig/math/imu_model.hpp) in the units of the sim's configuration.
json triad(const rig::math::TriadErrors& t, double bias_unit, const char* bias_key) {
  json terms = json::array();
  for (const auto& [i, j] : rig::math::kMisalignmentTerms)
    terms.push_back(t.misalignment(i, j) * 1e6);
  return {{bias_key, vec3(t.bias / bias_unit)},
          {"scale_factor_ppm", vec3(t.scale_factor * 1e6)},
          {"scale_asymmetry_ppm", vec3(t.scale_asymmetry * 1e6)},
          {"misalignment_urad", terms}};
}

Result<int> parse_axis(const json& v) {
  if (v.is_number_integer()) {
    const int k = v.get<int>();
    if (k >= 0 && k <= 2) return k;
  } else if (v.is_string()) {
    const auto s = v.get<std::string>();
    if (s == "inner") return 0;
    if (s == "middle") return 1;
    if (s == "outer") return 2;
  }
  return bad_request("'axis' must be 0, 1, 2 or \"inner\", \"middle\", \"outer\", got " + v.dump());
}

// A request's argument through the guarded reader (rig/base/json_input.hpp).
template <class T>
Result<T> arg(const json& req, const char* key) {
  const rig::json_input::Fields f(req, "request", rig::json_input::Naming::parameter);
  auto value = [&] {
    if constexpr (std::is_same_v<T, bool>)
      return f.boolean(key);
    else if constexpr (std::is_same_v<T, std::string>)
      return f.string(key);
    else if constexpr (std::is_integral_v<T>)
      return f.integer(key, static_cast<std::int64_t>(std::numeric_limits<T>::min()),
                       static_cast<std::int64_t>(std::numeric_limits<T>::max()));
    else
      return f.number(key);
  }();
  if (!value) return bad_request(value.error().message());
  return static_cast<T>(*value);
}

template <class T>
Result<T> arg_or(const json& req, const char* key, T fallback) {
  if (!req.contains(key)) return fallback;
  return arg<T>(req, key);
}

// An angle argument in degrees, finite and within +-720 (a turn and more, by hand).
Result<double> angle_or(const json& req, const char* key, double fallback) {
  RIG_ASSIGN(const double v, arg_or<double>(req, key, fallback));
  if (!(std::abs(v) <= 720))
    return bad_request("'" + std::string(key) + "' must be an angle in degrees, -720..720");
  return v;
}

// A 1-sigma in degrees (a re-seat error), 0..1.
Result<double> sigma_or(const json& req, const char* key) {
  RIG_ASSIGN(const double v, arg_or<double>(req, key, 0.0));
  if (!(v >= 0 && v <= 1)) return bad_request("'" + std::string(key) + "' must be 0..1 deg");
  return v;
}

// A delay in milliseconds, 0..60000.
Result<std::chrono::milliseconds> delay_ms(const json& req) {
  RIG_ASSIGN(const auto ms, arg<int>(req, "ms"));
  if (ms < 0 || ms > 60000) return bad_request("'ms' must be 0..60000");
  return std::chrono::milliseconds(ms);
}

// A roll, pitch and heading in degrees, each defaulting to 0.
Result<rig::math::Euler> euler_or_zero(const json& req) {
  RIG_ASSIGN(const double roll, angle_or(req, "roll", 0));
  RIG_ASSIGN(const double pitch, angle_or(req, "pitch", 0));
  RIG_ASSIGN(const double heading, angle_or(req, "heading", 0));
  return rig::math::Euler{roll, pitch, heading};
}

Result<FaultScope> scope_of(const json& req) {
  FaultScope s;
  if (req.contains("port")) {
    RIG_ASSIGN(s.port, arg<std::string>(req, "port"));
  }
  RIG_ASSIGN(s.id_min, arg_or<std::uint32_t>(req, "id_min", 0));
  RIG_ASSIGN(s.id_max, arg_or<std::uint32_t>(req, "id_max", 0x1FFFFFFF));
  if (s.id_min > s.id_max) return bad_request("id_min is above id_max");
  return s;
}

Result<double> probability(const json& req) {
  RIG_ASSIGN(const double p, arg<double>(req, "probability"));
  if (!(p >= 0 && p <= 1)) return bad_request("'probability' must be in [0, 1]");
  return p;
}

// A fault switched by "on" (true by default; false clears it): `set(on)`, then the empty reply.
template <class Set>
Result<json> switched(const json& req, Set set) {
  RIG_ASSIGN(const bool on, arg_or<bool>(req, "on", true));
  set(on);
  return kDone;
}

}  // namespace

// ---- the control socket: JSON lines, one reply line per request line ----
class ControlConnection : public std::enable_shared_from_this<ControlConnection> {
 public:
  ControlConnection(local::socket socket, SimApp& app) : socket_(std::move(socket)), app_(app) {}
  void start() { read(); }
  void stop() {
    stopped_ = true;
    error_code ignored;
    socket_.close(ignored);
  }
  bool stopped() const { return stopped_; }

 private:
  void read() {
    auto self = shared_from_this();
    asio::async_read_until(socket_, buffer_, '\n', [self](const error_code& ec, std::size_t n) {
      if (self->stopped_) return;
      if (ec == asio::error::not_found) {
        self->reply({{"id", nullptr},
                     {"ok", false},
                     {"error", "request line longer than 65536 bytes; closing"}});
        self->close_after_write_ = true;
        return;
      }
      if (ec) return self->stop();
      std::string line(asio::buffers_begin(self->buffer_.data()),
                       asio::buffers_begin(self->buffer_.data()) + static_cast<long>(n));
      self->buffer_.consume(n);
      while (!line.empty() && (line.back() == '\n' || line.back() == '\r'))
        line.pop_back();
      if (!line.empty()) {
        auto request = rig::json_input::parse(line, "request");
        if (!request || !request->is_object())
          self->reply(
              {{"id", nullptr},
               {"ok", false},
               {"error", (request ? std::string("not a JSON object") : request.error().message()) +
                             "; send one object per line, e.g. "
                             "{\"id\":1,\"cmd\":\"state\"}"}});
        else
          self->reply(self->app_.handle(*request));
      }
      self->read();
    });
  }
  void reply(const json& j) {
    queue_.push_back(rig::json_input::dump(j) + "\n");
    if (queue_.size() == 1) write();
  }
  void write() {
    auto self = shared_from_this();
    asio::async_write(socket_, asio::buffer(queue_.front()),
                      [self](const error_code& ec, std::size_t) {
                        if (self->stopped_) return;
                        if (ec) return self->stop();
                        self->queue_.pop_front();
                        if (!self->queue_.empty()) return self->write();
                        if (self->close_after_write_) self->stop();
                      });
  }

  local::socket socket_;
  SimApp& app_;
  asio::streambuf buffer_{65536};
  std::deque<std::string> queue_;
  bool stopped_ = false;
  bool close_after_write_ = false;
};

struct SimApp::Impl {
  Impl(asio::io_context& io_, SimApp& app_, SimAppConfig cfg, SimAppOptions opts)
      : io(io_),
        app(app_),
        config(std::move(cfg)),
        options(std::move(opts)),
        table(config.table),
        hands(table, SteadyClock::instance(), static_cast<unsigned>(config.seed) ^ 0x68616e64u),
        relay(config.relay),
        acceptor(io_) {}

  asio::io_context& io;
  SimApp& app;
  SimAppConfig config;
  SimAppOptions options;
  SimTable table;
  Hands hands;  ///< the operator's: the housing's motion the INS sees (the table's, or a fixture's)
  SimRelay relay;
  std::unique_ptr<ModbusSimServer> modbus;
  std::unique_ptr<VirtualBus> hub;
  std::unique_ptr<SocketcandServer> socketcand;
  std::unique_ptr<can::CanBus> ins_port;
  std::unique_ptr<SimulatedIns> ins;
  local::acceptor acceptor;
  std::list<std::weak_ptr<ControlConnection>> connections;
  std::filesystem::path control_path;
  bool started = false;
  bool stopped = false;

  Result<VirtualBus*> need_hub() {
    if (!hub)
      return bad_request(
          "CAN faults need can.transport socketcand (the INS is on a kernel "
          "interface; use tc/netem there)");
    return hub.get();
  }

  // A Modbus link fault's "unit": N (the fault applies to that unit only), or none given.
  static Result<std::optional<int>> fault_unit(const json& req) {
    if (!req.contains("unit")) return std::optional<int>();
    RIG_ASSIGN(const int unit, arg<int>(req, "unit"));
    return std::optional<int>(unit);
  }
  void set_fault_unit(std::optional<int> unit) {
    if (unit) modbus->set_fault_unit(*unit);
  }

  void accept() {
    acceptor.async_accept([this](const error_code& ec, local::socket socket) {
      if (ec || stopped) return;
      connections.remove_if([](const auto& w) {
        auto s = w.lock();
        return !s || s->stopped();
      });
      auto s = std::make_shared<ControlConnection>(std::move(socket), app);
      connections.push_back(s);
      s->start();
      accept();
    });
  }

  json can_stats() {
    json j;
    if (!hub) return {{"transport", "socketcan"}, {"interface", config.can.interface}};
    const auto c = hub->counters();
    j = {{"frames", c.frames},   {"deliveries", c.deliveries}, {"dropped", c.dropped},
         {"delayed", c.delayed}, {"corrupted", c.corrupted},   {"ports", hub->port_labels()}};
    const auto f = hub->faults();
    j["faults"] = {{"drop_probability", f.drop_probability},
                   {"drop_remaining", f.drop_remaining},
                   {"delay_ms", f.delay.count()},
                   {"corrupt_probability", f.corrupt_probability}};
    if (socketcand) {
      const auto s = socketcand->stats();
      j["server"] = {{"connections", s.connections},
                     {"clients", s.clients},
                     {"frames_to_clients", s.frames_to_clients},
                     {"frames_from_clients", s.frames_from_clients},
                     {"dropped_frames", s.dropped_frames},
                     {"protocol_errors", s.protocol_errors}};
    }
    return j;
  }

  // The sensors: their true errors this power-on, the calibration the INS applies, what is left.
  static json imu_truth(const SimInsTruth& t) {
    constexpr double dph = 3.14159265358979323846 / 180 / 3600;
    constexpr double ug = 9.80665e-6;
    json gyro = triad(t.gyro, dph, "bias_dph");
    json g_sens = json::array();
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j)
        g_sens.push_back(t.gyro_g_sensitivity(i, j) * 9.80665 / dph);
    gyro["g_sensitivity_dph_per_g"] = g_sens;
    gyro["arw_deg_rthr"] = t.gyro_arw_deg_rthr;
    json accel = triad(t.accel, ug, "bias_ug");
    accel["vrw_ug_rthz"] = t.accel_vrw_ug_rthz;
    json applied = {{"gyro", triad(t.gyro_applied, dph, "bias_dph")},
                    {"accel", triad(t.accel_applied, ug, "bias_ug")}};
    applied["gyro"]["enabled"] = t.gyro_calibration_applied;
    applied["accel"]["enabled"] = t.accel_calibration_applied;
    return {{"gyro", gyro},
            {"accel", accel},
            {"calibration_applied", applied},
            {"accel_residual_ug", vec3(t.accel_residual_ug)},
            {"gyro_residual_dph", vec3(t.gyro_residual_dph)},
            {"stored_block_valid",
             {{"misalignment", t.stored_block_valid[0]},
              {"gyro", t.stored_block_valid[1]},
              {"accel", t.stored_block_valid[2]}}},
            {"gravity_mps2", t.gravity_mps2},
            {"latitude_deg", t.latitude_deg},
            {"raw_period_ms", t.raw_period_ms},
            {"raw_samples", t.raw_samples}};
  }

  json truth() {
    const auto t = ins->truth();
    const auto& g = table.geometry();
    return {{"ins",
             {{"misalignment_deg", vec3(t.misalignment_deg)},
              {"accel_bias_ug", vec3(t.accel_bias_ug)},
              {"gyro_bias_dph", vec3(t.gyro_bias_dph)},
              {"power_on_count", t.power_on_count},
              {"powered", t.powered},
              {"booted", t.booted},
              {"aligned", t.aligned},
              {"nmt_state", t.nmt_state},
              {"attitude_error_deg", vec3(t.attitude_error_deg)},
              {"heading_error_at_alignment_deg", t.heading_error_at_alignment_deg},
              {"stored_set_valid", t.stored_set_valid},
              {"imu", imu_truth(t)}}},
            {"table",
             {{"axes", g.axes},
              {"base_azimuth_deg", g.base_azimuth_deg},
              {"base_tilt_roll_deg", g.base_tilt_roll_deg},
              {"base_tilt_pitch_deg", g.base_tilt_pitch_deg},
              {"encoder_offset_deg",
               {{"inner", g.encoder_offset_deg.inner_deg},
                {"middle", g.encoder_offset_deg.middle_deg},
                {"outer", g.encoder_offset_deg.outer_deg}}},
              {"inner_middle_nonorthogonality_deg", g.inner_middle_nonorthogonality_deg},
              {"middle_outer_nonorthogonality_deg", g.middle_outer_nonorthogonality_deg},
              {"fixture_error_deg",
               {{"roll", g.fixture_error.roll_deg},
                {"pitch", g.fixture_error.pitch_deg},
                {"heading", g.fixture_error.heading_deg}}}}},
            {"hands", hands.state()},
            {"seed", config.seed}};
  }

  json state() {
    const auto s = table.snapshot();
    json axes = json::array();
    const char* names[] = {"inner", "middle", "outer"};
    for (int k = 0; k < 3; ++k) {
      const auto& a = s.axes[k];
      if (!a.present) continue;
      axes.push_back({{"axis", names[k]},
                      {"position_deg", a.position_deg},
                      {"rate_dps", a.rate_dps},
                      {"state", table::name(a.state)},
                      {"state_code", static_cast<int>(a.state)},
                      {"fault", static_cast<int>(a.fault)},
                      {"ack_seq", a.ack_seq},
                      {"reject", static_cast<int>(a.reject)}});
    }
    json stop_ago = nullptr;
    if (s.stop_began)
      stop_ago =
          std::chrono::duration<double>(SteadyClock::instance().now() - *s.stop_began).count();
    const auto f = ins->faults();
    return {{"table",
             {{"axes", axes},
              {"moving", table.housing_moving()},
              {"all_stopped", s.all_stopped},
              {"stop_reason", s.stop_reason},
              {"stop_ago_s", stop_ago},
              {"interlock_closed", s.interlock_closed},
              {"estop_ok", s.estop_ok},
              {"drives_enabled", s.drives_enabled},
              {"remote", s.remote},
              {"fault", s.fault},
              {"watchdog_ms", s.watchdog_ms}}},
            {"relay",
             {{"coil", relay.coil()},
              {"power_good", relay.power_good()},
              {"load_current_ma", relay.load_current_ma()}}},
            {"ins_faults",
             {{"stream_stopped", f.stream_stopped},
              {"fail_next_store", f.fail_next_store},
              {"reboot_at_next_upload", f.reboot_at_next_upload},
              {"frozen", f.frozen},
              {"wrong_sdo_index", f.wrong_sdo_index},
              {"sensor_fault", f.sensor_fault}}},
            {"modbus",
             {{"requests", modbus->requests_received()}, {"clients", modbus->clients_connected()}}},
            {"can", can_stats()}};
  }

  // The control request `request` (its "cmd" a string) through the command table below.
  Result<json> run(const json& request);
};

namespace {

using Impl = SimApp::Impl;

// One control command: its name and its handler, registered in one table as rigd registers its
// API methods (rig/api/method_spec.hpp). sim/ may not include rig/api (README, layers), and
// the control protocol is JSON lines with its own replies, not JSON-RPC: so a table of its own,
// in the same shape. A handler's error is the reply's "error".
struct Command {
  std::string_view name;
  Result<json> (*run)(Impl& sim, const json& request);
};

Result<json> can_drop(Impl& sim, const json& req) {
  RIG_ASSIGN(auto* hub, sim.need_hub());
  RIG_ASSIGN(const auto scope, scope_of(req));
  if (req.contains("next")) {
    RIG_ASSIGN(const auto next, arg<std::uint64_t>(req, "next"));
    hub->drop_next(next, scope);
  } else if (req.contains("probability")) {
    RIG_ASSIGN(const double p, probability(req));
    hub->drop_probability(p, scope);
  } else {
    return bad_request("can.drop needs 'probability' (0..1) or 'next' (a frame count)");
  }
  return kDone;
}

Result<json> can_delay(Impl& sim, const json& req) {
  RIG_ASSIGN(const auto delay, delay_ms(req));
  RIG_ASSIGN(auto* hub, sim.need_hub());
  RIG_ASSIGN(const auto scope, scope_of(req));
  hub->delay(delay, scope);
  return kDone;
}

Result<json> can_corrupt(Impl& sim, const json& req) {
  RIG_ASSIGN(auto* hub, sim.need_hub());
  RIG_ASSIGN(const double p, probability(req));
  RIG_ASSIGN(const auto scope, scope_of(req));
  hub->corrupt(p, scope);
  return kDone;
}

Result<json> can_clear(Impl& sim, const json& req) {
  RIG_ASSIGN(auto* hub, sim.need_hub());
  RIG_ASSIGN(const auto what, arg_or<std::string>(req, "fault", "all"));
  if (what == "all")
    hub->clear_faults();
  else if (what == "drop")
    hub->clear_drop();
  else if (what == "delay")
    hub->clear_delay();
  else if (what == "corrupt")
    hub->clear_corrupt();
  else
    return bad_request("'fault' must be drop, delay, corrupt or all");
  return kDone;
}

Result<json> ins_corrupt_stored_set(Impl& sim, const json& req) {
  RIG_ASSIGN(const auto block, arg_or<std::string>(req, "block", "misalignment"));
  if (!sim.ins->corrupt_stored_set(block))
    return bad_request("'block' must be \"misalignment\", \"gyro\" or \"accel\", got \"" + block +
                       "\"");
  return kDone;
}

// An INS fault switched by "on": {"cmd": "ins.freeze", "on": true}.
template <void (SimulatedIns::*set)(bool)>
Result<json> ins_switch(Impl& sim, const json& req) {
  return switched(req, [&](bool on) { (sim.ins.get()->*set)(on); });
}

// A Modbus link fault switched by "on", for all units or "unit".
template <void (ModbusSimServer::*set)(bool)>
Result<json> modbus_switch(Impl& sim, const json& req) {
  RIG_ASSIGN(const bool on, arg_or<bool>(req, "on", true));
  RIG_ASSIGN(const auto unit, Impl::fault_unit(req));
  sim.set_fault_unit(unit);
  (sim.modbus.get()->*set)(on);
  return kDone;
}

Result<json> modbus_delay(Impl& sim, const json& req) {
  RIG_ASSIGN(const auto unit, Impl::fault_unit(req));
  RIG_ASSIGN(const auto delay, delay_ms(req));
  sim.set_fault_unit(unit);
  sim.modbus->set_reply_delay(delay);
  return kDone;
}

Result<json> modbus_exception(Impl& sim, const json& req) {
  RIG_ASSIGN(const auto unit, Impl::fault_unit(req));
  std::optional<std::uint8_t> reply;
  if (req.contains("code") && !req["code"].is_null()) {
    RIG_ASSIGN(const auto code, arg<int>(req, "code"));
    if (code < 1 || code > 255) return bad_request("'code' must be a Modbus exception 1..255");
    reply = static_cast<std::uint8_t>(code);
  }
  sim.set_fault_unit(unit);
  sim.modbus->set_exception_reply(reply);
  return kDone;
}

Result<json> table_fault(Impl& sim, const json& req) {
  RIG_ASSIGN(const int axis, parse_axis(req.contains("axis") ? req["axis"] : json()));
  RIG_ASSIGN(const auto code, arg<int>(req, "code"));
  if (code < 1 || code > 7) return bad_request("'code' must be an ICD A fault code 1..7");
  if (!sim.table.snapshot().axes[axis].present)
    return bad_request("this table has no middle axis (2-axis table)");
  sim.table.latch_fault(axis, static_cast<table::FaultCode>(code));
  return kDone;
}

// A front-panel switch of the table: `set(value of key)`.
template <class Set>
Result<json> table_switch(const json& req, const char* key, Set set) {
  RIG_ASSIGN(const bool value, arg<bool>(req, key));
  set(value);
  return kDone;
}

Result<json> table_heartbeats(Impl& sim, const json& req) {
  RIG_ASSIGN(const bool reset, arg_or<bool>(req, "reset", false));
  const auto r = sim.table.heartbeat_record(reset);
  using ms = std::chrono::duration<double, std::milli>;
  return json{{"writes", r.writes},
              {"worst_gap_ms", ms(r.worst_gap).count()},
              {"since_s", std::chrono::duration<double>(r.since).count()}};
}

Result<json> fixture_place(Impl& sim, const json& req) {
  Hands::Place p;
  RIG_ASSIGN(p.fixture, arg<std::string>(req, "fixture"));
  if (p.fixture.empty() || p.fixture.size() > 64 || p.fixture == "table")
    return bad_request("'fixture' must name a fixture (1 to 64 characters, not \"table\")");
  RIG_ASSIGN(p.pose, euler_or_zero(req));
  RIG_ASSIGN(p.tilt_roll_deg, angle_or(req, "tilt_roll", 0));
  RIG_ASSIGN(p.tilt_pitch_deg, angle_or(req, "tilt_pitch", 0));
  RIG_ASSIGN(p.azimuth_deg, angle_or(req, "azimuth", 0));
  RIG_ASSIGN(p.reseat_sigma_deg, sigma_or(req, "reseat_sigma_deg"));
  RIG_ASSIGN(p.seconds, arg_or<double>(req, "seconds", 2));
  if (auto r = sim.hands.place(p); !r) return bad_request(r.error().message());
  return kDone;
}

Result<json> fixture_turn(Impl& sim, const json& req) {
  Hands::Turn t;
  RIG_ASSIGN(t.delta, euler_or_zero(req));
  RIG_ASSIGN(t.reseat_sigma_deg, sigma_or(req, "reseat_sigma_deg"));
  RIG_ASSIGN(t.seconds, arg_or<double>(req, "seconds", 2));
  if (auto r = sim.hands.turn(t); !r) return bad_request(r.error().message());
  return kDone;
}

Result<json> fixture_table(Impl& sim, const json& req) {
  RIG_ASSIGN(const double seconds, arg_or<double>(req, "seconds", 2));
  if (!(seconds >= 0 && seconds <= 600)) return bad_request("'seconds' must be 0..600");
  sim.hands.to_table(seconds);
  return kDone;
}

// Every fault cleared; interlock closed, e-stop released, remote on (latched axis faults stay).
Result<json> clear_all(Impl& sim, const json&) {
  if (sim.hub) sim.hub->clear_faults();
  sim.ins->clear_faults();
  sim.modbus->clear_link_faults();
  sim.modbus->set_fault_unit(0);
  sim.relay.set_supply_fault(false);
  sim.table.set_interlock_closed(true);
  sim.table.set_estop_pressed(false);
  sim.table.set_remote(true);
  return kDone;
}

Result<json> help(Impl&, const json&);

// The commands, in the order `help` lists them (sim_app.hpp documents each).
constexpr Command kCommands[] = {
    {"can.drop", can_drop},
    {"can.delay", can_delay},
    {"can.corrupt", can_corrupt},
    {"can.clear", can_clear},
    {"can.stats", [](Impl& sim, const json&) -> Result<json> { return sim.can_stats(); }},
    {"ins.stop_stream", ins_switch<&SimulatedIns::stop_stream>},
    {"ins.reboot", [](Impl& sim, const json&) -> Result<json> { return sim.ins->reboot(), kDone; }},
    {"ins.fail_next_store", ins_switch<&SimulatedIns::fail_next_store>},
    {"ins.reboot_at_next_upload", ins_switch<&SimulatedIns::reboot_at_next_upload>},
    {"ins.freeze", ins_switch<&SimulatedIns::freeze>},
    {"ins.wrong_sdo_index", ins_switch<&SimulatedIns::answer_wrong_index>},
    {"ins.sensor_fault", ins_switch<&SimulatedIns::sensor_fault>},
    {"ins.corrupt_stored_set", ins_corrupt_stored_set},
    {"ins.clear",
     [](Impl& sim, const json&) -> Result<json> { return sim.ins->clear_faults(), kDone; }},
    {"modbus.delay", modbus_delay},
    {"modbus.timeout", modbus_switch<&ModbusSimServer::set_no_reply>},
    {"modbus.exception", modbus_exception},
    {"modbus.garbage", modbus_switch<&ModbusSimServer::set_garbage_reply>},
    {"modbus.drop_connection", modbus_switch<&ModbusSimServer::set_drop_connection>},
    {"modbus.clear",
     [](Impl& sim, const json& r) -> Result<json> {
       RIG_TRY(Impl::fault_unit(r));  // checked; the clear is for every unit
       sim.modbus->clear_link_faults();
       sim.modbus->set_fault_unit(0);
       return kDone;
     }},
    {"table.fault", table_fault},
    {"table.interlock",
     [](Impl& sim, const json& r) {
       return table_switch(r, "closed", [&](bool v) { sim.table.set_interlock_closed(v); });
     }},
    {"table.estop",
     [](Impl& sim, const json& r) {
       return table_switch(r, "pressed", [&](bool v) { sim.table.set_estop_pressed(v); });
     }},
    {"table.remote",
     [](Impl& sim, const json& r) {
       return table_switch(r, "remote", [&](bool v) { sim.table.set_remote(v); });
     }},
    {"table.heartbeats", table_heartbeats},
    {"relay.supply_fault",
     [](Impl& sim, const json& r) {
       return switched(r, [&](bool on) { sim.relay.set_supply_fault(on); });
     }},
    {"fixture.place", fixture_place},
    {"fixture.turn", fixture_turn},
    {"fixture.table", fixture_table},
    {"fixture.state", [](Impl& sim, const json&) -> Result<json> { return sim.hands.state(); }},
    {"clear", clear_all},
    {"truth", [](Impl& sim, const json&) -> Result<json> { return sim.truth(); }},
    {"state", [](Impl& sim, const json&) -> Result<json> { return sim.state(); }},
    {"help", help},
};

Result<json> help(Impl&, const json&) {
  json names = json::array();
  for (const auto& c : kCommands)
    names.push_back(c.name);
  return json{{"commands", names}};
}

}  // namespace

Result<json> SimApp::Impl::run(const json& request) {
  if (!request.contains("cmd") || !request["cmd"].is_string())
    return bad_request("missing \"cmd\" (a string); {\"cmd\":\"help\"} lists the commands");
  if (!started || stopped) return bad_request("rig-sim is not running");
  const auto& cmd = request["cmd"].get_ref<const std::string&>();
  for (const auto& c : kCommands)
    if (c.name == cmd) return c.run(*this, request);
  return bad_request("unknown command " + shown_text(cmd, 64) + "; {\"cmd\":\"help\"} lists them");
}

SimApp::SimApp(asio::io_context& io, SimAppConfig config, SimAppOptions options) {
  if (options.modbus_port) config.modbus.port = *options.modbus_port;
  if (options.can_port) config.can.port = *options.can_port;
  if (options.seed) {
    config.seed = *options.seed;
    config.ins.seed = *options.seed;
  }
  if (options.state_dir.empty())
    options.state_dir =
        std::filesystem::temp_directory_path() / ("rig-sim-" + std::to_string(getuid()));
  if (config.ins.state_file.empty())
    config.ins.state_file = (options.state_dir / "ins-nv-memory").string();
  impl_ = std::make_unique<Impl>(io, *this, std::move(config), std::move(options));
  impl_->control_path = impl_->options.control.empty() ? impl_->options.state_dir / "control.sock"
                                                       : impl_->options.control;
}

SimApp::~SimApp() {
  stop();
}

Result<void> SimApp::start() {
  auto& im = *impl_;
  if (im.started) return Error(Errc::busy, "rig-sim: already started");
  std::error_code fs_ec;
  std::filesystem::create_directories(im.options.state_dir, fs_ec);
  if (fs_ec)
    return Error(Errc::io, "cannot create the state directory '" + im.options.state_dir.string() +
                               "': " + fs_ec.message());
  // Modbus (its own thread).
  SimServerConfig mc;
  mc.link = rig::modbus::TcpLink{im.config.modbus.host, im.config.modbus.port};
  mc.table_unit = im.config.modbus.table_unit;
  mc.relay_unit = im.config.modbus.relay_unit;
  im.modbus = std::make_unique<ModbusSimServer>(mc, im.table, &im.relay);
  if (auto r = im.modbus->start(); !r) return r.error().context("modbus server");

  // CAN.
  if (im.config.can.transport == SimCanSection::Transport::socketcand) {
    im.hub = std::make_unique<VirtualBus>(im.io.get_executor(), im.config.seed);
    SocketcandServerConfig sc;
    sc.host = im.config.can.host;
    sc.port = static_cast<std::uint16_t>(im.config.can.port);
    sc.bus = im.config.can.bus;
    im.socketcand = std::make_unique<SocketcandServer>(im.io.get_executor(), *im.hub, sc);
    if (auto r = im.socketcand->start(); !r) return r.error().context("CAN (socketcand) server");
    im.ins_port = im.hub->attach(im.config.can.bus, "ins");
  } else {
    // Fail here, before the ready line, if the kernel interface cannot be used.
    const int probe = ::socket(PF_CAN, SOCK_RAW, CAN_RAW);
    if (probe < 0)
      return Error(Errc::io,
                   "can.transport socketcan: this kernel has no SocketCAN (socket(PF_CAN) "
                   "failed); use can.transport socketcand");
    ::close(probe);
    if (if_nametoindex(im.config.can.interface.c_str()) == 0)
      return Error(Errc::not_found, "can.transport socketcan: no interface " +
                                        shown_text(im.config.can.interface, 64) +
                                        "; create it (ip link add vcan0 type vcan) or fix "
                                        "can.interface");
    im.ins_port = std::make_unique<can::SocketCanBus>(
        im.io.get_executor(), can::SocketCanConfig{.interface = im.config.can.interface});
  }
  im.ins = std::make_unique<SimulatedIns>(im.io.get_executor(), *im.ins_port, im.hands, im.relay,
                                          im.config.ins);
  im.ins->start();

  // Control socket.
  const auto path = im.control_path.string();
  if (path.size() >= sizeof(sockaddr_un{}.sun_path))
    return Error(Errc::invalid_argument, "control socket path " + shown_text(path, 64) +
                                             " is too long for a Unix socket; use --control");
  struct stat st {};
  if (::lstat(path.c_str(), &st) == 0 && S_ISSOCK(st.st_mode)) ::unlink(path.c_str());
  error_code ec;
  im.acceptor.open(local(), ec);
  if (!ec) im.acceptor.bind(local::endpoint(path), ec);
  if (!ec) im.acceptor.listen(asio::socket_base::max_listen_connections, ec);
  if (ec)
    return Error(Errc::io,
                 "control socket: cannot listen on " + shown_text(path, 64) + ": " + ec.message());
  ::chmod(path.c_str(), 0660);
  im.accept();
  im.started = true;
  return rig::ok();
}

void SimApp::stop() {
  auto& im = *impl_;
  if (im.stopped) return;
  im.stopped = true;
  error_code ignored;
  im.acceptor.close(ignored);
  for (auto& w : im.connections)
    if (auto s = w.lock()) s->stop();
  im.connections.clear();
  if (im.started) ::unlink(im.control_path.c_str());
  if (im.ins) im.ins->stop();
  if (im.ins_port) im.ins_port->close();
  if (im.socketcand) im.socketcand->stop();
  if (im.hub) im.hub->clear_faults();
  if (im.modbus) im.modbus->stop();
}

std::string SimApp::ready_line() const {
  const auto& im = *impl_;
  std::string can = im.config.can.transport == SimCanSection::Transport::socketcand
                        ? im.config.can.host + ":" + std::to_string(can_port())
                        : "socketcan:" + im.config.can.interface;
  return "rig-sim ready modbus=" + im.config.modbus.host + ":" + std::to_string(modbus_port()) +
         " can=" + can + " bus=" +
         (im.config.can.transport == SimCanSection::Transport::socketcand
              ? im.config.can.bus
              : im.config.can.interface) +
         " control=" + im.control_path.string();
}

int SimApp::modbus_port() const {
  return impl_->modbus ? impl_->modbus->port() : 0;
}
int SimApp::can_port() const {
  return impl_->socketcand ? impl_->socketcand->port() : 0;
}
const std::filesystem::path& SimApp::control_path() const {
  return impl_->control_path;
}

json SimApp::handle(const json& request) {
  json reply = {{"id", request.contains("id") ? request["id"] : json(nullptr)}};
  // A library's exception (a JSON type error, memory) is still an answer, never the end of
  // rig-sim; the handlers' own refusals are values.
  Result<json> result = json();
  try {
    result = impl_->run(request);
  } catch (const std::exception& e) {
    result = Error(Errc::failed, std::string("internal error: ") + e.what());
  }
  reply["ok"] = result.ok();
  if (result)
    reply["result"] = std::move(*result);
  else
    reply["error"] = result.error().message();
  return reply;
}

}  // namespace rig::sim
