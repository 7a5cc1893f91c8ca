# rigd: the daemon that runs the rig (config, devices, safety supervisor, captures, sessions,
# procedure runs, the control API). rig_daemon is the library the tests link; rigd the binary.
# Files compiled in (embedded_files.hpp): read at configure time, re-read when they change.
set(RIG_EMBEDDED
    D3_JS third_party/d3/d3.min.js
    D3_LICENSE third_party/d3/LICENSE
    PLOT_JS third_party/observablehq-plot/plot.umd.min.js
    PLOT_LICENSE third_party/observablehq-plot/LICENSE
    INS_DBC config/ins/ins-node16.dbc
    INS_EDS config/ins/ins.eds
    # The session documents' templates (page_template.hpp) and the styles and script they inline.
    REPORT_MD rig/daemon/templates/report.md
    VALUE_MD rig/daemon/templates/value.md
    PAGE_CSS rig/daemon/templates/page.css
    PLOTS_JS rig/daemon/templates/plots.js
    HEAD_HTML rig/daemon/templates/head.html
    TAIL_HTML rig/daemon/templates/tail.html
    VALUE_HTML rig/daemon/templates/value.html
    CERTIFICATE_HTML rig/daemon/templates/certificate.html
    DRIFT_HTML rig/daemon/templates/drift.html)
while(RIG_EMBEDDED)
  list(POP_FRONT RIG_EMBEDDED name file)
  if(NOT EXISTS ${PROJECT_SOURCE_DIR}/${file})
    message(FATAL_ERROR "${file}: missing; it is compiled into rigd and rigctl (embedded_files.hpp)")
  endif()
  file(READ ${PROJECT_SOURCE_DIR}/${file} content)
  string(FIND "${content}" ")rigembed\"" clash)
  if(NOT clash EQUAL -1)
    message(FATAL_ERROR "${file} contains the raw-string delimiter )rigembed\"")
  endif()
  set(RIG_EMBED_${name} "${content}")
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/${file})
endwhile()
configure_file(embedded_files.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/embedded_files.cpp @ONLY)
set_source_files_properties(${CMAKE_CURRENT_BINARY_DIR}/embedded_files.cpp PROPERTIES
                            COMPILE_OPTIONS -Wno-overlength-strings)

# rig::sessions: the session directory's files (session.hpp), the certificate drawn from them and
# the record loader/recorder of the results database. rigctl's offline commands (report, history,
# sessions) need these and nothing else of the daemon, so they are a library of their own.
add_library(rig_sessions STATIC ${CMAKE_CURRENT_BINARY_DIR}/embedded_files.cpp embedded.cpp
                                certificate.cpp operator_answers.cpp page_template.cpp
                                report_markdown.cpp session.cpp recorder.cpp)
add_library(rig::sessions ALIAS rig_sessions)
target_include_directories(rig_sessions PUBLIC ${PROJECT_SOURCE_DIR})
target_include_directories(rig_sessions SYSTEM PUBLIC ${KAINJOW_MUSTACHE_INCLUDE_DIR})
target_link_libraries(rig_sessions PUBLIC
  rig::base rig::version rig::procedure rig::records rig::config
  fmt::fmt spdlog::spdlog nlohmann_json::nlohmann_json yaml-cpp OpenSSL::Crypto Threads::Threads)

add_library(rig_daemon STATIC
  supervisor.cpp
  capture.cpp
  devices.cpp
  daemon.cpp
  daemon_api.cpp
  daemon_api_capture.cpp
  daemon_api_procedure.cpp
  daemon_api_sessions.cpp
  daemon_api_table.cpp
  daemon_capture.cpp
  daemon_rig_ops.cpp
  prompt_desk.cpp
  reachability.cpp
  ins_machine.cpp
  session_taps.cpp
  attitude_publisher.cpp
  run_control.cpp
  service_notify.cpp
  journal_log.cpp
)
add_library(rig::daemon ALIAS rig_daemon)
target_include_directories(rig_daemon PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(rig_daemon PUBLIC
  rig::base rig::version rig::math rig::modbus rig::table rig::power rig::can rig::ins
  rig::procedure rig::records rig::config rig::sessions rig::api rig::web
  fmt::fmt spdlog::spdlog Boost::headers nlohmann_json::nlohmann_json yaml-cpp OpenSSL::Crypto
  Threads::Threads PkgConfig::SYSTEMD)

add_executable(rigd main.cpp)
target_link_libraries(rigd PRIVATE rig::daemon CLI11::CLI11)
