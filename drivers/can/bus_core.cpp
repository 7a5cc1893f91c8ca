#include "drivers/can/bus_core.hpp"

#include <algorithm>
#include <cstdio>

namespace rig::can {

bool passes_filters(const Frame& frame, const std::vector<Filter>& filters) {
  if (filters.empty() || frame.error) return true;
  return std::any_of(filters.begin(), filters.end(), [&](const Filter& f) {
    return f.extended == frame.extended && (frame.id & f.mask) == (f.id & f.mask);
  });
}

ListenerId BusDelivery::add_listener(Listener listener) {
  const ListenerId id = next_id_++;
  auto next = std::make_shared<Listeners>(*listeners_);
  next->emplace_back(id, std::make_shared<Listener>(std::move(listener)));
  listeners_ = std::move(next);
  return id;
}

ListenerId BusDelivery::add_event_listener(EventListener listener) {
  const ListenerId id = next_id_++;
  event_listeners_.emplace_back(id, std::make_shared<EventListener>(std::move(listener)));
  return id;
}

void BusDelivery::remove_listener(ListenerId id) {
  auto next = std::make_shared<Listeners>(*listeners_);
  std::erase_if(*next, [id](const auto& p) { return p.first == id; });
  listeners_ = std::move(next);
  std::erase_if(event_listeners_, [id](const auto& p) { return p.first == id; });
}

void BusDelivery::call_listeners(const Frame& frame, TimePoint t, Direction d) {
  const auto snapshot = listeners_;
  for (const auto& [id, fn] : *snapshot)
    (*fn)(frame, t, d);
}

bool BusDelivery::deliver_rx(const Frame& frame, TimePoint t) {
  if (!passes_filters(frame, filters_)) return false;
  if (frame.error) {
    ++counters_.error_frames;
    call_listeners(frame, t, Direction::rx);
    emit(
        BusEvent::Kind::error_frame, "error frame received (class bits 0x" + [&] {
          char buf[16];
          std::snprintf(buf, sizeof buf, "%X", static_cast<unsigned>(frame.id));
          return std::string(buf);
        }() + ")");
    return true;
  }
  ++counters_.rx_frames;
  call_listeners(frame, t, Direction::rx);
  return true;
}

void BusDelivery::deliver_tx(const Frame& frame, TimePoint t) {
  ++counters_.tx_frames;
  call_listeners(frame, t, Direction::tx);
}

void BusDelivery::emit(BusEvent::Kind kind, std::string message) {
  const BusEvent event{kind, std::move(message)};
  const auto snapshot = event_listeners_;
  for (const auto& [id, fn] : snapshot)
    (*fn)(event);
}

BusCore::BusCore(std::shared_ptr<BusBackend> backend) : backend_(std::move(backend)) {}

BusCore::~BusCore() {
  backend_->close();
}

std::string BusCore::name() const {
  return backend_->name();
}
void BusCore::open(std::function<void(Result<void>)> done) {
  backend_->open(std::move(done));
}
void BusCore::close() {
  backend_->close();
}
bool BusCore::is_open() const {
  return backend_->is_open();
}
void BusCore::send(const Frame& frame) {
  backend_->send(frame);
}
void BusCore::set_filters(std::vector<Filter> filters) {
  backend_->delivery().set_filters(std::move(filters));
  backend_->filters_changed();
}
ListenerId BusCore::add_listener(Listener listener) {
  return backend_->delivery().add_listener(std::move(listener));
}
ListenerId BusCore::add_event_listener(EventListener listener) {
  return backend_->delivery().add_event_listener(std::move(listener));
}
void BusCore::remove_listener(ListenerId id) {
  backend_->delivery().remove_listener(id);
}
BusCounters BusCore::counters() const {
  return backend_->delivery().counters();
}

}  // namespace rig::can
