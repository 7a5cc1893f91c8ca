# The dashboard: HTTP + WebSocket (Boost.Beast) on the daemon's loop, above the control API.
# Its page, script and style (static/) are compiled in by the one embedder (static_files.hpp).
rig_embed_files(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/static_files_embedded.cpp
  HEADER rig/web/static_files.hpp
  NAMESPACE rig::web::embedded
  FILES index_html rig/web/static/index.html
        dashboard_js rig/web/static/dashboard.js
        dashboard_css rig/web/static/dashboard.css)
add_library(rig_web STATIC web_server.cpp static_files.cpp
                           ${CMAKE_CURRENT_BINARY_DIR}/static_files_embedded.cpp)
add_library(rig::web ALIAS rig_web)
target_include_directories(rig_web PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(rig_web PUBLIC rig::api rig::base Boost::boost
                      PRIVATE spdlog::spdlog fmt::fmt Threads::Threads)
