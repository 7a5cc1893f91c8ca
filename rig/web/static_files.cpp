#include "rig/web/static_files.hpp"

namespace rig::web {

const StaticFile* find_static_file(std::string_view path) {
  static const StaticFile kFiles[] = {
      {"/dashboard.css", "text/css; charset=utf-8", embedded::dashboard_css()},
      {"/dashboard.js", "text/javascript; charset=utf-8", embedded::dashboard_js()},
      {"/index.html", "text/html; charset=utf-8", embedded::index_html()},
  };
  for (const auto& f : kFiles)
    if (f.path == path) return &f;
  return nullptr;
}

}  // namespace rig::web
