// The control API's session methods (sessions.list, show): their table entries and handlers,
// on the heavy pool.
#include <fmt/format.h>

#include "rig/base/session_id.hpp"
#include "rig/base/shown_text.hpp"
#include "rig/daemon/daemon.hpp"
#include "rig/daemon/daemon_api_detail.hpp"

namespace rig::daemon {

using namespace api_detail;

std::vector<Daemon::ApiEntry> Daemon::ApiTables::sessions() {
  return {
      {{.name = "sessions.list",
        .summary = "the latest sessions with their outcome, a page at a time (oldest first)",
        .params = {Param::integer("limit", {.min = 1, .max = static_cast<double>(kMaxSessionPage)})
                       .doc("sessions in the page (default 50)"),
                   Param::string("before", kSessionIdMaxLength)
                       .doc("only sessions older than this session id (the last page's "
                            "next_before)")}},
       &Daemon::api_sessions_list},
      {{.name = "sessions.show",
        .summary = "a session's result.json (or, for a run that did not finish, what it left)",
        .params = {Param::string("id", 1024).required().doc("a session id")}},
       &Daemon::api_sessions_show},
  };
}

void Daemon::api_sessions_list(ApiArgs p, const ClientInfo& c, Reply reply) {
  auto request = session_page_request(p);
  if (!request) return reply.fail(api::bad_params(request.error().message()));
  heavy(c, "sessions.list", std::move(reply),
        [index = sessions_.get(), request = *request](const api::JobPool::Cancel&) -> HeavyAnswer {
          return to_json(index->page(request.limit, request.before));
        });
}

void Daemon::api_sessions_show(ApiArgs p, const ClientInfo& c, Reply reply) {
  heavy(c, "sessions.show", std::move(reply),
        [sessions_dir = config_.sessions_dir, index = sessions_.get(),
         id = p["id"].get<std::string>()](const api::JobPool::Cancel&) -> HeavyAnswer {
          auto dir = resolve_session_dir(sessions_dir, id);
          if (!dir) {
            if (dir.error() == Errc::invalid_argument)
              return api::to_rpc_error(api::bad_params("parameter 'id': " + dir.error().message()));
            return api::to_rpc_error(dir.error());
          }
          auto result = json_input::read_file(*dir / "result.json", file_kind::session_file);
          if (result) return std::move(*result);
          if (result.error() != Errc::not_found) return api::to_rpc_error(result.error());
          // A run that did not finish has no result: say what it left instead.
          if (auto info = index->find(id)) {
            json out = {{"session", id},
                        {"procedure", info->procedure},
                        {"outcome", info->outcome},
                        {"started", info->started},
                        {"path", info->path.string()}};
            if (auto note = json_input::read_file(*dir / "interrupted", file_kind::session_file);
                note && note->is_object())
              out["interrupted"] = *note;
            return out;
          }
          return api::to_rpc_error(Error(Errc::not_found, "session " + id + " has no result.json"));
        });
}

}  // namespace rig::daemon
