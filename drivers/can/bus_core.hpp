#pragma once
// The bookkeeping every CanBus backend shares: listeners, event listeners, receive filters and
// counters. A backend owns one `BusCore` and forwards the listener/filter/counter part of the
// CanBus interface to it; its transport code calls `deliver_rx`, `deliver_tx` and `emit`.
//
// Not thread-safe: like the backend, it lives on one executor's thread.
//
// Rules it implements (the same for every backend):
//   - Receive filters apply to received frames only; frames this bus sent are always reported as
//     `Direction::tx`. An error frame passes every filter.
//   - An error frame is delivered to the frame listeners (with `Frame::error` set), counted in
//     `error_frames` (not in `rx_frames`) and reported as a `BusEvent::error_frame`.
//   - A listener may add or remove listeners from inside its callback; the change takes effect
//     from the next frame.
//
// Worked example (inside a backend):
//
//   BusCore core;
//   auto id = core.add_listener([](const Frame& f, TimePoint, Direction d) { ... });
//   core.set_filters({{.id = 0x190, .mask = 0x7FF}});
//   core.deliver_rx(Frame::standard(0x190, {1}), std::chrono::system_clock::now());  // delivered
//   core.deliver_rx(Frame::standard(0x191, {1}), std::chrono::system_clock::now());  // filtered
//   core.counters().rx_frames;  // 1
#include <memory>
#include <utility>
#include <vector>

#include "drivers/can/can_bus.hpp"

namespace rig::can {

/// True when `frame` passes `filters` (see `Filter`; an empty list passes everything).
bool passes_filters(const Frame& frame, const std::vector<Filter>& filters);

class BusCore {
 public:
  ListenerId add_listener(Listener listener);
  ListenerId add_event_listener(EventListener listener);
  void remove_listener(ListenerId id);
  void set_filters(std::vector<Filter> filters) { filters_ = std::move(filters); }
  const std::vector<Filter>& filters() const { return filters_; }

  /// A frame arrived: counts it and hands it to the listeners if it passes the filters.
  /// Returns false when the filters rejected it.
  bool deliver_rx(const Frame& frame, TimePoint t);
  /// This bus handed `frame` to its transport: counts it and reports it as `Direction::tx`.
  void deliver_tx(const Frame& frame, TimePoint t);
  /// Reports an event to the event listeners.
  void emit(BusEvent::Kind kind, std::string message);

  BusCounters& counters() { return counters_; }
  const BusCounters& counters() const { return counters_; }

 private:
  void call_listeners(const Frame& frame, TimePoint t, Direction d);

  // Copy on write: a frame holds the list it started with (no copy per frame), and a listener
  // that adds or removes listeners replaces the list for the next frame.
  using Listeners = std::vector<std::pair<ListenerId, std::shared_ptr<Listener>>>;
  std::shared_ptr<const Listeners> listeners_ = std::make_shared<Listeners>();
  std::vector<std::pair<ListenerId, std::shared_ptr<EventListener>>> event_listeners_;
  std::vector<Filter> filters_;
  BusCounters counters_;
  ListenerId next_id_ = 1;
};

}  // namespace rig::can
