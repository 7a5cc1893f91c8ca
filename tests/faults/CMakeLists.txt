# The fault matrix and the daemon's death: rig-sim and rigd as child processes (the e2e harness).
# Every cell is its own ctest entry (parallel with ctest -j); fault-matrix-table prints the matrix
# from the cells' result files after them.
if(TARGET rig_e2e_harness)
  set(RIG_FAULTS_RESULTS ${CMAKE_CURRENT_BINARY_DIR}/matrix)
  add_executable(test_fault_matrix test_fault_matrix.cpp)
  target_link_libraries(test_fault_matrix PRIVATE rig_e2e_harness GTest::gtest_main)
  target_compile_definitions(test_fault_matrix PRIVATE RIG_FAULTS_RESULTS="${RIG_FAULTS_RESULTS}")
  gtest_discover_tests(test_fault_matrix DISCOVERY_TIMEOUT 30
                       PROPERTIES TIMEOUT 200 LABELS faults FIXTURES_SETUP fault_matrix_cells)

  add_executable(test_daemon_death test_daemon_death.cpp)
  target_link_libraries(test_daemon_death PRIVATE rig_e2e_harness GTest::gtest_main)
  gtest_discover_tests(test_daemon_death DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 120 LABELS faults)

  add_executable(fault-matrix-table fault_matrix_table.cpp)
  target_link_libraries(fault-matrix-table PRIVATE nlohmann_json::nlohmann_json)
  add_test(NAME faults.matrix_table COMMAND fault-matrix-table ${RIG_FAULTS_RESULTS})
  set_tests_properties(faults.matrix_table PROPERTIES LABELS faults
                                                      FIXTURES_REQUIRED fault_matrix_cells)
endif()
