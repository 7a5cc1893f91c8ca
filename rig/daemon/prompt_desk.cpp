#include "rig/daemon/prompt_desk.hpp"

#include <fmt/format.h>

#include "rig/base/number_text.hpp"
#include "rig/base/shown_text.hpp"
#include "rig/session/session.hpp"

namespace rig::daemon {

using json = nlohmann::json;

json PromptDesk::to_json() const {
  if (!open_) return nullptr;
  const auto& r = open_->request;
  return {{"prompt_id", open_->id},
          {"step", r.step},
          {"name", r.name},
          {"text", r.text},
          {"picture", r.picture.empty() ? json(nullptr) : json(r.picture)},
          {"opened_at", iso_time(open_->opened)},
          {"timeout_s", r.timeout.count()},
          {"fixture", r.fixture.empty() ? json(nullptr) : json(r.fixture)},
          {"pose", r.pose ? json{{"roll", r.pose->roll_deg},
                                 {"pitch", r.pose->pitch_deg},
                                 {"heading", r.pose->heading_deg}}
                          : json(nullptr)}};
}

void PromptDesk::open(const procedure::PromptRequest& request, std::string id, Answer done) {
  if (open_) {
    done(Error(Errc::busy, "prompt '" + open_->request.name + "' at " + open_->request.step +
                               " is still open"));
    return;
  }
  auto p = std::make_shared<Open>(io_);
  p->id = std::move(id);
  p->request = request;
  p->opened = std::chrono::system_clock::now();
  p->done = std::move(done);
  open_ = p;
  json e = to_json();
  e["kind"] = "prompt";
  e["message"] = request.step + " " + request.name + ": " + request.text;
  event_(std::move(e), Severity::warn);
  p->timer.expires_after(
      std::chrono::duration_cast<std::chrono::steady_clock::duration>(request.timeout));
  p->timer.async_wait([this, p](const boost::system::error_code& ec) {
    if (ec || open_ != p) return;
    const std::string why =
        fmt::format("prompt '{}' at {} was not answered within {} s", p->request.name,
                    p->request.step, number_text::significant(p->request.timeout.count(), 6));
    event_(json{{"kind", "prompt_timeout"}, {"prompt_id", p->id}, {"message", why}},
           Severity::error);
    finish(Error(Errc::timeout, why));
  });
}

void PromptDesk::finish(Result<procedure::PromptAnswer> answer) {
  auto p = std::move(open_);
  if (!p) return;
  p->timer.cancel();
  auto d = std::move(p->done);
  if (d) d(std::move(answer));
}

void PromptDesk::close(const std::string& id, const std::string& reason) {
  if (!open_ || (!id.empty() && open_->id != id)) return;
  event_(json{{"kind", "prompt_closed"}, {"prompt_id", open_->id}, {"message", reason}},
         Severity::info);
  finish(Error(Errc::aborted, reason));
}

Result<json> PromptDesk::answer(procedure::PromptAnswer a) {
  if (!open_)
    return Error(Errc::not_found,
                 "no prompt is open (it was answered, timed out or its run ended): "
                 "rigctl prompt shows the open one");
  if (open_->id != a.prompt_id)
    return Error(Errc::not_found, "prompt " + shown_text(a.prompt_id, 64) +
                                      " is not the open one: the open prompt is '" + open_->id +
                                      "' at " + open_->request.step + " (rigctl prompt shows it)");
  a.opened = open_->opened;
  a.answered = std::chrono::system_clock::now();
  const auto step = open_->request.step, name = open_->request.name;
  event_(json{{"kind", "prompt_answered"},
              {"prompt_id", a.prompt_id},
              {"step", step},
              {"answer", a.confirmed ? "confirm" : "abort"},
              {"note", a.note},
              {"by", a.by},
              {"via", a.via},
              {"message", step + " " + name + ": " + (a.confirmed ? "confirmed" : "aborted") +
                              " by " + a.by + (a.note.empty() ? "" : ": " + a.note)}},
         Severity::info);
  json out = {
      {"prompt_id", a.prompt_id}, {"step", step}, {"answer", a.confirmed ? "confirm" : "abort"}};
  finish(std::move(a));
  return out;
}

}  // namespace rig::daemon
