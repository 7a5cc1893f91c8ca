#pragma once
// Motion ownership (API.md): the first client that calls a motion method owns motion until it
// calls `release` or disconnects; every other client's motion call gets 1001 with a message
// naming the owner. `table.stop` and `procedure.abort` never ask (safety first), and reads are
// open to everyone. The server holds one `Ownership` and checks it in
// `Server::register_motion_method`; the daemon may also consult it (status: owner).
//
// Worked example:
//
//   api::Ownership own;
//   own.claim(alice);              // ok: alice (client 3) owns motion now
//   own.claim(alice);              // ok again: she already owns it
//   auto r = own.claim(bob);       // error 1001: "busy, owned by client 3 (rigctl, pid 1234,
//                                  //  uid 0) since 12:03:04; it must release or disconnect"
//   own.release(3);                // true: motion is free
//   own.claim(bob);                // ok: bob owns it
#include <chrono>
#include <cstdint>
#include <optional>
#include <string>

#include "rig/api/client_info.hpp"
#include "rig/api/rpc.hpp"

namespace rig::api {

class Ownership {
 public:
  struct Owner {
    ClientInfo client;
    std::chrono::system_clock::time_point since;
  };

  /// Takes motion for `client` if free; ok if it already owns it; error `Code::busy` otherwise.
  Result<void> claim(const ClientInfo& client);

  /// Frees motion if `client_id` owns it; returns whether it did.
  bool release(std::uint64_t client_id);

  /// Keeps the owner's name current after a late `hello`.
  void rename(std::uint64_t client_id, const std::string& name);

  std::optional<Owner> owner() const { return owner_; }
  bool owned_by(std::uint64_t client_id) const { return owner_ && owner_->client.id == client_id; }

  /// {"client": 3, "name": "rigctl", "pid": 1234, "uid": 0, "since": "12:03:04"} or null, for
  /// the `status` method.
  json to_json() const;

  /// The 1001 message for the current owner (empty string when free).
  std::string busy_message() const;

 private:
  std::optional<Owner> owner_;
};

}  // namespace rig::api
