add_library(rig_sim_world INTERFACE)
add_library(rig::sim_world ALIAS rig_sim_world)
target_link_libraries(rig_sim_world INTERFACE rig::base Eigen3::Eigen)
