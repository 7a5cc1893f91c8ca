add_executable(modbus_tests modbus_client_test.cpp modbus_rtu_test.cpp modbus_mbpoll_test.cpp)
target_link_libraries(modbus_tests PRIVATE rig::modbus rig::sim_table GTest::gtest_main)
target_compile_definitions(modbus_tests PRIVATE RIG_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(modbus_tests DISCOVERY_TIMEOUT 30)
