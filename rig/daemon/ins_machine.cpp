#include "rig/daemon/ins_machine.hpp"

#include <fmt/format.h>

#include <boost/asio/steady_timer.hpp>
#include <memory>

namespace rig::daemon {

using json = nlohmann::json;
using procedure::Seconds;

namespace {

std::chrono::steady_clock::duration to_steady(Seconds s) {
  return std::chrono::duration_cast<std::chrono::steady_clock::duration>(s);
}

}  // namespace

InsMachine::InsMachine(boost::asio::io_context& io, ins::Ins& ins, Options options)
    : io_(io), ins_(ins), options_(std::move(options)) {}

void InsMachine::relay_read(const power::PowerStatus& status) {
  power_status_ = status;
  relay_connected_ = true;
  relay_state_ = DeviceState::active;
}

void InsMachine::relay_unreachable() {
  relay_connected_ = false;
  relay_state_ = DeviceState::inactive;
}

void InsMachine::switched(bool on, const power::PowerStatus& status) {
  relay_read(status);
  power_off_intended_ = !on;
  if (on) {
    powered_on_at_ = std::chrono::steady_clock::now();
    boot_ups_at_power_on_ = boot_ups_;
  } else {
    powered_on_at_.reset();
  }
  options_.event("power", on ? "INS power on" : "INS power off", Severity::info);
}

void InsMachine::on_event(const ins::InsEvent& e) {
  using Kind = ins::InsEvent::Kind;
  if (e.kind == Kind::boot_up) ++boot_ups_;
  if (e.kind == Kind::heartbeat_lost && power_off_intended_)
    options_.event("ins", "the INS fell silent after rigd switched its power off (expected)",
                   Severity::info);
  else if (e.kind == Kind::heartbeat_lost && known_off())
    options_.event("ins", "no heartbeat from the INS: its power is off (expected; rigctl power on)",
                   Severity::info);
  else if (e.kind == Kind::heartbeat_lost)
    options_.event("ins", e.message, Severity::warn);
  else if (e.kind != Kind::sample_dropped)
    options_.event("ins", e.message, Severity::info);
}

json InsMachine::power_json() const {
  json power = {{"connected", relay_connected_}, {"state", to_string(relay_state_)}};
  if (power_status_ && relay_connected_) {
    power["on"] = power_status_->on;
    power["power_good"] = power_status_->power_good;
    power["load_current_ma"] = power_status_->load_current_ma;
  }
  return power;
}

InsMachine::State InsMachine::state() const {
  const auto node = ins_.node_state();
  const std::string& bus = options_.bus;
  if (known_off())
    return {"off",
            "the INS is powered off: switch it on (rigctl power on), then start it "
            "(rigctl ins start --until aligned)"};
  if (auto down = options_.bus_down ? options_.bus_down() : std::nullopt)
    return {"silent", fmt::format("the CAN bus {} is not open ({}): check {}", bus,
                                  down->empty() ? "not yet" : *down, options_.can_check)};
  switch (node) {
    case ins::NodeState::booting:
      return {"booting",
              "the INS is booting: wait for its boot-up, then start it (rigctl ins "
              "start --until aligned)"};
    case ins::NodeState::pre_operational:
      return {"pre-operational",
              "the INS is pre-operational, so it sends no attitude: start it "
              "(rigctl ins start --until aligned)"};
    case ins::NodeState::stopped:
      return {"stopped", "the INS is stopped (NMT): start it (rigctl ins start --until aligned)"};
    case ins::NodeState::unknown:
    case ins::NodeState::lost:
      if (powered_on_at_ && boot_ups_ == boot_ups_at_power_on_ &&
          std::chrono::steady_clock::now() - *powered_on_at_ < std::chrono::seconds(30))
        return {"booting",
                "the INS was just switched on and has not announced its boot-up yet: "
                "wait a moment, then start it (rigctl ins start --until aligned)"};
      return {"silent",
              fmt::format("the INS is silent: no heartbeat on {}{}; check its power (rigctl "
                          "status), its node id (ins.node_id) and the CAN link",
                          bus, relay_connected_ ? "" : " and the power relay is not reachable")};
    case ins::NodeState::operational:
      break;
  }
  auto sample = ins_.latest_sample();
  const auto age = sample ? std::chrono::system_clock::now() - sample->time
                          : std::chrono::system_clock::duration::max();
  if (!sample || age > std::chrono::seconds(1))
    return {"not streaming",
            sample ? fmt::format("the INS is operational but its last attitude sample is "
                                 "{:.1f} s old: check the CAN link and the bus load",
                                 std::chrono::duration<double>(age).count())
                   : std::string("the INS is operational but has sent no attitude yet: check "
                                 "its PDO configuration and the CAN link")};
  if (!sample->aligned())
    return {"not aligned",
            fmt::format("the INS is not aligned yet (status 0x{:02x}): wait for its alignment "
                        "(rigctl ins start --until aligned waits for it)",
                        static_cast<int>(sample->status))};
  return {"ready", "", true};
}

void InsMachine::poll(std::chrono::milliseconds period, std::function<bool()> check) {
  struct Poll {
    boost::asio::steady_timer timer;
    std::function<bool()> check;
  };
  auto p = std::make_shared<Poll>(Poll{boost::asio::steady_timer(io_), std::move(check)});
  auto step = std::make_shared<std::function<void()>>();
  *step = [p, period, weak = std::weak_ptr(step)] {
    if (p->check()) return;
    p->timer.expires_after(period);
    p->timer.async_wait([self = weak.lock()](const boost::system::error_code& ec) {
      if (!ec && self) (*self)();
    });
  };
  (*step)();
}

void InsMachine::wait(procedure::InsCondition condition, Seconds timeout, Answer done) {
  using procedure::InsCondition;
  const auto deadline = std::chrono::steady_clock::now() + to_steady(timeout);
  auto last_nmt = std::make_shared<std::chrono::steady_clock::time_point>();
  poll(std::chrono::milliseconds(50), [this, condition, timeout, deadline, last_nmt,
                                       done = std::move(done)] {
    const auto state = ins_.node_state();
    const auto now = std::chrono::steady_clock::now();
    bool met = false;
    if (condition == InsCondition::booted)
      met = state == ins::NodeState::pre_operational || state == ins::NodeState::operational;
    else {
      if (state == ins::NodeState::pre_operational && now - *last_nmt > std::chrono::seconds(1)) {
        ins_.nmt(ins::NmtCommand::start);
        *last_nmt = now;
      }
      if (condition == InsCondition::operational)
        met = state == ins::NodeState::operational;
      else {
        auto s = ins_.latest_sample();
        met = state == ins::NodeState::operational && s && s->aligned() &&
              std::chrono::system_clock::now() - s->time < std::chrono::milliseconds(500);
      }
    }
    if (met) {
      done(ok());
      return true;
    }
    if (auto reason = options_.aborted ? options_.aborted() : std::nullopt) {
      done(Error(Errc::aborted, *reason));
      return true;
    }
    if (now < deadline) return false;
    const char* what = condition == InsCondition::booted        ? "booted"
                       : condition == InsCondition::operational ? "operational"
                                                                : "aligned";
    std::string detail = "node state " + ins::describe(state);
    if (auto s = ins_.latest_sample())
      detail += fmt::format(", last status 0x{:02x}", static_cast<int>(s->status));
    done(Error(Errc::timeout, fmt::format("the INS was not {} within {:.0f} s ({}); is it "
                                          "powered and on the bus?",
                                          what, timeout.count(), detail)));
    return true;
  });
}

void InsMachine::start(bool aligned, Seconds timeout, Answer done) {
  if (known_off()) {
    done(Error(Errc::failed, "the INS is powered off: switch it on first (rigctl power on)"));
    return;
  }
  options_.event("ins",
                 aligned ? "starting the INS (NMT start), waiting until it is aligned"
                         : "starting the INS (NMT start)",
                 Severity::info);
  if (ins_.node_state() != ins::NodeState::operational) ins_.nmt(ins::NmtCommand::start);
  wait(aligned ? procedure::InsCondition::aligned : procedure::InsCondition::operational, timeout,
       std::move(done));
}

void InsMachine::stop(Answer done) {
  options_.event("ins", "stopping the INS's attitude stream (NMT enter pre-operational)",
                 Severity::info);
  ins_.nmt(ins::NmtCommand::pre_operational);
  // Answered once its heartbeat says pre-operational, so that a status after it is true.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  poll(std::chrono::milliseconds(20), [this, deadline, done = std::move(done)] {
    const auto state = ins_.node_state();
    if (state == ins::NodeState::pre_operational) {
      done(ok());
      return true;
    }
    if (std::chrono::steady_clock::now() <= deadline) return false;
    done(Error(Errc::timeout, "the INS did not report pre-operational within 5 s (node state " +
                                  ins::describe(state) + "); check its power and the CAN link"));
    return true;
  });
}

void InsMachine::wait_boot(std::uint64_t boots_before, Seconds timeout, Answer done) {
  const auto deadline = std::chrono::steady_clock::now() + to_steady(timeout);
  poll(std::chrono::milliseconds(20), [this, boots_before, deadline, timeout,
                                       done = std::move(done)] {
    if (boot_ups_ > boots_before) {
      done(ok());
      return true;
    }
    if (std::chrono::steady_clock::now() <= deadline) return false;
    done(Error(Errc::timeout, fmt::format("no boot-up from the INS within {:.0f} s after power on",
                                          timeout.count())));
    return true;
  });
}

}  // namespace rig::daemon
