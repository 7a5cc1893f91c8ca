# The simulator's CAN side: the virtual bus (hub) and the socketcand server that serves it.
add_library(rig_sim_can STATIC virtual_bus.cpp socketcand_server.cpp)
add_library(rig::sim_can ALIAS rig_sim_can)
target_link_libraries(rig_sim_can PUBLIC rig::can Boost::headers Threads::Threads)
