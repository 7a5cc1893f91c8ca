add_executable(test_modbus test_modbus_client.cpp test_modbus_rtu.cpp test_modbus_mbpoll.cpp)
target_link_libraries(test_modbus PRIVATE rig::modbus rig::sim_table GTest::gtest_main)
target_compile_definitions(test_modbus PRIVATE RIG_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(test_modbus DISCOVERY_TIMEOUT 30)

add_executable(test_modbus_hostile_peer test_modbus_hostile_peer.cpp)
target_link_libraries(test_modbus_hostile_peer PRIVATE rig::modbus rig::sim_table Boost::headers
                                                        GTest::gtest_main)
target_compile_definitions(test_modbus_hostile_peer PRIVATE RIG_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(test_modbus_hostile_peer DISCOVERY_TIMEOUT 30)
