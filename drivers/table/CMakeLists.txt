# The rate-table interface's words (describe) and the Modbus rate table of docs/icd.md §A.
add_library(rig_table STATIC axes.cpp table_profile.cpp modbus_rate_table.cpp)
add_library(rig::table ALIAS rig_table)
target_link_libraries(rig_table PUBLIC rig::base rig::math rig::modbus yaml-cpp PRIVATE fmt::fmt)
