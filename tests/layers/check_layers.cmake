# The dependency order of the source folders, checked on every #include (ctest: layers).
#   cmake -DSOURCE_DIR=<repo> -P tests/layers/check_layers.cmake
#
# Lowest first: rig/base < rig/math < drivers < rig/procedure, rig/records, rig/api
#   < rig/config, rig/web < rig/session < rig/daemon < rig/cli;  sim beside rig/, on rig/base, rig/math, drivers.
# Each folder lists what it may include (its own folder always); README.md's layout table says the
# same in words. Narrower rules: rig/math includes no parser and no file I/O (rig/config reads its
# inputs); rig/procedure takes only the drivers' plain types, not their CAN, INS or Modbus stacks.
set(folders rig/base rig/math drivers rig/procedure rig/records rig/api rig/config rig/web
            rig/session rig/daemon rig/cli sim)
set(allow_rig/base)
set(allow_rig/math rig/base)
set(allow_drivers rig/base rig/math)
set(allow_rig/procedure rig/base rig/math drivers)
set(allow_rig/records rig/base)
set(allow_rig/api rig/base)
set(allow_rig/config rig/base rig/math drivers rig/procedure rig/records)
set(allow_rig/web rig/base rig/api)
set(allow_rig/session rig/base rig/math drivers rig/procedure rig/records rig/config)
set(allow_rig/daemon rig/base rig/math drivers rig/procedure rig/records rig/api rig/config
                     rig/web rig/session)
set(allow_rig/cli rig/base rig/math drivers rig/procedure rig/records rig/api rig/config rig/web
                  rig/session rig/daemon)
set(allow_sim rig/base rig/math drivers)
set(procedure_drivers drivers/ins/ins_types.hpp drivers/ins/calibration_blocks.hpp
                      drivers/table/axes.hpp)
list(JOIN procedure_drivers ", " procedure_drivers_text)
set(math_forbidden "yaml-cpp/" "nlohmann/" "fstream")

# The folder of a path inside the repository ("drivers/ins/ins.hpp" -> drivers), or "" if none.
function(folder_of path out)
  set(found "")
  foreach(folder IN LISTS folders)
    if(path MATCHES "^${folder}/")
      set(found ${folder})
    endif()
  endforeach()
  set(${out} "${found}" PARENT_SCOPE)
endfunction()

set(violations "")
file(GLOB_RECURSE sources RELATIVE ${SOURCE_DIR} ${SOURCE_DIR}/rig/*.hpp ${SOURCE_DIR}/rig/*.cpp
     ${SOURCE_DIR}/drivers/*.hpp ${SOURCE_DIR}/drivers/*.cpp ${SOURCE_DIR}/sim/*.hpp
     ${SOURCE_DIR}/sim/*.cpp)
foreach(source IN LISTS sources)
  folder_of(${source} own)
  if(own STREQUAL "")
    continue()
  endif()
  set(allowed ${allow_${own}} ${own})
  file(STRINGS ${SOURCE_DIR}/${source} includes REGEX "^[ \t]*#[ \t]*include[ \t]*[<\"]")
  foreach(line IN LISTS includes)
    string(REGEX REPLACE "^[ \t]*#[ \t]*include[ \t]*[<\"]([^>\"]*)[>\"].*" "\\1" target "${line}")
    if(own STREQUAL rig/math)
      foreach(bad IN LISTS math_forbidden)
        string(FIND "${target}" "${bad}" at)
        if(at EQUAL 0)
          string(APPEND violations "  ${source}: includes <${target}>: rig/math does no I/O\n")
        endif()
      endforeach()
    endif()
    folder_of("${target}" theirs)
    if(theirs STREQUAL "")
      continue()
    endif()
    list(FIND allowed ${theirs} ok)
    if(ok EQUAL -1)
      list(JOIN allowed ", " allowed_text)
      string(APPEND violations "  ${source}: includes \"${target}\": ${own} may include only "
                               "${allowed_text}\n")
    elseif(own STREQUAL rig/procedure AND theirs STREQUAL drivers)
      list(FIND procedure_drivers ${target} plain)
      if(plain EQUAL -1)
        string(APPEND violations "  ${source}: includes \"${target}\": rig/procedure takes only "
                                 "the drivers' plain types (${procedure_drivers_text})\n")
      endif()
    endif()
  endforeach()
endforeach()

# One entry for outside input: YAML is parsed only by rig/base/yaml_input.cpp (which refuses
# duplicate keys, anchors and aliases), and a file named from outside is read only through
# rig/base/text_file.hpp (regular files within a cap): no YAML::Load, no std::ifstream elsewhere.
foreach(source IN LISTS sources)
  if(source STREQUAL "rig/base/yaml_input.cpp")
    continue()
  endif()
  file(STRINGS ${SOURCE_DIR}/${source} uses REGEX "YAML::Load|std::ifstream|std::fstream")
  foreach(line IN LISTS uses)
    if(NOT line MATCHES "^[ \t]*//")
      string(STRIP "${line}" line)
      string(APPEND violations "  ${source}: '${line}': parse YAML with rig::yamlcfg::parse or "
                               "load_file, read files with rig::read_text_file or InputFile\n")
    endif()
  endforeach()
endforeach()

list(LENGTH sources checked)
if(violations)
  message(FATAL_ERROR "layers: includes against the dependency order, or outside input read "
                      "around its one entry (tests/layers/"
                      "check_layers.cmake):\n${violations}")
endif()
message(STATUS "layers: ${checked} files include only their own folder and those below")
