add_executable(test_virtual_bus test_virtual_bus.cpp)
target_link_libraries(test_virtual_bus PRIVATE rig::sim_can GTest::gtest_main)
gtest_discover_tests(test_virtual_bus DISCOVERY_TIMEOUT 30)

add_executable(test_socketcand_codec test_socketcand_codec.cpp)
target_link_libraries(test_socketcand_codec PRIVATE rig::can GTest::gtest_main)
gtest_discover_tests(test_socketcand_codec DISCOVERY_TIMEOUT 30)

add_executable(test_socketcand_bus test_socketcand_bus.cpp)
target_link_libraries(test_socketcand_bus PRIVATE rig::can rig::sim_can GTest::gtest_main)
gtest_discover_tests(test_socketcand_bus DISCOVERY_TIMEOUT 30)

add_executable(test_python_can test_python_can.cpp)
target_link_libraries(test_python_can PRIVATE rig::sim_can GTest::gtest_main)
target_compile_definitions(test_python_can PRIVATE RIG_TESTS_CAN_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
gtest_discover_tests(test_python_can DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 60)

add_executable(test_socketcan_bus test_socketcan_bus.cpp)
target_link_libraries(test_socketcan_bus PRIVATE rig::can GTest::gtest_main)
gtest_discover_tests(test_socketcan_bus DISCOVERY_TIMEOUT 30)

add_executable(test_candump_log test_candump_log.cpp)
target_link_libraries(test_candump_log PRIVATE rig::can rig::sim_can GTest::gtest_main)
gtest_discover_tests(test_candump_log DISCOVERY_TIMEOUT 30)

add_executable(test_socketcand_server test_socketcand_server.cpp)
target_link_libraries(test_socketcand_server PRIVATE rig::sim_can GTest::gtest_main)
gtest_discover_tests(test_socketcand_server DISCOVERY_TIMEOUT 30)

# BusCore, the CanBus half every backend shares, on a loop backend.
add_executable(test_bus_core test_bus_core.cpp)
target_link_libraries(test_bus_core PRIVATE rig::can GTest::gtest_main)
gtest_discover_tests(test_bus_core DISCOVERY_TIMEOUT 30)
