# The simulated INS node (docs/icd.md §B) with its error model (docs/methods.md §6).
add_library(rig_sim_ins STATIC
    error_model.cpp
    sim_ins_config.cpp
    sim_ins.cpp
    sim_ins_nv.cpp)
add_library(rig::sim_ins ALIAS rig_sim_ins)
target_link_libraries(rig_sim_ins PUBLIC rig::ins rig::math rig::sim_world yaml-cpp fmt::fmt)
