# rig::session: a session on disk. Its directory and files (session.hpp), the record of it the
# results database keeps (session_record.hpp), the certificate, the drift page and report.md
# drawn from them (templates/: their Mustache templates, styles and plot script, compiled in) and
# the recorder into the results database. rigd writes sessions through it; rigctl's offline
# commands (report, history, sessions, replay) read them through it.
rig_embed_files(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/embedded_files.cpp
  HEADER rig/session/embedded_files.hpp
  NAMESPACE rig::daemon::embedded
  FILES d3_js third_party/d3/d3.min.js
        d3_license third_party/d3/LICENSE
        plot_js third_party/observablehq-plot/plot.umd.min.js
        plot_license third_party/observablehq-plot/LICENSE
        ins_dbc_node16 config/ins/ins-node16.dbc
        ins_eds config/ins/ins.eds
        # The session documents' templates (page_template.hpp) and the styles and script they
        # inline.
        report_md rig/session/templates/report.md
        value_md rig/session/templates/value.md
        page_css rig/session/templates/page.css
        plots_js rig/session/templates/plots.js
        head_html rig/session/templates/head.html
        tail_html rig/session/templates/tail.html
        value_html rig/session/templates/value.html
        certificate_html rig/session/templates/certificate.html
        drift_html rig/session/templates/drift.html)

add_library(rig_session STATIC ${CMAKE_CURRENT_BINARY_DIR}/embedded_files.cpp embedded.cpp
                               certificate.cpp operator_answers.cpp page_template.cpp
                               report_markdown.cpp session.cpp session_record.cpp recorder.cpp)
add_library(rig::session ALIAS rig_session)
target_include_directories(rig_session PUBLIC ${PROJECT_SOURCE_DIR})
target_include_directories(rig_session SYSTEM PUBLIC ${KAINJOW_MUSTACHE_INCLUDE_DIR})
target_link_libraries(rig_session PUBLIC
  rig::base rig::version rig::procedure rig::records rig::config
  fmt::fmt spdlog::spdlog nlohmann_json::nlohmann_json yaml-cpp OpenSSL::Crypto Threads::Threads)
