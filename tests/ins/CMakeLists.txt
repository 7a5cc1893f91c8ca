add_executable(test_ins_codec test_codec.cpp test_assembler.cpp test_raw_imu.cpp)
target_link_libraries(test_ins_codec PRIVATE rig::ins ZLIB::ZLIB GTest::gtest_main)
gtest_discover_tests(test_ins_codec DISCOVERY_TIMEOUT 60)

# The driver against the simulated INS over the in-process virtual bus.
if(TARGET rig::sim_ins AND TARGET rig::sim_can)
  add_executable(test_ins_sim test_ins_sim.cpp)
  target_link_libraries(test_ins_sim PRIVATE rig::ins rig::sim_ins rig::sim_can rig::sim_table
                                             GTest::gtest_main)
  gtest_discover_tests(test_ins_sim DISCOVERY_TIMEOUT 60)

  add_executable(test_canopen_ins test_canopen_ins.cpp)
  target_link_libraries(test_canopen_ins PRIVATE rig::ins rig::sim_can GTest::gtest_main)
  gtest_discover_tests(test_canopen_ins DISCOVERY_TIMEOUT 60)

  # The inertial-sensor calibration end to end on the simulated table (about 90 s: slow).
  if(TARGET rig::sim_table)
    add_executable(test_imu_calibration_sim test_imu_calibration_sim.cpp)
    target_link_libraries(test_imu_calibration_sim PRIVATE rig::ins rig::sim_ins rig::sim_can
                                                           rig::sim_table GTest::gtest_main)
    target_compile_definitions(test_imu_calibration_sim PRIVATE
                               RIG_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    gtest_discover_tests(test_imu_calibration_sim DISCOVERY_TIMEOUT 60
                         PROPERTIES LABELS slow TIMEOUT 400)
  endif()

  add_executable(test_sim_ins_config test_sim_ins_config.cpp)
  target_link_libraries(test_sim_ins_config PRIVATE rig::sim_ins GTest::gtest_main)
  target_compile_definitions(test_sim_ins_config PRIVATE RIG_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(test_sim_ins_config DISCOVERY_TIMEOUT 60)
endif()
