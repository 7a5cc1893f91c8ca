#pragma once
// The time the simulated table and relay run on. Physics is integrated up to `now()` whenever it
// is read or commanded, so a test can drive it with a `ManualClock` and need no sleeps.
//
// Worked example:
//
//   rig::sim::ManualClock clock;
//   rig::sim::SimTable table(config, clock);
//   table.write_drives_enable(true);
//   clock.advance(std::chrono::seconds(2));   // two seconds of motion, integrated on next read
//   auto s = table.snapshot();
#include <chrono>
#include <mutex>

namespace rig::sim {

class SimClock {
 public:
  using time_point = std::chrono::steady_clock::time_point;
  using duration = std::chrono::steady_clock::duration;
  virtual ~SimClock() = default;
  virtual time_point now() const = 0;
};

/// Real time (std::chrono::steady_clock), for rig-sim and the end-to-end tests.
class SteadyClock final : public SimClock {
 public:
  time_point now() const override { return std::chrono::steady_clock::now(); }
  static SteadyClock& instance() {
    static SteadyClock clock;
    return clock;
  }
};

/// Time that moves only when told to. Thread-safe.
class ManualClock final : public SimClock {
 public:
  explicit ManualClock(time_point start = time_point{} + std::chrono::hours(1)) : now_(start) {}
  time_point now() const override {
    std::lock_guard lock(mutex_);
    return now_;
  }
  void advance(std::chrono::steady_clock::duration d) {
    std::lock_guard lock(mutex_);
    now_ += d;
  }

 private:
  mutable std::mutex mutex_;
  time_point now_;
};

}  // namespace rig::sim
