# End-to-end tests: rig-sim and rigd as child processes on ephemeral ports. Every test here has
# the label e2e (scripts/test --fast leaves them out; the sanitizer stages run them).
# The runs whose figures depend on timing (a whole calibration, captures at a rate, the records
# runs) hold the resource lock rig_e2e_timing: one of them at a time, but beside the unit tests
# on the other core (RUN_SERIAL left that core idle for 15 of scripts/test's 23 minutes). COST
# (about their seconds) starts the long ones first, so that they do not end the run alone.
# rig_e2e_harness (rig_harness.hpp) is shared with tests/faults.
if(TARGET rig-sim AND TARGET rigd AND TARGET rigctl)
  add_library(rig_e2e_harness STATIC rig_harness.cpp)
  target_include_directories(rig_e2e_harness PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(rig_e2e_harness PUBLIC rig::daemon rig::api)
  target_compile_definitions(rig_e2e_harness PUBLIC RIG_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                    RIG_SIM_BIN="$<TARGET_FILE:rig-sim>"
                                                    RIGD_BIN="$<TARGET_FILE:rigd>"
                                                    RIGCTL_BIN="$<TARGET_FILE:rigctl>")
  add_dependencies(rig_e2e_harness rig-sim rigd rigctl)

  add_executable(test_e2e test_e2e.cpp)
  target_link_libraries(test_e2e PRIVATE rig_e2e_harness GTest::gtest_main)
  gtest_discover_tests(test_e2e DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 400 RESOURCE_LOCK rig_e2e_timing COST 30
                                                 LABELS e2e)

  # A procedure's prompt step: answered by a second client, timed out, aborted.
  add_executable(test_prompt_e2e test_prompt_e2e.cpp)
  target_link_libraries(test_prompt_e2e PRIVATE rig_e2e_harness GTest::gtest_main)
  gtest_discover_tests(test_prompt_e2e DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 300 RESOURCE_LOCK rig_e2e_timing LABELS e2e)

  # rigd's loop stalled on purpose during a move (rigd in the test's process): the supervisor's
  # heartbeat and move go on, the run passes.
  add_executable(test_loop_stall test_loop_stall.cpp)
  target_link_libraries(test_loop_stall PRIVATE rig_e2e_harness GTest::gtest_main)
  gtest_discover_tests(test_loop_stall DISCOVERY_TIMEOUT 30
                       PROPERTIES TIMEOUT 300 RESOURCE_LOCK rig_e2e_timing)
  rig_test_labels(test_loop_stall e2e threaded)

  # The heavy requests on rigd's pool (rigd in the test's process): answers, busy, the
  # per-client limit, cancellation when the client leaves.
  add_executable(test_heavy test_heavy.cpp)
  target_link_libraries(test_heavy PRIVATE rig_e2e_harness GTest::gtest_main)
  gtest_discover_tests(test_heavy DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 300)
  rig_test_labels(test_heavy e2e threaded)

  # The calibration of the INS's sensors on rig-sim with 1 s captures: six positions, the
  # estimate and the upload (about 40 s); and the shipped imu-multiposition procedure, its 24
  # stations and two re-powers (about 2 min: slow).
  add_executable(test_imu_e2e test_imu_e2e.cpp)
  target_link_libraries(test_imu_e2e PRIVATE rig_e2e_harness GTest::gtest_main)
  gtest_discover_tests(test_imu_e2e DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 300 RESOURCE_LOCK rig_e2e_timing LABELS e2e)
  add_executable(test_imu_procedure_e2e test_imu_procedure_e2e.cpp)
  target_link_libraries(test_imu_procedure_e2e PRIVATE rig_e2e_harness GTest::gtest_main)
  gtest_discover_tests(test_imu_procedure_e2e DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 600 RESOURCE_LOCK rig_e2e_timing COST 110)
  rig_test_labels(test_imu_procedure_e2e e2e slow)
  # The gyro-rate-transfer procedure at rates (18 runs, about 4 min: slow).
  add_executable(test_rate_transfer_e2e test_rate_transfer_e2e.cpp)
  target_link_libraries(test_rate_transfer_e2e PRIVATE rig_e2e_harness rig::sim_ins
                                                       GTest::gtest_main)
  gtest_discover_tests(test_rate_transfer_e2e DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 700
                                                                  RESOURCE_LOCK rig_e2e_timing COST 240)
  rig_test_labels(test_rate_transfer_e2e e2e slow)

  # Hostile clients against a real rigd, generated from its method table (api.methods).
  add_executable(test_hostile test_hostile.cpp)
  target_link_libraries(test_hostile PRIVATE rig_e2e_harness GTest::gtest_main)
  gtest_discover_tests(test_hostile DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 300 LABELS e2e)
endif()

# rigd's systemd notify protocol against a NOTIFY_SOCKET of the test's own.
if(TARGET rig_e2e_harness)
  add_executable(test_service_notify test_service_notify.cpp)
  target_link_libraries(test_service_notify PRIVATE rig_e2e_harness GTest::gtest_main)
  gtest_discover_tests(test_service_notify DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 200 LABELS e2e)
endif()

# The results database end to end: SQLite (rigd's default), and a real PostgreSQL server that
# the test starts and kills (label slow). One source, built once per database.
if(TARGET rig_e2e_harness)
  foreach(backend IN ITEMS sqlite postgresql)
    add_executable(test_records_e2e_${backend} test_records_e2e.cpp)
    target_include_directories(test_records_e2e_${backend} PRIVATE ${PROJECT_SOURCE_DIR}/tests/records)
    target_link_libraries(test_records_e2e_${backend} PRIVATE rig_e2e_harness GTest::gtest_main)
    gtest_discover_tests(test_records_e2e_${backend} DISCOVERY_TIMEOUT 30
                         PROPERTIES TIMEOUT 900 RESOURCE_LOCK rig_e2e_timing COST 150)
    rig_test_labels(test_records_e2e_${backend} slow e2e)
  endforeach()
  target_compile_definitions(test_records_e2e_postgresql PRIVATE RIG_RECORDS_POSTGRESQL=1)
endif()
