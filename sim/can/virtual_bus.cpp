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

// A port's backend (drivers/can/bus_core.hpp): the hub routes its sends and delivers into it.
struct PortState final : rig::can::BusBackend, std::enable_shared_from_this<PortState> {
  std::uint64_t number = 0;
  std::string port_name;
  std::string label;
  bool opened = false;
  std::weak_ptr<VirtualBus::Hub> hub;
  asio::any_io_executor executor;

  std::string name() const override { return port_name; }
  void open(std::function<void(Result<void>)> done) override;
  void close() override { opened = false; }
  bool is_open() const override { return opened; }
  void send(const Frame& frame) override;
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
        if (p->opened && p->number != sender) receivers.push_back(p);
      counters.deliveries += receivers.size();
    }
    const auto now = std::chrono::system_clock::now();
    for (const auto& p : receivers)
      if (p->opened) p->delivery().deliver_rx(frame, now);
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

void PortState::open(std::function<void(Result<void>)> done) {
  Result<void> result = rig::ok();
  if (hub.expired())
    result = Error(Errc::disconnected,
                   "virtual bus port '" + label + "' outlived its bus; attach a new port");
  else
    opened = true;
  asio::post(executor, [done = std::move(done), result] { done(result); });
}

void PortState::send(const Frame& frame) {
  auto h = hub.lock();
  std::weak_ptr<PortState> weak = shared_from_this();
  if (!opened || !h) {
    ++delivery().counters().tx_dropped;
    asio::post(executor, [weak] {
      if (auto s = weak.lock())
        s->delivery().emit(
            BusEvent::Kind::link_down,
            "frame not sent: virtual bus port '" + s->label + "' is not open; call open() first");
    });
    return;
  }
  asio::post(executor, [weak, frame] {
    if (auto s = weak.lock(); s && s->opened)
      s->delivery().deliver_tx(frame, std::chrono::system_clock::now());
  });
  h->route(number, label, frame);
}

// A port: its backend is the PortState the hub keeps; it leaves the hub when destroyed.
class VirtualPort final : public rig::can::BusCore {
 public:
  explicit VirtualPort(std::shared_ptr<PortState> state)
      : BusCore(state), state_(std::move(state)) {}
  ~VirtualPort() override {
    close();
    if (auto hub = state_->hub.lock()) hub->detach(state_->number);
  }

 private:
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
    p->opened = false;
}

std::unique_ptr<rig::can::CanBus> VirtualBus::attach(std::string name, std::string label) {
  auto state = std::make_shared<PortState>();
  state->hub = hub_;
  state->executor = hub_->executor;
  {
    std::lock_guard lock(hub_->mutex);
    state->number = hub_->next_number++;
    state->port_name = std::move(name);
    state->label = label.empty() ? "port" + std::to_string(state->number) : std::move(label);
    hub_->ports.push_back(state);
  }
  return std::make_unique<VirtualPort>(state);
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
