// The control API's table methods (table.enable, move, rate, hold, stop, fault_reset): their
// table entries and handlers. Every one goes through the supervisor's command path.
#include <fmt/format.h>

#include "drivers/table/axes.hpp"
#include "rig/daemon/daemon.hpp"
#include "rig/daemon/daemon_api_detail.hpp"
#include "rig/math/table_kinematics.hpp"

namespace rig::daemon {

using namespace api_detail;

std::vector<Daemon::ApiEntry> Daemon::ApiTables::table() {
  return {
      {{.name = "table.enable",
        .summary = "switches the table's drives on or off (moves never switch them on)",
        .access = Access::motion,
        .params = {Param::boolean("on").required()}},
       &Daemon::api_table_enable,
       true},
      {{.name = "table.move",
        .summary = "moves the housing to a pose, or the axes to angles (continuous axes take "
                   "the shortest way); waits until in position unless wait is false",
        .access = Access::motion,
        .params = {Param::object("pose", {Param::number("roll", kAngle).required(),
                                          Param::number("pitch", kPitch).required(),
                                          Param::number("heading", kAngle).required()})
                       .doc("housing attitude, deg"),
                   Param::object("axes", {Param::number("inner", kAngle).required(),
                                          Param::number("middle", kAngle),
                                          Param::number("outer", kAngle).required()})
                       .doc("table axis angles, deg"),
                   Param::number("speed_dps", kSpeed), Param::number("accel_dps2", kAccel),
                   Param::boolean("wait"), Param::number("timeout_s", {.min = 0.1, .max = 86400})},
        .exactly_one_of = {{"pose", "axes"}}},
       &Daemon::api_table_move,
       true},
      {{.name = "table.rate",
        .summary = "turns one continuous axis at a constant rate",
        .access = Access::motion,
        .params = {axis_param().required(),
                   Param::number("rate_dps", {.min = -1000, .max = 1000}).required(),
                   Param::number("accel_dps2", kAccel)}},
       &Daemon::api_table_rate,
       true},
      {{.name = "table.hold",
        .summary = "stops and holds one axis, or all",
        .access = Access::motion,
        .params = {axis_param()}},
       &Daemon::api_table_hold,
       true},
      {{.name = "table.stop",
        .summary = "controlled stop of every axis; aborts a running procedure (anyone may)",
        .access = Access::safety},
       &Daemon::api_table_stop},
      {{.name = "table.fault_reset",
        .summary = "clears the table's latched faults whose cause is gone",
        .access = Access::motion},
       &Daemon::api_table_fault_reset,
       true},
  };
}

void Daemon::api_table_enable(ApiArgs p, const ClientInfo&, Reply reply) {
  set_drives(p["on"].get<bool>(), done_reply(reply));
}

void Daemon::api_table_move(ApiArgs p, const ClientInfo&, Reply reply) {
  math::AxisAngles target;
  if (p.contains("pose")) {
    auto pose = table::pose_from(target_values(p["pose"]));
    if (!pose) return reply.fail(api::bad_params("parameter 'pose': " + pose.error().message()));
    auto axes = math::axes_for_housing_attitude(geometry_, math::dcm_from_euler(*pose));
    if (!axes) return reply.fail(Error(Errc::unsafe, axes.error().message()));
    target = *axes;
  } else {
    auto axes = table::axes_from(target_values(p["axes"]));
    if (!axes) return reply.fail(api::bad_params("parameter 'axes': " + axes.error().message()));
    if (auto fits = table::check_table_axes(*axes, geometry_.axes); !fits)
      return reply.fail(api::bad_params("parameter 'axes': " + fits.error().message()));
    target = *axes;
  }
  auto f = api::fields(p);
  procedure::MoveOptions o;
  o.speed_dps = f.optional_number("speed_dps").value_or(std::nullopt);
  o.accel_dps2 = f.optional_number("accel_dps2").value_or(std::nullopt);
  const bool wait = f.boolean_or("wait", true).value_or(true);
  o.timeout = wait ? procedure::Seconds(f.number_or("timeout_s", 120).value_or(120))
                   : procedure::Seconds(0);
  move_axes(target, o, [this, reply, target](Result<void> r) mutable {
    if (!r) return reply.fail(r.error());
    json out = {{"target", axes_json(target)}};
    // Where the axes are (a continuous axis reads in (-180, 180] after the shortest way).
    if (const auto status = supervisor_->status()) out["position"] = axes_json(status->positions());
    reply.result(out);
  });
}

void Daemon::api_table_rate(ApiArgs p, const ClientInfo&, Reply reply) {
  auto f = api::fields(p);
  const auto axis = table::axis_from_name(p["axis"].get<std::string>());
  supervisor_->set_rate(*axis, p["rate_dps"].get<double>(),
                        f.number_or("accel_dps2", config_.table.accel_dps2).value_or(1),
                        done_reply(reply));
}

void Daemon::api_table_hold(ApiArgs p, const ClientInfo&, Reply reply) {
  std::optional<table::Axis> axis;
  if (p.contains("axis")) axis = table::axis_from_name(p["axis"].get<std::string>());
  supervisor_->hold(axis, done_reply(reply));
}

void Daemon::api_table_stop(ApiArgs, const ClientInfo& c, Reply reply) {
  // Safety first: every client may stop the table, and a stop also aborts a running procedure.
  std::string reason = "table.stop by " + c.describe();
  if (runs_->running()) abort_procedure(reason);
  supervisor_->stop(reason, done_reply(reply));
}

void Daemon::api_table_fault_reset(ApiArgs, const ClientInfo&, Reply reply) {
  supervisor_->fault_reset(done_reply(reply));
}

}  // namespace rig::daemon
