#include "rig/base/time_text.hpp"

namespace rig {

std::string time_text(std::time_t t, const char* format, Clock clock) {
  std::tm tm{};
  const bool broken_down =
      clock == Clock::utc ? gmtime_r(&t, &tm) != nullptr : localtime_r(&t, &tm) != nullptr;
  if (!broken_down) return {};
  char buf[64];
  const std::size_t n = std::strftime(buf, sizeof buf, format, &tm);
  return std::string(buf, n);
}

}  // namespace rig
