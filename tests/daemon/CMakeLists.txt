# rigd's start from a configuration (the fixture is tests/config's) and its API table.
rig_add_gtest(test_daemon_start test_start.cpp test_api_table.cpp LINK rig::daemon)
target_compile_definitions(test_daemon_start PRIVATE RIG_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                    RIGD_BIN="$<TARGET_FILE:rigd>")
add_dependencies(test_daemon_start rigd)

rig_add_gtest(test_daemon_run_control test_run_control.cpp LINK rig::daemon)
target_include_directories(test_daemon_run_control PRIVATE ${PROJECT_SOURCE_DIR}/tests/procedure)
target_compile_definitions(test_daemon_run_control PRIVATE RIG_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

if(TARGET rig::sim_table)
  add_executable(test_daemon_supervisor test_supervisor.cpp)
  target_link_libraries(test_daemon_supervisor PRIVATE rig::daemon rig::sim_table GTest::gtest_main)
  target_compile_definitions(test_daemon_supervisor PRIVATE RIG_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(test_daemon_supervisor DISCOVERY_TIMEOUT 30
                       PROPERTIES TIMEOUT 120 LABELS threaded)
endif()

rig_add_gtest(test_daemon_capture test_capture.cpp LINK rig::daemon)

# The daemon's parts on their own: the INS state machine, the session taps, the prompt desk and the
# attitude publisher (on a real API server; its test client is tests/api's).
rig_add_gtest(test_daemon_parts test_ins_machine.cpp test_session_taps.cpp
              test_attitude_publisher.cpp test_prompt_desk.cpp test_reachability.cpp
              LINK rig::daemon)
target_include_directories(test_daemon_parts PRIVATE ${PROJECT_SOURCE_DIR}/tests/api)
