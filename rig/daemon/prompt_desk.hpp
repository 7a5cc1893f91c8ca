#pragma once
// The prompt desk: a run's one open prompt (an operator's action, e.g. "turn the fixture to
// 180"), its timeout and its answer. The run's thread opens it through the daemon's loop and
// waits; the operator answers with procedure.answer (confirm or abort), or it times out, or the
// run's end closes it. At most one is open; every step of its life is an event (prompt,
// prompt_answered, prompt_timeout, prompt_closed). Loop thread only: only a timer waits.
//
// Worked example:
//
//   rig::daemon::PromptDesk desk(io, [&](nlohmann::json e, rig::daemon::Severity s) { ... });
//   desk.open({.step = "main/3", .name = "turn-180", .text = "turn the fixture to 180"}, "p1",
//             [](rig::Result<rig::procedure::PromptAnswer> a) { /* a->confirmed, or why not */ });
//   desk.to_json();   // {"prompt_id": "p1", "step": "main/3", "name": "turn-180", ...}
//   rig::procedure::PromptAnswer a{.prompt_id = "p1", .confirmed = true, .by = "uid 1000"};
//   desk.answer(std::move(a));   // {"prompt_id": "p1", "step": "main/3", "answer": "confirm"}
//   desk.close("", "run aborted");   // nothing open any more: does nothing
#include <boost/asio/io_context.hpp>
#include <boost/asio/steady_timer.hpp>
#include <chrono>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "rig/base/result.hpp"
#include "rig/daemon/event_sink.hpp"
#include "rig/procedure/rig_ops.hpp"

namespace rig::daemon {

class PromptDesk {
 public:
  using Answer = std::function<void(Result<procedure::PromptAnswer>)>;
  /// An event with more fields than kind and message (the daemon's Daemon::event).
  using JsonEvents = std::function<void(nlohmann::json event, Severity severity)>;
  PromptDesk(boost::asio::io_context& io, JsonEvents event) : io_(io), event_(std::move(event)) {}

  /// Opens the prompt `id` and answers `done` with the operator's answer, or Errc::timeout
  /// naming the step when `request.timeout` runs out, or Errc::aborted when closed. Errc::busy
  /// at once while another is open.
  void open(const procedure::PromptRequest& request, std::string id, Answer done);
  /// Closes the prompt `id` if it is still open ("" closes whichever is), answering its waiter
  /// with Errc::aborted `reason`.
  void close(const std::string& id, const std::string& reason);
  /// The operator's answer `a` to the open prompt `a.prompt_id` (`opened` and `answered` are
  /// filled in here): answers the waiter and returns {prompt_id, step, answer}; Errc::not_found
  /// saying which prompt is open when it is not that one.
  Result<nlohmann::json> answer(procedure::PromptAnswer a);
  /// The open prompt as procedure.prompt answers it, or null.
  nlohmann::json to_json() const;

 private:
  struct Open {
    std::string id;
    procedure::PromptRequest request;
    std::chrono::system_clock::time_point opened;
    boost::asio::steady_timer timer;
    Answer done;
    explicit Open(boost::asio::io_context& io) : timer(io) {}
  };
  void finish(Result<procedure::PromptAnswer> answer);

  boost::asio::io_context& io_;
  JsonEvents event_;
  std::shared_ptr<Open> open_;  ///< null when none
};

}  // namespace rig::daemon
