#include "rig/daemon/journal_log.hpp"

#include <fmt/format.h>
#include <spdlog/pattern_formatter.h>
#include <spdlog/spdlog.h>
#include <sys/stat.h>

#include <cstdlib>
#include <iterator>
#include <memory>
#include <string>

namespace rig::daemon {

namespace {

bool is_stream(int fd, const std::string& device_inode) {
  struct stat st {};
  if (fstat(fd, &st) != 0) return false;
  return device_inode == std::to_string(st.st_dev) + ":" + std::to_string(st.st_ino);
}

class PriorityFlag final : public spdlog::custom_flag_formatter {
 public:
  void format(const spdlog::details::log_msg& msg, const std::tm&,
              spdlog::memory_buf_t& dest) override {
    // Straight into the buffer: a temporary "<" + std::string, inlined, made GCC 12 warn
    // -Wrestrict (a false positive) in Release builds.
    fmt::format_to(std::back_inserter(dest), "<{}>", syslog_priority(msg.level));
  }
  std::unique_ptr<custom_flag_formatter> clone() const override {
    return std::make_unique<PriorityFlag>();
  }
};

}  // namespace

int syslog_priority(spdlog::level::level_enum level) {
  switch (level) {
    case spdlog::level::critical:
      return 2;
    case spdlog::level::err:
      return 3;
    case spdlog::level::warn:
      return 4;
    case spdlog::level::info:
      return 6;
    default:
      return 7;
  }
}

bool logging_to_journal() {
  const char* stream = std::getenv("JOURNAL_STREAM");
  if (stream == nullptr || *stream == '\0') return false;
  return is_stream(1, stream) || is_stream(2, stream);
}

void setup_logging(spdlog::level::level_enum level) {
  spdlog::set_level(level);
  if (!logging_to_journal()) return;
  auto formatter = std::make_unique<spdlog::pattern_formatter>();
  formatter->add_flag<PriorityFlag>('*').set_pattern("%*%v");
  spdlog::set_formatter(std::move(formatter));
}

}  // namespace rig::daemon
