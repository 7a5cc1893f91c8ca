# rig::records: the results database (SQLite or PostgreSQL) of finished sessions, the history of
# a unit and its drift. Sits on rig/base; rigd records into it, rigctl history reads it.
find_package(PkgConfig REQUIRED)
pkg_check_modules(SQLITE3 REQUIRED IMPORTED_TARGET sqlite3)
pkg_check_modules(LIBPQ REQUIRED IMPORTED_TARGET libpq)

add_library(rig_records STATIC database.cpp session_record.cpp store.cpp)
add_library(rig::records ALIAS rig_records)
target_include_directories(rig_records PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(rig_records PUBLIC rig::base nlohmann_json::nlohmann_json
                                  PRIVATE PkgConfig::SQLITE3 PkgConfig::LIBPQ fmt::fmt)
