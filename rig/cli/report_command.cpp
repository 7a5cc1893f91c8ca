#include "rig/cli/report_command.hpp"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "rig/base/shown_text.hpp"
#include "rig/base/text_file.hpp"
#include "rig/session/certificate.hpp"
#include "rig/session/session.hpp"

extern char** environ;

namespace rig::cli {

namespace {

namespace fs = std::filesystem;

// Prints `html` to `pdf` with headless Chromium; a temporary profile keeps the user's alone.
Result<void> print_pdf(const fs::path& html, const fs::path& pdf, const fs::path& work) {
  const char* env = std::getenv("RIG_CHROMIUM");
  const std::string chromium = env && *env ? env : "chromium";
  std::vector<std::string> args = {chromium,
                                   "--headless",
                                   "--disable-gpu",
                                   "--no-first-run",
                                   "--no-default-browser-check",
                                   "--disable-extensions",
                                   "--no-pdf-header-footer",
                                   "--user-data-dir=" + (work / "profile").string(),
                                   "--print-to-pdf=" + pdf.string()};
  if (geteuid() == 0) args.push_back("--no-sandbox");  // Chromium refuses root without it
  args.push_back("file://" + fs::absolute(html).string());
  std::vector<char*> argv;
  for (auto& a : args)
    argv.push_back(a.data());
  argv.push_back(nullptr);

  const std::string log = (work / "chromium.log").string();
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
  posix_spawn_file_actions_adddup2(&actions, 1, 2);
  pid_t pid = 0;
  const int spawned = posix_spawnp(&pid, chromium.c_str(), &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (spawned != 0)
    return Error(Errc::not_found, "cannot start " + shown_text(chromium, 64) + " (" +
                                      std::strerror(spawned) +
                                      "): install Debian's chromium (scripts/deps) or set "
                                      "RIG_CHROMIUM=PATH");
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  int status = 0;
  for (;;) {
    const pid_t done = waitpid(pid, &status, WNOHANG);
    if (done == pid) break;
    if (done < 0)
      return Error(Errc::io, std::string("waiting for chromium: ") + std::strerror(errno));
    if (std::chrono::steady_clock::now() > deadline) {
      kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
      return Error(Errc::timeout,
                   "chromium did not print the PDF within 120 s (its output: " + log + ")");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  std::error_code ec;
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0 || !fs::is_regular_file(pdf, ec) ||
      fs::file_size(pdf, ec) == 0) {
    auto output = read_text_file(log, file_kind::small_file);
    return Error(Errc::failed, "chromium did not write " + pdf.string() + ": " +
                                   (output ? *output : std::string("no output")));
  }
  return {};
}

int report(const fs::path& session, const std::string& html_out, const std::string& pdf_out) {
  auto fail = [](const std::string& m) {
    std::cerr << "rigctl report: " << m << '\n';
    return 2;
  };
  if (html_out.empty() && pdf_out.empty())
    return fail("give --html FILE, --pdf FILE or both (see rigctl report --help)");
  std::error_code ec;
  if (!fs::is_directory(session, ec))
    return fail(session.string() +
                " is not a session directory: give the path rigd printed "
                "(rigctl sessions list shows them)");
  auto html = daemon::certificate_html(session);
  if (!html) return fail(html.error().message());

  // A temporary directory for the page Chromium prints, its profile and its output.
  std::string pattern = (fs::temp_directory_path() / "rigctl-report.XXXXXX").string();
  if (!mkdtemp(pattern.data())) return fail(std::string("mkdtemp: ") + std::strerror(errno));
  const fs::path work = pattern;
  struct Cleanup {
    fs::path dir;
    ~Cleanup() {
      std::error_code e;
      fs::remove_all(dir, e);
    }
  } cleanup{work};

  if (!html_out.empty())
    if (auto w = daemon::write_file_atomic(fs::absolute(html_out), *html); !w)
      return fail(w.error().message());
  if (!pdf_out.empty()) {
    const fs::path page = work / "certificate.html";
    if (auto w = daemon::write_file_atomic(page, *html); !w) return fail(w.error().message());
    if (auto p = print_pdf(page, fs::absolute(pdf_out), work); !p) return fail(p.error().message());
  }
  std::cout << "certificate CAL-"
            << (session / "").lexically_normal().parent_path().filename().string() << ": "
            << (html_out.empty() ? "" : html_out)
            << (html_out.empty() || pdf_out.empty() ? "" : ", ") << (pdf_out.empty() ? "" : pdf_out)
            << '\n';
  return 0;
}

}  // namespace

void add_report_command(CLI::App& app, CommandStatus& status) {
  auto* cmd = app.add_subcommand(
      "report",
      "Write the calibration certificate of a finished session: a self-contained HTML page "
      "(plots inline, opens offline) and/or its PDF (headless Chromium). No daemon needed.");
  cmd->footer(
      "Examples:\n"
      "  rigctl report /var/lib/rig/sessions/20261219T191225Z-full-calibration-001 "
      "--html cert.html --pdf cert.pdf");
  auto session = std::make_shared<std::string>();
  auto html = std::make_shared<std::string>();
  auto pdf = std::make_shared<std::string>();
  cmd->add_option("SESSION", *session, "session directory (holds result.json)")->required();
  cmd->add_option("--html", *html, "write the HTML certificate to FILE");
  cmd->add_option("--pdf", *pdf,
                  "write the PDF certificate to FILE (runs `chromium --headless --print-to-pdf`; "
                  "RIG_CHROMIUM=PATH for another binary)");
  cmd->callback([=, &status] { status.exit_code = report(*session, *html, *pdf); });
}

}  // namespace rig::cli
