#pragma once
// The software version every binary reports (`--version`) and every session records.
//
//   std::cout << rig::version();   // "0.1.0+3f2a1c9" (project version + git describe)
#include <string_view>

namespace rig {
std::string_view version();
}  // namespace rig
