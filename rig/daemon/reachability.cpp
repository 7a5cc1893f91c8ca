#include "rig/daemon/reachability.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "rig/session/session.hpp"

namespace rig::daemon {

std::optional<std::string> Reachability::failed(const std::string& device, const std::string& error,
                                                const std::string& check) {
  const bool first = !since_;
  if (first) since_ = std::chrono::system_clock::now();
  const bool changed = error_ != error;
  error_ = error;
  if (first)
    return fmt::format("{} unreachable: {}; check {} (rigd keeps retrying)", device, error, check);
  if (changed) spdlog::debug("{} still unreachable: {}", device, error);
  return std::nullopt;
}

void Reachability::lost(const std::string& error) {
  if (!since_) since_ = std::chrono::system_clock::now();
  error_ = error;
}

std::string Reachability::reached(const std::string& message) {
  std::string out =
      since_ ? fmt::format("{} (unreachable since {})", message, iso_time(*since_)) : message;
  clear();
  return out;
}

nlohmann::json Reachability::to_json() const {
  if (!since_) return nullptr;
  return {
      {"since", iso_time(*since_)},
      {"for_s", std::chrono::duration<double>(std::chrono::system_clock::now() - *since_).count()},
      {"error", error_}};
}

}  // namespace rig::daemon
