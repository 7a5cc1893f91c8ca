# The CanBus interface and its backends (SocketCAN, socketcand), the socketcand codec and the
# candump log.
add_library(rig_can STATIC bus_core.cpp socketcand_codec.cpp socketcand_bus.cpp socketcan_bus.cpp candump_log.cpp)
add_library(rig::can ALIAS rig_can)
target_include_directories(rig_can PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(rig_can PUBLIC rig::base Boost::headers Threads::Threads)
