# rig/session's tests: the session directory and its index, reading a session into its record,
# report.md, the documents' templates and the calibration certificate.
rig_add_gtest(test_session test_session.cpp test_session_index.cpp test_session_record.cpp
              test_report_markdown.cpp LINK rig::session)
target_include_directories(test_session PRIVATE ${PROJECT_SOURCE_DIR}/tests/procedure)
target_compile_definitions(test_session PRIVATE RIG_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# The calibration certificate (rig/session/certificate.hpp) and the files other tools read.
rig_add_gtest(test_certificate test_certificate.cpp LINK rig::session)

# The documents' templates (rig/session/page_template.hpp) from fixed views: parse, head, escaping.
rig_add_gtest(test_page_template test_page_template.cpp LINK rig::session)

# Slow (label slow): a short calibration on rig-sim, then its certificate in Debian's Chromium
# (check_certificate.py: console, points per plot, PDF pages) and its can.log decoded with the
# session's ins.dbc by canmatrix (decode_can_log.py). rig_e2e_harness is tests/e2e's, added
# before this folder (tests/ adds its folders in name order).
if(TARGET rig-sim AND TARGET rigd AND TARGET rigctl)
  rig_add_gtest(test_certificate_browser test_certificate_browser.cpp LINK rig_e2e_harness
                PROPERTIES TIMEOUT 300 RESOURCE_LOCK rig_e2e_timing COST 30 LABELS slow)
  target_compile_definitions(test_certificate_browser PRIVATE
                             RIG_TESTS_SESSION_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
endif()
