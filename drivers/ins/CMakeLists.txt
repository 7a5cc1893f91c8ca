# The INS driver: the docs/icd.md §B wire codecs (shared with the simulated INS), the sample
# assembler and the CANopen INS over any rig::can::CanBus.
add_library(rig_ins STATIC
    ins.cpp
    canopen_codec.cpp
    sample_assembler.cpp
    canopen_ins.cpp)
add_library(rig::ins ALIAS rig_ins)
target_link_libraries(rig_ins PUBLIC rig::can rig::base Eigen3::Eigen fmt::fmt
                              PRIVATE ZLIB::ZLIB)
