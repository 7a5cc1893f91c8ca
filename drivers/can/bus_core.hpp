#pragma once
// `BusCore`: the CanBus that every backend fills in, the way libmodbus's generic `modbus_t` holds
// what all transports share and calls a `modbus_backend_t` table that each backend (TCP, RTU)
// fills in. BusCore owns the shared half of the CanBus interface, once for every backend: the
// frame and event listeners, the receive filters and the counters (`BusDelivery`). A backend
// supplies only its transport primitives (`BusBackend`: name, open, close, is_open, send, and,
// where the transport filters by itself, filters_changed) and feeds what its transport sees into
// its `delivery()`. No backend re-implements or forwards the listener, filter or counter calls.
//
// The backend lives in a shared_ptr: its transport's callbacks hold it (and its delivery) after
// the bus is gone, and return on their own (a backend's generation check). The bus closes its
// backend when it is destroyed.
//
// Not thread-safe: like the backend, it lives on one executor's thread.
//
// Rules BusDelivery implements (the same for every backend):
//   - Receive filters apply to received frames only; frames this bus sent are always reported as
//     `Direction::tx`. An error frame passes every filter.
//   - An error frame is delivered to the frame listeners (with `Frame::error` set), counted in
//     `error_frames` (not in `rx_frames`) and reported as a `BusEvent::error_frame`.
//   - A listener may add or remove listeners from inside its callback; the change takes effect
//     from the next frame.
//
// Worked example (a backend; SocketCanBus, SocketcandBus and the simulator's VirtualBus ports
// are built this way):
//
//   struct LoopBackend final : BusBackend {           // sends come back as received frames
//     bool up = false;
//     std::string name() const override { return "loop0"; }
//     void open(std::function<void(Result<void>)> done) override { up = true; done(rig::ok()); }
//     void close() override { up = false; }
//     bool is_open() const override { return up; }
//     void send(const Frame& f) override {
//       delivery().deliver_tx(f, std::chrono::system_clock::now());
//       delivery().deliver_rx(f, std::chrono::system_clock::now());
//     }
//   };
//   class LoopBus final : public BusCore {
//    public:
//     LoopBus() : BusCore(std::make_shared<LoopBackend>()) {}
//   };
//   LoopBus bus;
//   bus.set_filters({{.id = 0x190, .mask = 0x7FF}});
//   bus.add_listener([](const Frame& f, TimePoint, Direction d) { ... });
//   bus.send(Frame::standard(0x190, {1}));  // the listener sees it as tx, then as rx
//   bus.send(Frame::standard(0x191, {1}));  // as tx only: the filter keeps the rx out
//   bus.counters().rx_frames;               // 1
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "drivers/can/can_bus.hpp"

namespace rig::can {

/// True when `frame` passes `filters` (see `Filter`; an empty list passes everything).
bool passes_filters(const Frame& frame, const std::vector<Filter>& filters);

/// Where a backend hands what its transport saw: frames to the listeners through the filters,
/// events to the event listeners, and the counters.
class BusDelivery {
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

/// What a backend fills in: the transport calls (CanTransport, whose contracts are
/// can_bus.hpp's), and the delivery its transport feeds.
class BusBackend : public CanTransport {
 public:
  /// The receive filters changed (`delivery().filters()`): a transport that filters by itself
  /// (the kernel's CAN_RAW_FILTER) installs them. The delivery applies them in any case.
  virtual void filters_changed() {}

  BusDelivery& delivery() { return delivery_; }
  const BusDelivery& delivery() const { return delivery_; }

 private:
  BusDelivery delivery_;
};

/// The CanBus of a backend: the transport calls go to the backend, the rest is the delivery's.
class BusCore : public CanBus {
 public:
  ~BusCore() override;
  BusCore(const BusCore&) = delete;
  BusCore& operator=(const BusCore&) = delete;

  std::string name() const final;
  void open(std::function<void(Result<void>)> done) final;
  void close() final;
  bool is_open() const final;
  void send(const Frame& frame) final;
  void set_filters(std::vector<Filter> filters) final;
  ListenerId add_listener(Listener listener) final;
  ListenerId add_event_listener(EventListener listener) final;
  void remove_listener(ListenerId id) final;
  BusCounters counters() const final;

 protected:
  explicit BusCore(std::shared_ptr<BusBackend> backend);
  BusBackend& backend() const { return *backend_; }

 private:
  std::shared_ptr<BusBackend> backend_;
};

}  // namespace rig::can
