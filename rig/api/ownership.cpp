#include "rig/api/ownership.hpp"

#include <fmt/format.h>

#include <ctime>

#include "rig/base/time_text.hpp"

namespace rig::api {

std::string ClientInfo::describe() const {
  if (!address.empty())
    return fmt::format("client {} ({}, {})", id, name.empty() ? "unnamed" : name, address);
  return fmt::format("client {} ({}, pid {}, uid {})", id, name.empty() ? "unnamed" : name, pid,
                     uid);
}

namespace {

std::string clock_time(std::chrono::system_clock::time_point t) {
  return rig::time_text(std::chrono::system_clock::to_time_t(t), "%H:%M:%S", rig::Clock::local);
}

}  // namespace

Result<void> Ownership::claim(const ClientInfo& client) {
  if (!owner_) {
    owner_ = Owner{client, std::chrono::system_clock::now()};
    return ok();
  }
  if (owner_->client.id == client.id) return ok();
  return Error(Code::busy, busy_message());
}

bool Ownership::release(std::uint64_t client_id) {
  if (!owned_by(client_id)) return false;
  owner_.reset();
  return true;
}

void Ownership::rename(std::uint64_t client_id, const std::string& name) {
  if (owned_by(client_id)) owner_->client.name = name;
}

json Ownership::to_json() const {
  if (!owner_) return nullptr;
  const auto& c = owner_->client;
  return json{{"client", c.id},
              {"name", c.name},
              {"pid", c.pid},
              {"uid", c.uid},
              {"since", clock_time(owner_->since)}};
}

std::string Ownership::busy_message() const {
  if (!owner_) return {};
  return fmt::format(
      "busy, owned by {} since {}; it must release or disconnect (a rigctl command "
      "releases when it ends; a script calls release)",
      owner_->client.describe(), clock_time(owner_->since));
}

}  // namespace rig::api
