#include "rig/daemon/daemon.hpp"

#include <fmt/format.h>
#include <grp.h>
#include <pwd.h>
#include <spdlog/spdlog.h>

#include <boost/asio/post.hpp>

#include "rig/api/server.hpp"
#include "rig/base/number_text.hpp"
#include "rig/base/shown_text.hpp"
#include "rig/base/version.hpp"
#include "rig/daemon/devices.hpp"

namespace rig::daemon {

using json = nlohmann::json;
using procedure::Seconds;

namespace {

Result<uid_t> lookup_uid(const std::string& name) {
  if (auto* pw = ::getpwnam(name.c_str())) return pw->pw_uid;
  return Error(Errc::not_found, "no user named " + shown_text(name, 64));
}

Result<gid_t> lookup_gid(const std::string& name) {
  if (auto* gr = ::getgrnam(name.c_str())) return gr->gr_gid;
  return Error(Errc::not_found, "no group named " + shown_text(name, 64));
}

/// What to check when the CAN bus cannot be opened or goes down.
std::string can_check_for(const CanConfig& c) {
  if (c.transport == CanConfig::Transport::socketcan)
    return fmt::format(
        "that {0} exists and is up (sudo ip link set {0} up type can bitrate "
        "BITRATE, the INS's bitrate, e.g. 500000), the wiring and its "
        "termination, and can.interface in the configuration",
        c.interface);
  return fmt::format(
      "that socketcand serves bus {} at {}:{} (can.host, can.port, can.bus in the "
      "configuration)",
      c.bus, c.host, c.port);
}

}  // namespace

Daemon::Daemon(boost::asio::io_context& io, RigConfig config)
    : io_(io),
      config_(std::move(config)),
      retry_timer_(io),
      relay_poll_timer_(io),
      prompts_(io, [this](json e, Severity severity) { event(std::move(e), severity); }),
      jobs_(std::make_unique<api::JobPool>(io.get_executor(), api::JobPool::Options{})) {
  geometry_ = config_.geometry();
  sensor_ = config_.sensor;
  runs_ = std::make_unique<RunControl>(
      io_, config_,
      RunControl::Rig{.make_ops = [this] { return std::make_unique<DaemonRigOps>(*this); },
                      .run_options = run_options(),
                      .ins_identity = [this] { return identity_; },
                      .stop_count = [this] { return supervisor_->stop_count(); },
                      .record_into =
                          [this](std::shared_ptr<Session> s) {
                            taps_.record_into(std::move(s), bus_ ? bus_->name() : std::string());
                          },
                      .event = [this](const std::string& kind,
                                      const std::string& message) { event(kind, message); },
                      .publish_progress =
                          [this](const json& p) {
                            if (server_) server_->publish("progress", p);
                          },
                      .record_session = [this](const std::filesystem::path& dir) -> Result<void> {
                        if (!recorder_) return ok();
                        return recorder_->submit(dir);
                      },
                      .off_loop =
                          [this](std::function<void()> job, std::function<void()> done) {
                            // A run's end (its files, the manifest) waits for a capture still
                            // writing into the session (an abort ends the run without waiting for
                            // the capture).
                            auto end = [this, job = std::move(job),
                                        done = std::move(done)]() mutable {
                              jobs_->run(std::move(job), std::move(done));
                            };
                            if (capture_)
                              after_capture_.push_back(std::move(end));
                            else
                              end();
                          }});
}

Daemon::~Daemon() {
  runs_->join_aborted();  // a run's thread ends before the devices it uses go
}

procedure::PlanOptions Daemon::plan_options() const {
  auto options = config_.plan_options();
  // From where the table stands now, when the daemon knows it.
  if (const auto status = supervisor_->status())
    for (const auto& a : status->axes)
      (a.axis == table::Axis::inner    ? options.start_axes.inner_deg
       : a.axis == table::Axis::middle ? options.start_axes.middle_deg
                                       : options.start_axes.outer_deg) = a.position_deg;
  return options;
}

procedure::RigLimits Daemon::rig_limits() const {
  return config_.rig_limits();
}

procedure::RunOptions Daemon::run_options() const {
  procedure::RunOptions o;
  o.sensor = sensor_;
  o.table = geometry_;
  o.misalignment_limit_deg = config_.limits.misalignment_limit_deg;
  o.fixtures = config_.fixtures;
  return o;
}

void Daemon::event(const std::string& kind, const std::string& message, Severity severity) {
  event(json{{"kind", kind}, {"message", message}}, severity);
}

void Daemon::event(json e, Severity severity) {
  if (!e.contains("time")) e["time"] = iso_time(std::chrono::system_clock::now());
  const std::string kind = e.value("kind", ""), message = e.value("message", "");
  if (severity == Severity::error)
    spdlog::error("{}: {}", kind, message);
  else if (severity == Severity::warn)
    spdlog::warn("{}: {}", kind, message);
  else
    spdlog::info("{}: {}", kind, message);
  if (server_) server_->publish("events", e);
  taps_.event(e);
}

void Daemon::device_failed(Reachability& d, const std::string& kind, const std::string& device,
                           const std::string& error, const std::string& check) {
  if (auto warning = d.failed(device, error, check)) event(kind, *warning, Severity::warn);
}

void Daemon::device_ok(Reachability& d, const std::string& kind, const std::string& message) {
  event(kind, d.reached(message));
}

Result<void> Daemon::start() {
  open_recorder();
  RIG_TRY(make_supervisor());
  RIG_TRY(make_ins_devices());
  RIG_TRY(start_api());
  RIG_TRY(start_web());
  connect_devices();
  return ok();
}

void Daemon::open_recorder() {
  recorder_ = std::make_unique<Recorder>(Recorder::Options{
      .target = config_.results_target(), .queue_dir = config_.sessions_dir / ".records-queue"});
  sessions_ = std::make_unique<SessionIndex>(config_.sessions_dir);
  for (const auto& p : mark_interrupted_sessions(config_.sessions_dir)) {
    spdlog::warn("session {} was left running by a daemon that stopped; marked interrupted",
                 p.string());
    (void)recorder_->submit(p);
  }
}

Result<void> Daemon::make_supervisor() {
  // A bench without a table (table: none) gives the supervisor none: its "no table" state.
  // The table's transactions happen on the safety thread: queued, never written from there.
  std::unique_ptr<table::RateTable> table;
  if (config_.table.present) {
    auto made = make_table(config_.table, taps_.table_sink());
    if (!made) return made.error().context("loading the table profile");
    table = std::move(*made);
    geometry_.axes = table->axis_count();
  }
  Supervisor::Options so;
  so.watchdog = config_.table.watchdog;
  so.heartbeat = config_.table.heartbeat;
  so.poll = config_.table.poll;
  so.loop_stall = config_.table.loop_stall;
  so.limits = config_.limits;
  supervisor_ = std::make_unique<Supervisor>(io_.get_executor(), std::move(table), so);
  supervisor_->add_event_listener([this](const SupervisorEvent& e) { on_supervisor_event(e); });
  return ok();
}

void Daemon::on_supervisor_event(const SupervisorEvent& e) {
  if (e.kind == SupervisorEvent::Kind::status) {
    taps_.drain_table_log();
    if (publisher_) publisher_->table([this] { return supervisor_->status(); });
    return;
  }
  // The run's step returns at once with this reason; the measurement it waited for ends
  // here too, so that nothing more is written to the session after the run has finished.
  if ((e.kind == SupervisorEvent::Kind::fault || e.kind == SupervisorEvent::Kind::link_lost) &&
      runs_->safety_stop(e.message) && capture_)
    capture_->safety_stop(e.message);
  // The table's link: status says since when it is down; the events keep their kinds.
  if (e.kind == SupervisorEvent::Kind::link_lost) {
    table_down_.lost(e.message);
  }
  if (e.kind == SupervisorEvent::Kind::link_restored || e.kind == SupervisorEvent::Kind::connected)
    table_down_.clear();
  const char* kind = "supervisor";
  Severity severity = Severity::info;
  if (e.kind == SupervisorEvent::Kind::stop) kind = "supervisor_stop";
  if (e.kind == SupervisorEvent::Kind::fault) kind = "table_fault", severity = Severity::error;
  if (e.kind == SupervisorEvent::Kind::refused) kind = "supervisor_refused";
  if (e.kind == SupervisorEvent::Kind::link_lost)
    kind = "table_link_lost", severity = Severity::warn;
  event(kind, e.message, severity);
}

Result<void> Daemon::make_ins_devices() {
  relay_ = make_relay(config_.relay, taps_.modbus_sink());
  relay_worker_ = std::make_unique<ModbusWorker>(io_.get_executor(), "relay");

  auto bus = make_bus(io_.get_executor(), config_.can);
  if (!bus) return bus.error();
  bus_ = std::move(*bus);
  ins_ = make_ins(io_.get_executor(), *bus_, config_.ins);
  ins_machine_ = std::make_unique<InsMachine>(
      io_, *ins_,
      InsMachine::Options{.bus = bus_->name(),
                          .bus_down = [this]() -> std::optional<std::string> {
                            if (bus_->is_open()) return std::nullopt;
                            return can_down_.error();
                          },
                          .can_check = can_check_for(config_.can),
                          .aborted = [this]() -> std::optional<std::string> {
                            if (!runs_->abort_requested()) return std::nullopt;
                            return runs_->abort_reason();
                          },
                          .event = [this](const std::string& kind, const std::string& message,
                                          Severity severity) { event(kind, message, severity); }});
  bus_->add_listener(
      [this](const can::Frame& f, can::TimePoint t, can::Direction) { taps_.can_frame(f, t); });
  bus_->add_event_listener([this](const can::BusEvent& e) {
    if (e.kind == can::BusEvent::Kind::link_down)
      device_failed(can_down_, "can", "CAN bus", e.message, can_check_for(config_.can));
    else if (e.kind == can::BusEvent::Kind::link_up)
      device_ok(can_down_, "can", e.message);
  });
  ins_->add_sample_listener([this](const ins::AttitudeSample& s) { on_sample(s); });
  ins_->add_event_listener([this](const ins::InsEvent& e) { on_ins_event(e); });
  ins_->add_raw_imu_listener([this](const ins::RawImuSample& s) {
    if (auto c = capture_) c->add_raw(s);
  });
  return ok();
}

Result<void> Daemon::start_api() {
  api::ServerOptions ao;
  ao.socket_path = config_.api.socket.string();
  ao.socket_mode = static_cast<mode_t>(config_.api.mode);
  ao.socket_group = config_.api.group;
  for (const auto& user : config_.api.allowed_users) {
    auto uid = lookup_uid(user);
    if (!uid)
      return Error(Errc::not_found,
                   fmt::format("{}: api.allowed_users: no user named '{}' on this machine; "
                               "create the account or remove it from the list",
                               config_.api.where(user), user));
    ao.allowed_uids.push_back(*uid);
  }
  for (const auto& group : config_.api.allowed_groups) {
    auto gid = lookup_gid(group);
    if (!gid)
      return Error(
          Errc::not_found,
          fmt::format("{}: api.allowed_groups: no group named '{}' on this machine; "
                      "create it and add the operators (sudo groupadd {}; sudo usermod -aG {} "
                      "USER; see docs/daemon.md, Lab bring-up) or remove it from the "
                      "list",
                      config_.api.where(group), group, group, group));
    ao.allowed_gids.push_back(*gid);
  }
  server_ = std::make_unique<api::Server>(io_.get_executor(), ao);
  publisher_ = std::make_unique<AttitudePublisher>(*server_);
  // A client that leaves takes its heavy requests with it.
  server_->on_disconnect([this](const api::ClientInfo& c) { jobs_->cancel(c.id); });
  register_api();
  return server_->start();
}

Result<void> Daemon::start_web() {
  if (!config_.web.enabled) return ok();
  web::WebOptions wo;
  wo.listen = config_.web.listen;
  wo.hostnames = config_.web.hostnames;
  wo.sessions_dir = config_.sessions_dir;
  if (!config_.web.token_file.empty()) {
    auto token = web::read_token_file(config_.web.token_file);
    if (!token) return token.error();
    wo.token = *token;
  }
  wo.jobs = jobs_.get();
  web_ = std::make_unique<web::WebServer>(io_.get_executor(), *server_, wo);
  return web_->start();
}

void Daemon::connect_devices() {
  bus_->open([this](Result<void> r) {
    if (!r) {
      device_failed(can_down_, "can", "CAN bus", r.error().message(), can_check_for(config_.can));
      return;
    }
    device_ok(can_down_, "can", "CAN bus " + bus_->name() + " open");
  });
  ins_->start();
  connect_table();
  connect_relay();
}

void Daemon::connect_table() {
  if (shutting_down_) return;
  supervisor_->start([this](Result<void> r) {
    if (r || shutting_down_) return;
    device_failed(table_down_, "table", "table", r.error().message(),
                  "that the table controller is on, its network or serial cable, and "
                  "table.endpoint in the configuration");
    retry_timer_.expires_after(std::chrono::seconds(2));
    retry_timer_.async_wait([this](const boost::system::error_code& ec) {
      if (!ec) connect_table();
    });
  });
}

void Daemon::connect_relay() {
  if (shutting_down_) return;
  auto* relay = relay_.get();
  relay_worker_->run(
      [relay]() -> Result<power::PowerStatus> {
        if (auto r = relay->connect(); !r) return r.error();
        return relay->read_status();
      },
      [this](Result<power::PowerStatus> r) {
        if (shutting_down_) return;
        if (r) {
          if (!ins_machine_->relay_connected())
            device_ok(relay_down_, "relay", "INS power relay connected");
          ins_machine_->relay_read(*r);
        } else {
          device_failed(relay_down_, "relay", "INS power relay", r.error().message(),
                        "that the power relay is on, its cable, and relay.endpoint in the "
                        "configuration");
          ins_machine_->relay_unreachable();
        }
        // Poll the relay every second; reconnect through the same path after a failure.
        relay_poll_timer_.expires_after(std::chrono::seconds(1));
        relay_poll_timer_.async_wait([this](const boost::system::error_code& ec) {
          if (!ec) connect_relay();
        });
      });
}

void Daemon::on_sample(const ins::AttitudeSample& s) {
  const std::uint64_t alignment = alignments_.add(s);
  // Copies: a capture or settle that ends here clears the member it is called through.
  if (auto c = capture_) c->add(s, alignment);
  if (auto l = settle_listener_) l(s);
  publisher_->sample(s);
}

void Daemon::on_ins_event(const ins::InsEvent& e) {
  if (e.kind == ins::InsEvent::Kind::boot_up) alignments_.restart();
  ins_machine_->on_event(e);
  if (auto c = capture_) c->ins_event(e);
}

void Daemon::set_ins_power(bool on, Done<void> done) {
  auto* relay = relay_.get();
  relay_worker_->run(
      [relay, on]() -> Result<power::PowerStatus> {
        if (auto r = relay->set_power(on); !r) return r.error();
        return relay->read_status();
      },
      [this, on, done = std::move(done)](Result<power::PowerStatus> r) {
        if (!r) {
          done(
              r.error().context(on ? "switching the INS power on" : "switching the INS power off"));
          return;
        }
        ins_machine_->switched(on, *r);
        done(ok());
      });
}

void Daemon::move_axes(const math::AxisAngles& axes, const procedure::MoveOptions& options,
                       Done<void> done) {
  if (auto ready = supervisor_->table_ready(); !ready) return done(ready.error());
  table::MoveProfile profile{options.speed_dps.value_or(config_.table.speed_dps),
                             options.accel_dps2.value_or(config_.table.accel_dps2)};
  if (runs_->abort_requested()) {
    done(Error(Errc::aborted, runs_->abort_reason()));
    return;
  }
  // Never switches the drives on: the supervisor refuses with "drives disabled" and says how.
  supervisor_->move_axes(axes, profile, to_ms(options.timeout), std::move(done));
}

void Daemon::set_drives(bool on, Done<void> done) {
  if (auto ready = supervisor_->table_ready(); !ready) return done(ready.error());
  event("drives", on ? "drives switched on" : "drives switched off");
  supervisor_->enable_drives(on, std::move(done));
}

void Daemon::read_identity(Done<ins::Identity> done) {
  ins_->read_identity([this, done = std::move(done)](Result<ins::Identity> id) {
    if (id) identity_ = *id;
    done(std::move(id));
  });
}

void Daemon::stop_table(std::string reason, Done<void> done) {
  if (!supervisor_) {
    done(ok());
    return;
  }
  // The end-of-run stop keeps the reason of a safety stop made during the run.
  const auto known = supervisor_->snapshot();
  if (auto since = runs_->stops_at_start();
      since && known.stop_count > *since && !known.last_stop_reason.empty())
    reason = known.last_stop_reason;
  supervisor_->stop(std::move(reason), std::move(done));
}

void Daemon::power_cycle(Seconds off, Seconds boot_timeout, Done<void> done) {
  // Once begun, a power cycle runs to its end (its off time and boot timeout bound it): an
  // abort must not leave the INS switched off halfway, nor an upload's re-power undone.
  set_ins_power(false, [this, off, boot_timeout, done](Result<void> r) {
    if (!r) {
      done(r);
      return;
    }
    auto timer = std::make_shared<boost::asio::steady_timer>(io_, to_ms(off));
    timer->async_wait([this, timer, boot_timeout, done](const boost::system::error_code&) {
      const auto boots_before = ins_machine_->boot_ups();
      set_ins_power(true, [this, boots_before, boot_timeout, done](Result<void> r) {
        if (!r) return done(r);
        ins_machine_->wait_boot(boots_before, boot_timeout, done);
      });
    });
  });
}

json Daemon::status_json() const {
  // One copy of what the supervisor knows, so that every part of the answer agrees.
  const auto known = supervisor_ ? supervisor_->snapshot() : Supervisor::Snapshot{};
  // A rig without a table (table: none) says so: present false, state none; not a fault.
  json table = {{"present", config_.table.present},
                {"connected", known.connected},
                {"state", to_string(known.state)}};
  table["unreachable"] = table_down_.to_json();
  // Without a link the last status read is not the table's state: nothing is guessed.
  if (known.connected && known.status) {
    const auto& s = *known.status;
    json axes = json::array();
    for (const auto& a : s.axes)
      axes.push_back({{"axis", table::to_string(a.axis)},
                      {"position_deg", a.position_deg},
                      {"rate_dps", a.rate_dps},
                      {"state", table::name(a.state)},
                      {"fault", table::describe(a.fault)}});
    table["axes"] = axes;
    table["interlock_closed"] = s.interlock_closed;
    table["estop_ok"] = s.estop_ok;
    table["drives_enabled"] = s.drives_enabled;
    table["remote"] = s.remote;
    table["fault"] = s.fault;
  }
  json ins = {{"node_state", ins_ ? ins::describe(ins_->node_state()) : "unknown"}};
  if (ins_) {
    const auto state = ins_machine_->state();
    ins["state"] = state.word;
    ins["ready"] = state.ready;
    ins["hint"] = state.ready ? json(nullptr) : json(state.detail);
    auto s = ins_->latest_sample();
    const double age =
        s ? std::chrono::duration<double>(std::chrono::system_clock::now() - s->time).count() : 0;
    // Aligned, compensated and the attitude are what the INS says now, not what it last said.
    const bool fresh = s && age <= 1.0 && ins_->node_state() == ins::NodeState::operational;
    auto attitude = [&] {
      return json{{"roll", s->roll_deg}, {"pitch", s->pitch_deg}, {"heading", s->heading_deg}};
    };
    ins["aligned"] = fresh ? json(s->aligned()) : json(nullptr);
    ins["compensated"] = fresh ? json(s->compensated()) : json(nullptr);
    ins["last_sample_age_s"] = s ? json(age) : json(nullptr);
    ins["attitude_deg"] = fresh ? attitude() : json(nullptr);
    ins["last_attitude_deg"] = s && !fresh ? attitude() : json(nullptr);
    auto c = ins_->counters();
    ins["counters"] = {{"samples", c.samples},           {"samples_dropped", c.samples_dropped},
                       {"counter_gaps", c.counter_gaps}, {"heartbeats", c.heartbeats},
                       {"boot_ups", c.boot_ups},         {"emcy", c.emcy},
                       {"sdo_timeouts", c.sdo_timeouts}, {"sdo_aborts", c.sdo_aborts}};
    ins["can"] = {
        {"bus", bus_->name()}, {"open", bus_->is_open()}, {"unreachable", can_down_.to_json()}};
  }
  json power = ins_machine_
                   ? ins_machine_->power_json()
                   : json{{"connected", false}, {"state", to_string(DeviceState::configured)}};
  power["unreachable"] = relay_down_.to_json();
  json supervisor = {
      {"motion_allowed", supervisor_ && supervisor_->motion_allowed()},
      {"refusal", supervisor_ ? supervisor_->motion_refusal() : "not started"},
      {"last_stop_reason",
       !known.last_stop_reason.empty() ? json(known.last_stop_reason) : json(nullptr)}};
  json proc = runs_->status_summary();
  json owner = nullptr;
  if (server_ && server_->ownership().owner()) owner = server_->ownership().to_json();
  return {{"version", std::string(rig::version())},
          {"table", table},
          {"ins", ins},
          {"power", power},
          {"supervisor", supervisor},
          {"procedure", proc},
          {"owner", owner},
          {"results", recorder_ ? recorder_->status_json() : json(nullptr)}};
}

void Daemon::abort_procedure(std::string reason) {
  if (!runs_->abort(reason)) return;
  if (capture_) capture_->abort(reason);
  prompts_.close("", reason);
  if (supervisor_) supervisor_->stop(reason, [](Result<void>) {});
}

void Daemon::shutdown(std::string reason, std::function<void()> done) {
  if (shutting_down_) return;
  shutting_down_ = true;
  runs_->refuse_runs("the daemon is shutting down");
  event("shutdown", "daemon stopping: " + reason);
  auto close_all = [this, reason, done]() {
    retry_timer_.cancel();
    relay_poll_timer_.cancel();
    auto rest = [this, done]() {
      if (ins_) ins_->stop();
      if (bus_) bus_->close();
      if (relay_worker_) {
        auto* relay = relay_.get();
        relay_worker_->post([relay] { relay->disconnect(); });
        relay_worker_->drain_and_shutdown();
      }
      if (web_) web_->stop();
      if (server_) server_->stop();
      done();
    };
    if (supervisor_)
      supervisor_->shutdown(reason, rest);
    else
      rest();
  };
  if (runs_->running()) {
    // An upload in progress (a run's or an ins.restore's) finishes first: it is uninterruptible
    // from its first write and bounded by its calls' deadlines.
    runs_->when_finished([close_all](const json&) { close_all(); });
    abort_procedure(reason);
  } else {
    close_all();
  }
}

}  // namespace rig::daemon
