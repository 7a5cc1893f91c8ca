# The simulated rate-table controller and INS relay, and their Modbus server (docs/icd.md §A).
add_library(rig_sim_table STATIC sim_table.cpp sim_relay.cpp modbus_sim_server.cpp)
add_library(rig::sim_table ALIAS rig_sim_table)
target_link_libraries(rig_sim_table PUBLIC rig::base rig::math rig::modbus rig::sim_world
                                           yaml-cpp PkgConfig::MODBUS)
