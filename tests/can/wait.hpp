#pragma once
// Test helper: run an io_context until a condition holds or a deadline passes (no fixed sleeps).
#include <boost/asio/io_context.hpp>
#include <chrono>
#include <functional>

namespace rig::test {

/// Runs `io` one handler at a time until `done()` is true; false if `timeout` passed first.
inline bool run_until(boost::asio::io_context& io, const std::function<bool()>& done,
                      std::chrono::milliseconds timeout = std::chrono::milliseconds(5000)) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!done()) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    if (io.stopped()) io.restart();
    io.run_one_for(std::chrono::milliseconds(10));
  }
  return true;
}

}  // namespace rig::test
