#include "sim/can/virtual_bus.hpp"

#include <algorithm>
#include <boost/asio/post.hpp>
#include <boost/asio/steady_timer.hpp>
#include <mutex>
#include <random>

#include "drivers/can/bus_core.hpp"

namespace rig::sim {

namespace asio = boost::asio;
using rig::can::BusEvent;
using rig::can::Frame;

namespace {

struct PortState {
  std::uint64_t number = 0;
  std::string name;
  std::string label;
  bool open = false;
  rig::can::BusCore core;
};

}  // namespace

struct VirtualBus::Hub : std::enable_shared_from_this<VirtualBus::Hub> {
  explicit Hub(asio::any_io_executor ex, std::uint64_t seed) : executor(std::move(ex)), rng(seed) {}

  asio::any_io_executor executor;
  mutable std::mutex mutex;
  std::mt19937_64 rng;
  HubFaults faults;
  HubCounters counters;
  std::vector<std::shared_ptr<PortState>> ports;
  std::vector<std::weak_ptr<asio::steady_timer>> timers;
  std::uint64_t next_number = 1;

  double uniform() { return std::uniform_real_distribution<double>(0.0, 1.0)(rng); }

  // Runs on the executor: hands `frame` to every open port except `sender`.
  void deliver(std::uint64_t sender, const Frame& frame) {
    std::vector<std::shared_ptr<PortState>> receivers;
    {
      std::lock_guard lock(mutex);
      for (const auto& p : ports)
        if (p->open && p->number != sender) receivers.push_back(p);
      counters.deliveries += receivers.size();
    }
    const auto now = std::chrono::system_clock::now();
    for (const auto& p : receivers)
      if (p->open) p->core.deliver_rx(frame, now);
  }

  // Runs on the executor (from a port's send or inject): applies the faults and schedules
  // the deliveries.
  void route(std::uint64_t sender, const std::string& label, Frame frame) {
    bool dropped = false;
    std::chrono::milliseconds delay{0};
    {
      std::lock_guard lock(mutex);
      ++counters.frames;
      if (faults.drop_scope.matches(label, frame)) {
        if (faults.drop_remaining > 0) {
          --faults.drop_remaining;
          dropped = true;
        } else if (faults.drop_probability > 0 && uniform() < faults.drop_probability) {
          dropped = true;
        }
      }
      if (dropped) {
        ++counters.dropped;
        return;
      }
      if (frame.len > 0 && !frame.error && faults.corrupt_probability > 0 &&
          faults.corrupt_scope.matches(label, frame) && uniform() < faults.corrupt_probability) {
        const auto index = std::uniform_int_distribution<int>(0, frame.len - 1)(rng);
        const auto mask = std::uniform_int_distribution<int>(1, 255)(rng);
        frame.data[index] ^= static_cast<std::uint8_t>(mask);
        ++counters.corrupted;
      }
      if (faults.delay.count() > 0 && faults.delay_scope.matches(label, frame)) {
        delay = faults.delay;
        ++counters.delayed;
      }
    }
    std::weak_ptr<Hub> weak = shared_from_this();
    if (delay.count() == 0) {
      asio::post(executor, [weak, sender, frame] {
        if (auto hub = weak.lock()) hub->deliver(sender, frame);
      });
      return;
    }
    auto timer = std::make_shared<asio::steady_timer>(executor, delay);
    {
      std::lock_guard lock(mutex);
      std::erase_if(timers, [](const auto& w) { return w.expired(); });
      timers.push_back(timer);
    }
    timer->async_wait([weak, sender, frame, timer](const boost::system::error_code& ec) {
      if (ec) return;
      if (auto hub = weak.lock()) hub->deliver(sender, frame);
    });
  }

  void detach(std::uint64_t number) {
    std::lock_guard lock(mutex);
    std::erase_if(ports, [number](const auto& p) { return p->number == number; });
  }
};

namespace {

class VirtualPort final : public rig::can::CanBus {
 public:
  VirtualPort(std::shared_ptr<VirtualBus::Hub> hub, std::shared_ptr<PortState> state)
      : hub_(hub), executor_(hub->executor), state_(std::move(state)) {}
  ~VirtualPort() override {
    state_->open = false;
    if (auto hub = hub_.lock()) hub->detach(state_->number);
  }

  std::string name() const override { return state_->name; }

  void open(std::function<void(Result<void>)> done) override {
    Result<void> result = rig::ok();
    if (hub_.expired())
      result = Error(Errc::disconnected, "virtual bus port '" + state_->label +
                                             "' outlived its bus; attach a new port");
    else
      state_->open = true;
    asio::post(executor_, [done = std::move(done), result] { done(result); });
  }

  void close() override { state_->open = false; }
  bool is_open() const override { return state_->open; }

  void send(const Frame& frame) override {
    auto hub = hub_.lock();
    if (!state_->open || !hub) {
      ++state_->core.counters().tx_dropped;
      std::weak_ptr<PortState> weak = state_;
      asio::post(executor_, [weak] {
        if (auto s = weak.lock())
          s->core.emit(BusEvent::Kind::link_down, "frame not sent: virtual bus port '" + s->label +
                                                      "' is not open; call open() first");
      });
      return;
    }
    std::weak_ptr<PortState> weak = state_;
    asio::post(executor_, [weak, frame] {
      if (auto s = weak.lock(); s && s->open)
        s->core.deliver_tx(frame, std::chrono::system_clock::now());
    });
    hub->route(state_->number, state_->label, frame);
  }

  void set_filters(std::vector<rig::can::Filter> filters) override {
    state_->core.set_filters(std::move(filters));
  }
  rig::can::ListenerId add_listener(rig::can::Listener l) override {
    return state_->core.add_listener(std::move(l));
  }
  rig::can::ListenerId add_event_listener(rig::can::EventListener l) override {
    return state_->core.add_event_listener(std::move(l));
  }
  void remove_listener(rig::can::ListenerId id) override { state_->core.remove_listener(id); }
  rig::can::BusCounters counters() const override { return state_->core.counters(); }

 private:
  std::weak_ptr<VirtualBus::Hub> hub_;
  asio::any_io_executor executor_;
  std::shared_ptr<PortState> state_;
};

}  // namespace

VirtualBus::VirtualBus(asio::any_io_executor executor, std::uint64_t seed)
    : hub_(std::make_shared<Hub>(std::move(executor), seed)) {}

VirtualBus::~VirtualBus() {
  std::lock_guard lock(hub_->mutex);
  for (auto& w : hub_->timers)
    if (auto t = w.lock()) t->cancel();
  for (auto& p : hub_->ports)
    p->open = false;
}

std::unique_ptr<rig::can::CanBus> VirtualBus::attach(std::string name, std::string label) {
  auto state = std::make_shared<PortState>();
  {
    std::lock_guard lock(hub_->mutex);
    state->number = hub_->next_number++;
    state->name = std::move(name);
    state->label = label.empty() ? "port" + std::to_string(state->number) : std::move(label);
    hub_->ports.push_back(state);
  }
  return std::make_unique<VirtualPort>(hub_, state);
}

void VirtualBus::inject(const rig::can::Frame& frame) {
  std::weak_ptr<Hub> weak = hub_;
  asio::post(hub_->executor, [weak, frame] {
    if (auto hub = weak.lock()) hub->route(0, "inject", frame);
  });
}

void VirtualBus::drop_probability(double p, FaultScope scope) {
  std::lock_guard lock(hub_->mutex);
  hub_->faults.drop_probability = std::clamp(p, 0.0, 1.0);
  hub_->faults.drop_scope = std::move(scope);
}

void VirtualBus::drop_next(std::uint64_t n, FaultScope scope) {
  std::lock_guard lock(hub_->mutex);
  hub_->faults.drop_remaining = n;
  hub_->faults.drop_scope = std::move(scope);
}

void VirtualBus::clear_drop() {
  std::lock_guard lock(hub_->mutex);
  hub_->faults.drop_probability = 0;
  hub_->faults.drop_remaining = 0;
  hub_->faults.drop_scope = {};
}

void VirtualBus::delay(std::chrono::milliseconds d, FaultScope scope) {
  std::lock_guard lock(hub_->mutex);
  hub_->faults.delay = std::max(d, std::chrono::milliseconds(0));
  hub_->faults.delay_scope = std::move(scope);
}

void VirtualBus::clear_delay() {
  std::lock_guard lock(hub_->mutex);
  hub_->faults.delay = std::chrono::milliseconds(0);
  hub_->faults.delay_scope = {};
}

void VirtualBus::corrupt(double p, FaultScope scope) {
  std::lock_guard lock(hub_->mutex);
  hub_->faults.corrupt_probability = std::clamp(p, 0.0, 1.0);
  hub_->faults.corrupt_scope = std::move(scope);
}

void VirtualBus::clear_corrupt() {
  std::lock_guard lock(hub_->mutex);
  hub_->faults.corrupt_probability = 0;
  hub_->faults.corrupt_scope = {};
}

void VirtualBus::clear_faults() {
  clear_drop();
  clear_delay();
  clear_corrupt();
}

HubFaults VirtualBus::faults() const {
  std::lock_guard lock(hub_->mutex);
  return hub_->faults;
}

HubCounters VirtualBus::counters() const {
  std::lock_guard lock(hub_->mutex);
  return hub_->counters;
}

std::vector<std::string> VirtualBus::port_labels() const {
  std::lock_guard lock(hub_->mutex);
  std::vector<std::string> labels;
  for (const auto& p : hub_->ports)
    labels.push_back(p->label);
  return labels;
}

}  // namespace rig::sim
