#pragma once
// Who is at the other end of a control-API connection: the server's number for it, the name it
// gave with `hello`, and its peer credentials (SO_PEERCRED) taken at connect time.
//
// Worked example:
//
//   ClientInfo c{.id = 3, .name = "rigctl", .pid = 1234, .uid = 0, .gid = 0};
//   c.describe();  // "client 3 (rigctl, pid 1234, uid 0)"
//   ClientInfo w{.id = 4, .name = "dashboard", .address = "web 192.168.1.20:50112"};
//   w.describe();  // "client 4 (dashboard, web 192.168.1.20:50112)"
#include <sys/types.h>

#include <chrono>
#include <cstdint>
#include <string>

namespace rig::api {

struct ClientInfo {
  std::uint64_t id = 0;  ///< 1, 2, 3, ... in connection order; never reused by one server
  std::string name{};    ///< from `hello`; empty until then
  pid_t pid = 0;
  uid_t uid = 0;
  gid_t gid = 0;
  std::string address{};  ///< a client that is not on the socket: "web 192.168.1.20:50112"
  std::chrono::system_clock::time_point connected{};

  /// "client 3 (rigctl, pid 1234, uid 0)"; "unnamed" when there was no hello; the address
  /// instead of pid and uid when there is one.
  std::string describe() const;
};

}  // namespace rig::api
