#include "rig/daemon/attitude_publisher.hpp"

#include <fmt/format.h>

#include <cmath>
#include <iterator>

#include "drivers/table/axes.hpp"
#include "rig/session/session.hpp"

namespace rig::daemon {

void AttitudePublisher::sample(const ins::AttitudeSample& s) {
  if (server_.wants("attitude")) server_.publish_text("attitude", attitude_text(s));
}

void AttitudePublisher::table(const std::function<std::optional<table::TableStatus>()>& status) {
  if (!server_.wants("table")) return;
  const auto s = status();
  if (!s) return;
  nlohmann::json axes = nlohmann::json::array();
  for (const auto& a : s->axes)
    axes.push_back({{"axis", table::to_string(a.axis)},
                    {"position_deg", a.position_deg},
                    {"rate_dps", a.rate_dps},
                    {"state", table::name(a.state)}});
  server_.publish("table", {{"axes", axes},
                            {"drives_enabled", s->drives_enabled},
                            {"interlock_closed", s->interlock_closed}});
}

void AttitudePublisher::capture(const nlohmann::json& summary) {
  if (server_.wants("captures")) server_.publish("captures", summary);
}

const std::string& AttitudePublisher::attitude_text(const ins::AttitudeSample& s) {
  auto& out = text_;
  auto number = [&out](double v) {
    if (std::isfinite(v))
      fmt::format_to(std::back_inserter(out), "{}", v);
    else
      out += "null";
  };
  const auto ms = std::chrono::floor<std::chrono::milliseconds>(s.time.time_since_epoch()).count();
  const auto second = ms >= 0 ? ms / 1000 : (ms - 999) / 1000;
  if (second != second_ || second_text_.empty()) {
    // "2026-12-19T22:40:41" once a second; the milliseconds are appended per sample.
    const std::string full = iso_time(std::chrono::system_clock::time_point(
        std::chrono::duration_cast<std::chrono::system_clock::duration>(
            std::chrono::seconds(second))));
    second_ = second;
    second_text_ = full.substr(0, full.find('.'));
  }
  out.clear();
  out += R"({"time":")";
  out += second_text_;
  fmt::format_to(std::back_inserter(out),
                 ".{:03d}Z\",\"roll\":", static_cast<int>(ms - second * 1000));
  number(s.roll_deg);
  out += R"(,"pitch":)";
  number(s.pitch_deg);
  out += R"(,"heading":)";
  number(s.heading_deg);
  fmt::format_to(std::back_inserter(out),
                 R"(,"status":{},"counter":{},"aligned":{},)"
                 R"("compensated":{}}})",
                 s.status, s.counter, s.aligned(), s.compensated());
  return out;
}

}  // namespace rig::daemon
