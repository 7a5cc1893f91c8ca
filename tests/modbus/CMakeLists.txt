add_executable(modbus_tests modbus_client_test.cpp modbus_rtu_test.cpp modbus_mbpoll_test.cpp)
target_link_libraries(modbus_tests PRIVATE rig::modbus rig::sim_table GTest::gtest_main)
target_compile_definitions(modbus_tests PRIVATE RIG_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(modbus_tests DISCOVERY_TIMEOUT 30)

add_executable(modbus_hostile_peer_tests modbus_hostile_peer_test.cpp)
target_link_libraries(modbus_hostile_peer_tests PRIVATE rig::modbus rig::sim_table Boost::headers
                                                        GTest::gtest_main)
target_compile_definitions(modbus_hostile_peer_tests PRIVATE RIG_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(modbus_hostile_peer_tests DISCOVERY_TIMEOUT 30)
