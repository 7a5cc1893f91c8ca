// The control API's manual capture (`capture`): its table entry and handler.
#include <fmt/format.h>

#include "rig/daemon/daemon.hpp"
#include "rig/daemon/daemon_api_detail.hpp"

namespace rig::daemon {

using namespace api_detail;

std::vector<Daemon::ApiEntry> Daemon::ApiTables::capture() {
  return {
      {{.name = "capture",
        .summary = "averages the INS's attitude for a while (a manual capture): for duration_s, "
                   "or until the mean is until_sigma_deg precise, within max_s",
        .access = Access::motion,
        .params = {Param::number("duration_s", kCaptureSeconds).doc("a fixed length"),
                   Param::number("until_sigma_deg", {.min = 0, .max = procedure::kMaxUntilSigmaDeg})
                       .doc("end once the standard error of the mean is at most this on every "
                            "axis (above 0); needs max_s"),
                   Param::number("max_s", kCaptureSeconds)
                       .doc("with until_sigma_deg: the longest it may take"),
                   Param::number("min_s", {.min = 0, .max = kCaptureSeconds.max})
                       .doc("with until_sigma_deg: never end before (default 1 s)"),
                   Param::string("name", 64),
                   Param::boolean("imu").doc(
                       "also average the raw IMU stream (rigd switches it on); default false")},
        .exactly_one_of = {{"duration_s", "until_sigma_deg"}}},
       &Daemon::api_capture,
       true},
  };
}

void Daemon::api_capture(ApiArgs p, const ClientInfo&, Reply reply) {
  auto f = api::fields(p);
  procedure::CaptureOptions o;
  o.name = f.string_or("name", "manual").value_or("manual");
  if (auto named = procedure::check_capture_name(o.name); !named)
    return reply.fail(api::bad_params("parameter 'name': " + named.error().message()));
  if (auto length = capture_length(p, o); !length) return reply.fail(length.error());
  o.imu = p.value("imu", false);
  // Refused with what the INS really is doing (off, booting, pre-operational, not aligned,
  // silent), not later with a stale-attitude timeout that blames the CAN link.
  if (auto state = ins_machine_->state(); !state.ready)
    return reply.fail(Error(Errc::failed, "capture refused: " + state.detail));
  capture(o, [reply, until = o.until_sigma_deg](Result<procedure::CaptureResult> r) mutable {
    if (!r) return reply.fail(r.error());
    json out = procedure::to_json(*r);
    // The caller judges an until-sigma capture that ended at max_s (a procedure's step fails).
    if (until) out["sigma_reached"] = r->mean_sigma_deg && r->mean_sigma_deg->maxCoeff() <= *until;
    reply.result(out);
  });
}

}  // namespace rig::daemon
