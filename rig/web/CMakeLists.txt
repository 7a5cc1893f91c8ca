# The dashboard: HTTP + WebSocket (Boost.Beast) on the daemon's loop, above the control API.
file(GLOB rig_web_static CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/static/*)
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/static_files.cpp
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/static
          -DOUTPUT=${CMAKE_CURRENT_BINARY_DIR}/static_files.cpp
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_static.cmake
  DEPENDS ${rig_web_static} ${CMAKE_CURRENT_SOURCE_DIR}/embed_static.cmake
  COMMENT "Embedding the dashboard's static files")
add_library(rig_web STATIC web_server.cpp ${CMAKE_CURRENT_BINARY_DIR}/static_files.cpp)
add_library(rig::web ALIAS rig_web)
target_include_directories(rig_web PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(rig_web PUBLIC rig::api rig::base Boost::boost
                      PRIVATE spdlog::spdlog fmt::fmt Threads::Threads)
