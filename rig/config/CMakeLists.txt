# rig::config: what the rig reads from files, checked completely and turned into the plain structs
# the layers below take: the rig configuration (config.hpp), a sensor spec (sensor_spec.hpp), the
# multi-pose input files (multipose_input.hpp), the inputs a recorded session holds
# (session_inputs.hpp). rig::math itself does no I/O. Both rigd and rigctl link it; it sits on the procedure language (the limits
# a procedure is validated against) and the records (the rig's identity, the results database).
add_library(rig_config STATIC config.cpp sensor_spec.cpp multipose_input.cpp session_inputs.cpp)
add_library(rig::config ALIAS rig_config)
target_include_directories(rig_config PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(rig_config PUBLIC rig::base rig::math rig::modbus rig::table rig::procedure
                                        rig::records yaml-cpp nlohmann_json::nlohmann_json)
