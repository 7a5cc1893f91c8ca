# rig::base: errors as values, and the one guarded entry for JSON and YAML read from outside.
# Everything else may use it; it uses only the C++ library, nlohmann-json, yaml-cpp and fmt.
add_library(rig_base STATIC text_file.cpp json_input.cpp yaml_input.cpp session_id.cpp
                             procedure_path.cpp install_paths.cpp number_text.cpp crc_text.cpp
                             shown_text.cpp name_list.cpp process_memory.cpp time_text.cpp)
add_library(rig::base ALIAS rig_base)
target_include_directories(rig_base PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(rig_base PUBLIC Threads::Threads nlohmann_json::nlohmann_json yaml-cpp
                               PRIVATE fmt::fmt)

# The version lives in one generated file so that a new commit rebuilds one object, not the tree.
configure_file(version.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/version.cpp @ONLY)
add_library(rig_version STATIC ${CMAKE_CURRENT_BINARY_DIR}/version.cpp)
add_library(rig::version ALIAS rig_version)
target_link_libraries(rig_version PUBLIC rig_base)
