# The table's axis vocabulary (axes.hpp): axes, names, move targets and their one rule. Values only,
# for the procedure language and the front ends that do not talk to a table.
add_library(rig_table_axes STATIC axes.cpp)
add_library(rig::table_axes ALIAS rig_table_axes)
target_include_directories(rig_table_axes PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(rig_table_axes PUBLIC rig::base rig::math PRIVATE fmt::fmt)

# The rate-table interface's words (describe) and the Modbus rate table of docs/icd.md §A.
add_library(rig_table STATIC table_profile.cpp modbus_rate_table.cpp)
add_library(rig::table ALIAS rig_table)
target_link_libraries(rig_table PUBLIC rig::table_axes rig::base rig::math rig::modbus yaml-cpp
                                PRIVATE fmt::fmt)
