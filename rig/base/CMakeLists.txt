add_library(rig_base INTERFACE)
add_library(rig::base ALIAS rig_base)
target_include_directories(rig_base INTERFACE ${PROJECT_SOURCE_DIR})
target_link_libraries(rig_base INTERFACE Threads::Threads)

# The version lives in one generated file so that a new commit rebuilds one object, not the tree.
configure_file(version.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/version.cpp @ONLY)
add_library(rig_version STATIC ${CMAKE_CURRENT_BINARY_DIR}/version.cpp)
add_library(rig::version ALIAS rig_version)
target_link_libraries(rig_version PUBLIC rig_base)
