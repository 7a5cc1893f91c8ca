# The INS power relay of docs/icd.md §A over Modbus.
add_library(rig_power STATIC modbus_relay.cpp)
add_library(rig::power ALIAS rig_power)
target_link_libraries(rig_power PUBLIC rig::base rig::modbus)
