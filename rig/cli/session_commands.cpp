// rigctl sessions: the recorded sessions, a page at a time, and one session's result.
#include <fmt/format.h>

#include <algorithm>
#include <iostream>

#include "rig/base/number_text.hpp"
#include "rig/cli/daemon_client.hpp"
#include "rig/session/session.hpp"

namespace rig::cli::daemon_cli {

namespace {

using namespace std::chrono_literals;

void print_sessions(const json& r) {
  const json& list = field(r, "sessions");
  if (!list.is_array() || list.empty()) {
    std::cout << (field(r, "total").is_number() && field(r, "total") != 0
                      ? "no sessions before that one\n"
                      : "no sessions\n");
    return;
  }
  // Each column as wide as its widest cell, so that the columns line up.
  const char* keys[] = {"id", "started", "procedure", "outcome"};
  std::size_t width[] = {2, 7, 9, 7};
  for (const auto& s : list)
    for (int k = 0; k < 4; ++k)
      width[k] = std::max(width[k], text(field(s, keys[k])).size());
  auto row = [&](const std::string& a, const std::string& b, const std::string& c,
                 const std::string& d, const std::string& e) {
    std::cout << fmt::format("{:<{}}  {:<{}}  {:<{}}  {:<{}}  {}\n", a, width[0], b, width[1], c,
                             width[2], d, width[3], e);
  };
  row("ID", "STARTED", "PROCEDURE", "OUTCOME", "PATH");
  for (const auto& s : list)
    row(text(field(s, "id")), text(field(s, "started")), text(field(s, "procedure")),
        text(field(s, "outcome")), text(field(s, "path")));
  // A page: say what is left and how to see it.
  const json& older = field(r, "older");
  if (field(r, "next_before").is_string() && older.is_number_unsigned())
    std::cout << fmt::format(
        "{} older session{} not shown: rigctl sessions --before {} (--limit N for up to {} a "
        "page)\n",
        number_text::grouped(older.get<std::uint64_t>()), older == 1 ? "" : "s",
        text(field(r, "next_before")), daemon::kMaxSessionPage);
}

/// `rigctl sessions` alone and `rigctl sessions list`: a page, the latest first unless --before.
struct SessionsListArgs {
  std::size_t limit = daemon::kDefaultSessionPage;
  std::string before;
};

void sessions_list_options(CLI::App& sub, SessionsListArgs& a) {
  sub.add_option("--limit", a.limit,
                 "how many sessions (the latest; default " +
                     std::to_string(daemon::kDefaultSessionPage) + ", at most " +
                     std::to_string(daemon::kMaxSessionPage) + ")")
      ->check(CLI::Range(std::size_t{1}, daemon::kMaxSessionPage));
  sub.add_option("--before", a.before,
                 "only sessions older than this session id (the one the last page names)");
}

int sessions_list_command(const Options& o, const SessionsListArgs& a) {
  json params = {{"limit", a.limit}};
  if (!a.before.empty()) params["before"] = a.before;
  return call_and_print(o, "sessions.list", params, 30, [](const json& r) { print_sessions(r); });
}

struct SessionArgs {
  std::string id;
};

void sessions_show_options(CLI::App& sub, SessionArgs& a) {
  sub.add_option("id", a.id, "the session id (from `rigctl sessions`)")->required();
}

int sessions_show_command(const Options& o, const SessionArgs& a) {
  return call_and_print(o, "sessions.show", {{"id", a.id}}, 30, [&](const json& r) {
    std::cout << fmt::format("session    {}\nprocedure  {}\noutcome    {}{}\n", a.id,
                             text(field(r, "procedure")), text(field(r, "outcome")),
                             field(r, "reason").is_string() && field(r, "reason") != ""
                                 ? " (" + text(field(r, "reason")) + ")"
                                 : "");
    if (field(r, "started").is_string())
      std::cout << "started    " << text(field(r, "started")) << '\n';
    if (field(r, "finished").is_string())
      std::cout << "finished   " << text(field(r, "finished")) << '\n';
    if (const json& note = field(r, "interrupted"); note.is_object())
      std::cout << "interrupted " << text(field(note, "time")) << ": "
                << text(field(note, "reason")) << '\n';
    if (field(r, "methods").is_object()) print_results(r);
    if (field(r, "path").is_string()) std::cout << "path       " << text(field(r, "path")) << '\n';
  });
}

}  // namespace

std::vector<Command> session_commands() {
  return {
      {"sessions",
       "List the recorded sessions (the latest 50, oldest first), or show one",
       "Examples:\n  rigctl sessions\n  rigctl sessions --limit 200\n"
       "  rigctl sessions --before 20261213T004725Z-full-calibration-12345678\n"
       "  rigctl sessions show 20261213T004725Z-full-calibration-12345678",
       bind(sessions_list_options, sessions_list_command),
       {{"list", "List the sessions (the default): the latest 50, or --limit N before --before ID",
         "Examples:\n  rigctl sessions\n  rigctl sessions list --json | jq '.sessions[].id'\n"
         "  rigctl sessions list --limit 1000 --before 20261213T004725Z-full-calibration-12345678",
         bind(sessions_list_options, sessions_list_command)},
        {"show", "Print one session's result",
         "--json prints the session's result.json (for a run that did not finish, what it "
         "left).\n"
         "Example:\n  rigctl sessions show 20261213T004725Z-full-calibration-12345678",
         bind(sessions_show_options, sessions_show_command)}},
       0,
       1},
  };
}

}  // namespace rig::cli::daemon_cli
