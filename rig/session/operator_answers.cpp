#include "rig/session/operator_answers.hpp"

#include <vector>

#include "rig/base/json_input.hpp"

namespace rig::daemon {

namespace {

// One answered prompt of result.json `prompts` as a row, or the guarded reader's error.
Result<PageView> prompt_row(const json_input::Fields& entry) {
  if (!entry.is_object())
    return entry.error("", "expected an object, got " + json_input::describe(entry.value()));
  RIG_ASSIGN(const std::string answer, entry.choice("answer", {"confirm", "abort"}));
  PageView row;
  row.set("damaged", false);
  for (const char* key : {"step", "name", "text", "by", "via", "answered"}) {
    RIG_ASSIGN(const auto value, entry.optional_string(key));
    row.set(key, value && !value->empty() ? shown(*value) : not_recorded());
  }
  RIG_ASSIGN(const auto picture, entry.optional_string("picture"));
  RIG_ASSIGN(const auto note, entry.optional_string("note"));
  row.set("picture", picture && !picture->empty() ? shown(*picture) : PageView(false));
  row.set("note", note && !note->empty() ? shown(*note) : dash());
  row.set("answer", answer == "confirm" ? shown("confirmed", "pass") : shown("aborted", "fail"));
  return row;
}

}  // namespace

PageView operator_answers_view(const nlohmann::json& result) {
  const json_input::Fields fields(result, "result.json");
  const nlohmann::json* prompts = fields.find("prompts");
  if (!prompts || (prompts->is_array() && prompts->empty())) return PageView(false);
  auto damaged = [](const Error& e) {
    PageView row;
    row.set("damaged", shown(e.message() + " (this answer is not shown)", "fail"));
    return row;
  };
  std::vector<PageView> rows;
  if (auto list = fields.array("prompts"); !list)
    rows.push_back(damaged(list.error()));
  else
    for (const auto& entry : *list) {
      auto row = prompt_row(entry);
      rows.push_back(row ? *row : damaged(row.error()));
    }
  PageView sheet;
  sheet.set("prompts", list_of(std::move(rows)));
  return sheet;
}

}  // namespace rig::daemon
