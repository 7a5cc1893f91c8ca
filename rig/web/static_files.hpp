#pragma once
// The dashboard's page, script and style (rig/web/static/), built into the binary by
// embed_static.cmake so that rigd serves them with nothing installed beside it and nothing
// fetched from elsewhere (it works offline).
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

}  // namespace rig::web
