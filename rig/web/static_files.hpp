#pragma once
// The dashboard's page, script and style (rig/web/static/), compiled into the binary by the one
// embedder (cmake/embed_files.cmake, named in rig/web/CMakeLists.txt) so that rigd serves them
// with nothing installed beside it and nothing fetched from elsewhere (it works offline). A new
// file of static/ is named in both places: the CMake list and static_files.cpp's table.
//
//   if (const rig::web::StaticFile* f = rig::web::find_static_file("/dashboard.js"))
//     respond(f->content_type, f->content);   // "text/javascript; charset=utf-8"
#include <string_view>

namespace rig::web {

struct StaticFile {
  std::string_view path;  ///< "/index.html"
  std::string_view content_type;
  std::string_view content;
};

/// The file served at `path`, or nullptr.
const StaticFile* find_static_file(std::string_view path);

namespace embedded {
std::string_view index_html();     ///< static/index.html
std::string_view dashboard_js();   ///< static/dashboard.js
std::string_view dashboard_css();  ///< static/dashboard.css
}  // namespace embedded

}  // namespace rig::web
