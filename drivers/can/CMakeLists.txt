# The CanBus interface; the backends add their sources to rig_can below.
add_library(rig_can INTERFACE)
add_library(rig::can ALIAS rig_can)
target_link_libraries(rig_can INTERFACE rig::base)
