# rigd's start from a configuration (the fixture is tests/config's) and its API table.
rig_add_gtest(test_daemon_start test_start.cpp test_api_table.cpp LINK rig::daemon)
target_compile_definitions(test_daemon_start PRIVATE RIG_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                    RIGD_BIN="$<TARGET_FILE:rigd>")
add_dependencies(test_daemon_start rigd)

rig_add_gtest(test_daemon_session test_session.cpp test_session_index.cpp test_run_control.cpp
              test_report_markdown.cpp LINK rig::daemon)
target_include_directories(test_daemon_session PRIVATE ${PROJECT_SOURCE_DIR}/tests/procedure)
target_compile_definitions(test_daemon_session PRIVATE RIG_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

if(TARGET rig::sim_table)
  add_executable(test_daemon_supervisor test_supervisor.cpp)
  target_link_libraries(test_daemon_supervisor PRIVATE rig::daemon rig::sim_table GTest::gtest_main)
  target_compile_definitions(test_daemon_supervisor PRIVATE RIG_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(test_daemon_supervisor DISCOVERY_TIMEOUT 30
                       PROPERTIES TIMEOUT 120 LABELS threaded)
endif()

rig_add_gtest(test_daemon_capture test_capture.cpp LINK rig::daemon)

# The calibration certificate (rig/daemon/certificate.hpp) and the files other tools read.
rig_add_gtest(test_certificate test_certificate.cpp LINK rig::daemon)

# The documents' templates (rig/daemon/page_template.hpp) from fixed views: parse, head, escaping.
rig_add_gtest(test_page_template test_page_template.cpp LINK rig::sessions)

# Slow (label slow): a short calibration on rig-sim, then its certificate in Debian's Chromium
# (check_certificate.py: console, points per plot, PDF pages) and its can.log decoded with the
# session's ins.dbc by canmatrix (decode_can_log.py). rig_e2e_harness is tests/e2e's, added
# after this folder (tests/ adds its folders in name order), on the same condition as here: a
# target named before it is defined links all the same.
if(TARGET rig-sim AND TARGET rigd AND TARGET rigctl)
  rig_add_gtest(test_certificate_browser test_certificate_browser.cpp LINK rig_e2e_harness
                PROPERTIES TIMEOUT 300 RUN_SERIAL TRUE LABELS slow)
  target_compile_definitions(test_certificate_browser PRIVATE
                             RIG_TESTS_DAEMON_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
endif()

# The daemon's parts on their own: the INS state machine, the session taps, the prompt desk and the
# attitude publisher (on a real API server; its test client is tests/api's).
rig_add_gtest(test_daemon_parts test_ins_machine.cpp test_session_taps.cpp
              test_attitude_publisher.cpp test_prompt_desk.cpp test_reachability.cpp
              LINK rig::daemon)
target_include_directories(test_daemon_parts PRIVATE ${PROJECT_SOURCE_DIR}/tests/api)
