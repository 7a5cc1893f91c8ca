#pragma once
// Test fixture: the rig's port and a node's port on one in-process VirtualBus ("vcan0"), run by
// one io_context until a condition holds or a deadline passes (no fixed sleeps).
//
//   class InsSim : public rig::test::OnVirtualBus {};
//   TEST_F(InsSim, Reads) {
//     auto r = wait<std::uint32_t>([&](auto done) { ins->sdo_upload(0x1018, 1, done); });
//     auto [stored, took] = timed<void>([&](auto done) { ins->store(done); });
//   }
#include <gtest/gtest.h>

#include <boost/asio/io_context.hpp>
#include <chrono>
#include <memory>
#include <optional>
#include <utility>

#include "rig/base/result.hpp"
#include "sim/can/virtual_bus.hpp"
#include "tests/can/wait.hpp"

namespace rig::test {

class OnVirtualBus : public ::testing::Test {
 protected:
  /// `seed` seeds the bus; `node` names the node's port (the rig's is "rig").
  explicit OnVirtualBus(std::uint64_t seed = 1, const char* node = "ins")
      : hub(io.get_executor(), seed),
        ins_port(hub.attach("vcan0", node)),
        rig_port(hub.attach("vcan0", "rig")) {}

  boost::asio::io_context io;
  rig::sim::VirtualBus hub;
  std::unique_ptr<rig::can::CanBus> ins_port;
  std::unique_ptr<rig::can::CanBus> rig_port;

  /// Runs the loop until `pred()` holds; false if `deadline` passed first.
  template <class Pred>
  bool run_until(Pred pred, std::chrono::milliseconds deadline) {
    return rig::test::run_until(io, pred, deadline);
  }

  /// Starts `op(done)` and runs the loop until `done` got its result, with the time that took;
  /// an error when `deadline` passed first.
  template <class T, class Op>
  std::pair<rig::Result<T>, std::chrono::steady_clock::duration> timed(
      Op op, std::chrono::milliseconds deadline = std::chrono::seconds(3)) {
    std::optional<rig::Result<T>> result;
    const auto t0 = std::chrono::steady_clock::now();
    op([&](rig::Result<T> r) { result.emplace(std::move(r)); });
    if (!run_until([&] { return result.has_value(); }, deadline))
      return {rig::Error(rig::Errc::failed, "test: the operation did not complete in time"),
              deadline};
    return {std::move(*result), std::chrono::steady_clock::now() - t0};
  }

  /// timed() without the time.
  template <class T, class Op>
  rig::Result<T> wait(Op op, std::chrono::milliseconds deadline = std::chrono::seconds(3)) {
    return timed<T>(std::move(op), deadline).first;
  }
};

}  // namespace rig::test
