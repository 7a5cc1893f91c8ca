#pragma once
// The simulator's CAN bus: an in-process hub on an Asio executor. Every `attach()` returns a port
// that implements `rig::can::CanBus`; a frame sent by one port reaches every OTHER open port
// (`Direction::rx`), and the sender's own listeners see it as `Direction::tx`. Delivery is always
// asynchronous (posted to the executor, never from inside `send()`), in the order frames were
// sent, unless a delay fault holds some of them back.
//
// Bus-level fault injection (what a flaky cable, a babbling node or a loaded bus would do):
//   - drop:    each matching frame is lost with a probability, and/or the next N matching frames
//              are lost. A dropped frame still counts as sent by its sender (it reached the wire).
//   - delay:   matching frames reach the other ports only after a delay.
//   - corrupt: matching frames have one data byte XORed with a random non-zero mask, with a
//              probability (a frame with no data is never corrupted).
// Each fault has a `FaultScope`: only frames from one port (by label), and/or only frames whose
// id lies in [id_min, id_max]. Each fault is cleared on its own or all at once.
// The RNG is seeded (constructor), so a run is deterministic for a given seed and sequence of
// frames.
//
// Threading: ports, delivery and the timers live on the executor given to the constructor; use the
// ports from that executor's thread (the CanBus contract). The fault API and `counters()` lock a
// mutex and may be called from any thread (the control interface, a test).
//
// Lifetime: the hub must outlive its ports' use, but either may be destroyed first safely: a port
// that is destroyed detaches itself; a port whose hub is gone reports its sends as dropped.
//
// Worked example:
//
//   asio::io_context io;
//   rig::sim::VirtualBus bus(io.get_executor(), /*seed=*/42);
//   auto ins = bus.attach("vcan0", "ins");       // the simulated INS's port
//   auto rig = bus.attach();                      // "vcan0", label "port2"
//   rig->add_listener([](const rig::can::Frame& f, rig::can::TimePoint, rig::can::Direction d) {
//     // d == rx: f came from the INS (or any other port)
//   });
//   ins->open([](rig::Result<void>) {});
//   rig->open([](rig::Result<void>) {});
//   bus.drop_next(3, {.port = "ins", .id_min = 0x180, .id_max = 0x4FF});  // lose 3 PDO frames
//   bus.delay(std::chrono::milliseconds(20));                           // everything 20 ms late
//   ins->send(rig::can::Frame::standard(0x190, {1, 2, 3, 4, 5, 6, 7, 8}));  // dropped (1 of 3)
//   bus.clear_faults();
//   io.run();
#include <boost/asio/any_io_executor.hpp>
#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "drivers/can/can_bus.hpp"

namespace rig::sim {

/// Which frames a fault applies to. The default (no port, full id range) matches every frame.
struct FaultScope {
  std::optional<std::string> port{};  ///< only frames sent by the port with this label
  std::uint32_t id_min = 0;
  std::uint32_t id_max = 0x1FFFFFFF;

  bool matches(const std::string& sender_label, const rig::can::Frame& frame) const {
    return (!port || *port == sender_label) && frame.id >= id_min && frame.id <= id_max;
  }
};

/// What the hub did with the frames it carried.
struct HubCounters {
  std::uint64_t frames = 0;      ///< frames sent onto the bus by any port (or injected)
  std::uint64_t deliveries = 0;  ///< frame copies handed to receiving ports
  std::uint64_t dropped = 0;     ///< frames lost to the drop fault
  std::uint64_t delayed = 0;     ///< frames held back by the delay fault
  std::uint64_t corrupted = 0;   ///< frames altered by the corrupt fault
};

/// The fault settings currently active, for the simulator's `state`/`truth` reports.
struct HubFaults {
  double drop_probability = 0;
  std::uint64_t drop_remaining = 0;
  FaultScope drop_scope;
  std::chrono::milliseconds delay{0};
  FaultScope delay_scope;
  double corrupt_probability = 0;
  FaultScope corrupt_scope;
};

class VirtualBus {
 public:
  /// `seed` seeds the fault RNG.
  explicit VirtualBus(boost::asio::any_io_executor executor, std::uint64_t seed = 1);
  ~VirtualBus();
  VirtualBus(const VirtualBus&) = delete;
  VirtualBus& operator=(const VirtualBus&) = delete;

  /// A new port on the bus, closed until its `open()`. `name` is what `CanBus::name()` reports
  /// (the interface name in candump logs); `label` identifies the port in fault scopes and
  /// messages (default "port<N>", N counting from 1 per hub).
  ///   auto p = bus.attach();                 // name "vcan0", label "port1"
  ///   auto q = bus.attach("vcan0", "ins");   // label "ins"
  std::unique_ptr<rig::can::CanBus> attach(std::string name = "vcan0", std::string label = {});

  /// Puts a frame on the bus as if from a node outside the simulator: every open port gets it as
  /// rx (for example an error frame: `Frame f; f.error = true; f.id = 0x004; bus.inject(f);`).
  /// Faults apply with sender label "inject".
  void inject(const rig::can::Frame& frame);

  /// Drop each matching frame with probability p in [0, 1] (0 disables).
  ///   bus.drop_probability(0.1);                                  // lose 10 % of all frames
  void drop_probability(double p, FaultScope scope = {});
  /// Drop the next n matching frames.  `bus.drop_next(4, {.id_min = 0x190, .id_max = 0x190});`
  void drop_next(std::uint64_t n, FaultScope scope = {});
  void clear_drop();
  /// Deliver matching frames `d` late (0 disables).  `bus.delay(std::chrono::milliseconds(50));`
  void delay(std::chrono::milliseconds d, FaultScope scope = {});
  void clear_delay();
  /// Flip one data byte of each matching frame with probability p.  `bus.corrupt(1.0, {.port =
  /// "ins"});` corrupts every data frame the INS sends.
  void corrupt(double p, FaultScope scope = {});
  void clear_corrupt();
  /// Clears drop, delay and corrupt.
  void clear_faults();

  HubFaults faults() const;
  HubCounters counters() const;
  /// Labels of the ports attached now, in attach order.
  std::vector<std::string> port_labels() const;

  struct Hub;  // implementation, shared with the ports

 private:
  std::shared_ptr<Hub> hub_;
};

}  // namespace rig::sim
