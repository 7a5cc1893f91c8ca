# rigd's start from a configuration (the fixture is tests/config's) and its API table.
add_executable(test_daemon_start test_start.cpp test_api_table.cpp)
target_link_libraries(test_daemon_start PRIVATE rig::daemon GTest::gtest_main)
target_compile_definitions(test_daemon_start PRIVATE RIG_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                    RIGD_BIN="$<TARGET_FILE:rigd>")
add_dependencies(test_daemon_start rigd)
gtest_discover_tests(test_daemon_start DISCOVERY_TIMEOUT 30)

add_executable(test_daemon_session test_session.cpp test_session_index.cpp test_run_control.cpp
                                   test_report_markdown.cpp)
target_link_libraries(test_daemon_session PRIVATE rig::daemon GTest::gtest_main)
target_include_directories(test_daemon_session PRIVATE ${PROJECT_SOURCE_DIR}/tests/procedure)
target_compile_definitions(test_daemon_session PRIVATE RIG_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(test_daemon_session DISCOVERY_TIMEOUT 30)

if(TARGET rig::sim_table)
  add_executable(test_daemon_supervisor test_supervisor.cpp)
  target_link_libraries(test_daemon_supervisor PRIVATE rig::daemon rig::sim_table GTest::gtest_main)
  target_compile_definitions(test_daemon_supervisor PRIVATE RIG_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(test_daemon_supervisor DISCOVERY_TIMEOUT 30
                       PROPERTIES TIMEOUT 120 LABELS threaded)
endif()

add_executable(test_daemon_capture test_capture.cpp)
target_link_libraries(test_daemon_capture PRIVATE rig::daemon GTest::gtest_main)
gtest_discover_tests(test_daemon_capture DISCOVERY_TIMEOUT 30)

# The calibration certificate (rig/daemon/certificate.hpp) and the files other tools read.
add_executable(test_certificate test_certificate.cpp)
target_link_libraries(test_certificate PRIVATE rig::daemon GTest::gtest_main)
gtest_discover_tests(test_certificate DISCOVERY_TIMEOUT 30)

# The documents' templates (rig/daemon/page_template.hpp) from fixed views: parse, head, escaping.
add_executable(test_page_template test_page_template.cpp)
target_link_libraries(test_page_template PRIVATE rig::sessions GTest::gtest_main)
gtest_discover_tests(test_page_template DISCOVERY_TIMEOUT 30)

# Slow (label slow): a short calibration on rig-sim, then its certificate in Debian's Chromium
# (check_certificate.py: console, points per plot, PDF pages) and its can.log decoded with the
# session's ins.dbc by canmatrix (decode_can_log.py). rig_e2e_harness is tests/e2e's, added
# after this folder (tests/ adds its folders in name order), on the same condition as here: a
# target named before it is defined links all the same.
if(TARGET rig-sim AND TARGET rigd AND TARGET rigctl)
  add_executable(test_certificate_browser test_certificate_browser.cpp)
  target_link_libraries(test_certificate_browser PRIVATE rig_e2e_harness GTest::gtest_main)
  target_compile_definitions(test_certificate_browser PRIVATE
                             RIG_TESTS_DAEMON_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
  gtest_discover_tests(test_certificate_browser DISCOVERY_TIMEOUT 30
                       PROPERTIES TIMEOUT 300 RUN_SERIAL TRUE LABELS slow)
endif()
