add_library(rig_modbus STATIC modbus_endpoint.cpp modbus_transport.cpp modbus_client.cpp)
add_library(rig::modbus ALIAS rig_modbus)
target_link_libraries(rig_modbus PUBLIC rig::base yaml-cpp PkgConfig::MODBUS)
